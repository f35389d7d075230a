"""The Python module against the command line: the same sweep run both ways gives the same
numbers, bit for bit, in the same layout; errors are the command line's messages.

Run by ctest (test `python_module`) with PYTHONPATH=build/python and SLIPSWEEP_CLI set to the
slipsweep executable:  PYTHONPATH=build/python SLIPSWEEP_CLI=build/slipsweep /usr/bin/python3 -m pytest python/tests
"""

import copy
import json
import os
import subprocess

import h5py
import numpy as np
import pandas as pd
import pytest
import xarray as xr

import slipsweep

CLI = os.environ.get("SLIPSWEEP_CLI", os.path.join(os.path.dirname(__file__), "..", "..", "build", "slipsweep"))

# A small passive plane with periodic, falling and diverging cells (the quick-start model).
PLANE = {
    "name": "pyplane",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "energy": 1860, "apex_height": 1.0},
    "axes": [{"param": "k", "linspace": [10000, 40000, 12]}, {"param": "gamma_td_deg", "linspace": [15, 35, 10]}],
    "output": "unused.h5",
}


def cli(*args, check=True):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"slipsweep {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}")
    return r


def write_sweep(tmp_path, sweep, name="sweep.json"):
    path = tmp_path / name
    path.write_text(json.dumps(sweep))
    return path


def same_bits(a, b):
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def dim_names(h5var):
    return tuple(d[0].name.lstrip("/") if len(d) else d.label for d in h5var.dims)


def assert_dataset_is_file(ds, path):
    """Every variable, coordinate, dimension and attribute of the HDF5 file `path` is in `ds`,
    with the same stored bits."""
    with h5py.File(path, "r") as f:
        coords = [n for n, v in f.items() if isinstance(v, h5py.Dataset) and v.attrs.get("CLASS") == b"DIMENSION_SCALE"]
        fields = [n for n, v in f.items() if isinstance(v, h5py.Dataset) and n not in coords]
        assert sorted(fields) == sorted(ds.data_vars)
        assert sorted(coords) == sorted(ds.coords)
        for name in coords:
            assert same_bits(f[name][()], ds[name].values), name
            for attr in ("units", "long_name"):
                assert f[name].attrs[attr].decode() == ds[name].attrs[attr], (name, attr)
        for name in fields:
            var = f[name]
            assert dim_names(var) == ds[name].dims, name
            assert same_bits(var[()], ds[name].values), name
            for attr in ("units", "long_name"):
                assert var.attrs[attr].decode() == ds[name].attrs[attr], (name, attr)
            if "flag_meanings" in var.attrs:
                assert var.attrs["flag_meanings"].decode() == ds[name].attrs["flag_meanings"]
                assert same_bits(var.attrs["flag_values"], ds[name].attrs["flag_values"])
            else:
                assert "flag_meanings" not in ds[name].attrs
        for attr, value in f.attrs.items():
            value = value.decode() if isinstance(value, bytes) else value
            assert ds.attrs[attr] == value, attr


@pytest.fixture(scope="module")
def plane_file(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plane")
    path = write_sweep(tmp, PLANE)
    cli("run", path, "-o", tmp / "cli.h5", "--quiet")
    return tmp / "cli.h5"


def test_run_is_the_cli_file(plane_file):
    ds = slipsweep.run(PLANE)
    assert_dataset_is_file(ds, plane_file)
    # The plane has cells of several outcomes and gait quantities where periodic.
    assert len(np.unique(ds.outcome)) >= 2
    periodic = ds.outcome.values == 0
    assert periodic.any() and np.isfinite(ds.peak_grf.values[periodic]).all()
    assert np.isnan(ds.peak_grf.values[~periodic]).all()


def test_run_from_path_and_sweep_object_and_threads(plane_file, tmp_path):
    path = write_sweep(tmp_path, PLANE)
    one = slipsweep.run(path, threads=1)
    two = slipsweep.run(slipsweep.sweep(str(path)), threads=2, progress=True)
    assert_dataset_is_file(one, plane_file)
    for name in one.data_vars:
        assert same_bits(one[name].values, two[name].values), name


def test_run_output_writes_the_cli_file(plane_file, tmp_path):
    out = tmp_path / "py.h5"
    ds = slipsweep.run(PLANE, output=out)
    assert out.read_bytes() == plane_file.read_bytes()
    assert_dataset_is_file(ds, out)
    with pytest.raises(ValueError, match="exists"):
        slipsweep.run(PLANE, output=out)
    slipsweep.run(PLANE, output=out, force=True)
    assert out.read_bytes() == plane_file.read_bytes()


def test_output_never_replaces_the_sweep_file(tmp_path):
    # the sweep as the output itself, and as the partial file written beside an output
    path = write_sweep(tmp_path, PLANE)
    beside = write_sweep(tmp_path, PLANE, "other.json").rename(tmp_path / "plane.h5.partial")
    before = path.read_bytes()
    for call in (slipsweep.run, slipsweep.fixed_points):
        for sweep_file, out in ((path, path), (beside, tmp_path / "plane.h5")):
            with pytest.raises(ValueError, match="^output .*: is the input file"):
                call(str(sweep_file), output=out, force=True)
            assert sweep_file.read_bytes() == before
    assert not (tmp_path / "plane.h5").exists()


def test_errors_are_the_cli_messages(tmp_path):
    bad = copy.deepcopy(PLANE)
    bad["model"]["kk"] = 3
    path = write_sweep(tmp_path, bad)
    r = cli("validate", path, check=False)
    assert r.returncode == 2
    with pytest.raises(ValueError) as err:
        slipsweep.run(str(path))
    message = str(err.value)
    assert "model: unknown key 'kk'" in message and message in r.stderr
    with pytest.raises(ValueError, match="unknown key 'kk'"):
        slipsweep.run(bad)
    with pytest.raises(ValueError, match="not a number|threads"):
        slipsweep.run(PLANE, threads=-1)
    with pytest.raises(ValueError):
        slipsweep.run(str(tmp_path / "missing.json"))


def test_set_overrides_a_fixed_parameter(tmp_path):
    # speed = 6 m/s at the 1 m apex is the energy m g y0 + m v^2 / 2 (the library's formula).
    m, g, y0, v = 80.0, 9.81, 1.0, 6.0
    by_energy = copy.deepcopy(PLANE)
    by_energy["model"]["energy"] = m * g * y0 + 0.5 * m * v * v
    expected = slipsweep.run(by_energy)
    path = write_sweep(tmp_path, PLANE)
    for given in (PLANE, str(path), slipsweep.sweep(PLANE)):
        ds = slipsweep.run(given, set=dict(speed=6))
        assert json.loads(ds.attrs["sweep"])["model"].get("speed") == 6
        for name in ds.data_vars:
            assert same_bits(ds[name].values, expected[name].values), name
    assert not same_bits(slipsweep.run(PLANE).apex_height.values, expected.apex_height.values)
    # A parameter of another input form: alpha0_deg fixes gamma_td = 90 - alpha0 degrees.
    one_axis = copy.deepcopy(PLANE)
    one_axis["axes"] = one_axis["axes"][:1]
    one_axis["model"]["gamma_td_deg"] = 20.0
    a = slipsweep.run(one_axis, set=dict(alpha0_deg=70.0))
    by_alpha0 = copy.deepcopy(one_axis)
    del by_alpha0["model"]["gamma_td_deg"]
    by_alpha0["model"]["alpha0_deg"] = 70.0
    b = slipsweep.run(by_alpha0)
    for name in a.data_vars:
        assert same_bits(a[name].values, b[name].values), name
    with pytest.raises(ValueError, match="axis"):
        slipsweep.run(PLANE, set=dict(k=20000))
    with pytest.raises(ValueError, match="not a model parameter"):
        slipsweep.run(PLANE, set=dict(froude_typo=1))
    with pytest.raises(ValueError, match="model.speed"):
        slipsweep.run(PLANE, set=dict(speed=-1))


def test_trace_at_a_cell(tmp_path):
    ds = slipsweep.run(PLANE)
    # alpha0_deg = 68 is gamma_td_deg = 22, which the axis has not: the nearest grid value.
    tr = slipsweep.trace(PLANE, at=dict(k=20000, alpha0_deg=68), samples=False)
    gammas = ds.gamma_td_deg.values
    j = int(np.argmin(np.abs(gammas - 22.0)))
    i = int(np.argmin(np.abs(ds.k.values - 20000)))
    assert tr.attrs["gamma_td_deg"] == gammas[j] and tr.attrs["k"] == ds.k.values[i]
    assert tr.attrs["strides"] == int(ds.strides.values[i, j])
    names = ds.outcome.attrs["flag_meanings"].split()
    assert tr.attrs["outcome"] == names[int(ds.outcome.values[i, j])]
    # Passive model: the apex energy m g y + m vx^2 / 2 is the sweep's energy.
    assert np.allclose(tr.energy.values, 1860.0, rtol=1e-6)
    assert tr.stride.values[0] == 0 and tr.apex_height.values[0] == 1.0
    samples = slipsweep.trace(PLANE, at=dict(k=20000, gamma_td_deg=22))
    assert samples.sizes["sample"] > 10 and set(np.unique(samples.phase.values)) <= {0.0, 1.0}
    with pytest.raises(ValueError, match="k"):
        slipsweep.trace(PLANE, at=dict(k=1e6, gamma_td_deg=22))
    with pytest.raises(ValueError):
        slipsweep.trace(PLANE, at=dict(k=20000))  # gamma_td_deg has 10 values: it must be given


ATLAS = {
    "name": "pyatlas",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "energy": 1860, "apex_height": 1.0},
    "axes": [{"param": "k", "linspace": [15000, 35000, 5]}, {"param": "gamma_td_deg", "linspace": [20, 30, 6]}],
    "output": "unused.h5",
}


def test_fixed_points_is_the_cli_atlas(tmp_path):
    path = write_sweep(tmp_path, ATLAS)
    cli("fixedpoints", path, "-o", tmp_path / "atlas.h5", "--quiet")
    ds = slipsweep.fixed_points(ATLAS, threads=2)
    assert_dataset_is_file(ds, tmp_path / "atlas.h5")
    # with output=, the CLI's file byte for byte (the units encoded on the workers)
    written = slipsweep.fixed_points(ATLAS, threads=2, output=tmp_path / "py_atlas.h5")
    assert (tmp_path / "py_atlas.h5").read_bytes() == (tmp_path / "atlas.h5").read_bytes()
    assert_dataset_is_file(written, tmp_path / "atlas.h5")
    with h5py.File(tmp_path / "atlas.h5", "r") as f:
        stable = (f["fixed_point_stable"][()] == 1).any(axis=-1)
    assert stable.any() and not stable.all()
    assert np.array_equal(ds.slip.stable_any.values, stable)
    opened = slipsweep.open(tmp_path / "atlas.h5")
    assert np.array_equal(opened.slip.stable_any.values, stable)
    assert opened.fixed_point_stable.dtype == np.uint8


def test_open_keeps_flags_as_ints(plane_file):
    ds = slipsweep.open(plane_file)
    ref = slipsweep.run(PLANE)
    for name in ("outcome", "reason", "period", "strides", "steps"):
        assert ds[name].dtype == ref[name].dtype and np.array_equal(ds[name].values, ref[name].values), name
    assert "flag_meanings" in ds.outcome.attrs
    np.testing.assert_array_equal(ds.apex_height.values, ref.apex_height.values)
    names = ds.slip.flag_names("outcome").values
    assert set(names.ravel()) <= set(ds.outcome.attrs["flag_meanings"].split())


def test_boundaries_are_the_cli_csv(tmp_path):
    sweep = copy.deepcopy(ATLAS)
    sweep["axes"] = [{"param": "k", "values": [20000, 30000]}, {"param": "gamma_td_deg", "linspace": [15, 35, 21]}]
    path = write_sweep(tmp_path, sweep)
    cli("boundaries", path, "-o", tmp_path / "b.csv", "--quiet")
    # The CSV holds every number as %.17g; pandas' default float parser is not correctly rounded
    # (it lands a last bit away on about a third of such numbers), its round-trip parser is.
    expected = pd.read_csv(tmp_path / "b.csv", comment="#", float_precision="round_trip")
    df = slipsweep.boundaries(sweep, progress=False)
    assert len(df) > 0
    # Same rows, kinds, sides and bits.
    pd.testing.assert_frame_equal(df, expected, check_exact=True, check_dtype=False)


def test_dimensionless_forms(tmp_path):
    # k_rel = k l0 / (m g) and froude = v^2 / (g l0): the same cells as k and speed given in SI.
    m, g, l0, y0, fr = 80.0, 9.81, 1.0, 1.0, 2.5
    k_rel = [15.0, 20.0, 25.0, 30.0]
    dimensionless = {
        "name": "dimensionless",
        "model": {"m": m, "l0": l0, "g": g, "froude": fr, "apex_height": y0},
        "axes": [{"param": "k_rel", "values": k_rel}, {"param": "gamma_td_deg", "linspace": [18, 30, 7]}],
        "output": "unused.h5",
    }
    si = copy.deepcopy(dimensionless)
    del si["model"]["froude"]
    si["model"]["speed"] = float(np.sqrt(fr * g * l0))
    si["axes"][0] = {"param": "k", "values": [kr * m * g / l0 for kr in k_rel]}
    s = slipsweep.sweep(dimensionless)
    for i, kr in enumerate(k_rel):
        p = s.cell_params(i * 7)
        assert p["k"] == pytest.approx(kr * m * g / l0, rel=1e-15)
        assert p["energy"] == pytest.approx(m * g * y0 + 0.5 * m * fr * g * l0, rel=1e-14)
    a, b = slipsweep.run(dimensionless), slipsweep.run(si)
    assert a.k_rel.attrs["units"] == "1" and (a.outcome.values == 0).any()
    for name in a.data_vars:
        assert same_bits(a[name].values, b[name].values), name
    # The command line reads the same forms and writes the same cells.
    path = write_sweep(tmp_path, dimensionless)
    cli("run", path, "-o", tmp_path / "d.h5", "--quiet")
    assert_dataset_is_file(a, tmp_path / "d.h5")
    bad = copy.deepcopy(dimensionless)
    bad["model"]["froude"] = -1
    with pytest.raises(ValueError, match="froude"):
        slipsweep.run(bad)
    assert cli("validate", write_sweep(tmp_path, bad, "bad.json"), check=False).returncode == 2


def test_return_map_is_the_cli_file(tmp_path):
    path = write_sweep(tmp_path, PLANE)
    cli("returnmap", path, "--at", "k=20000,gamma_td_deg=22", "--samples", 50, "-o", tmp_path / "rm.h5")
    rm = slipsweep.return_map(PLANE, at=dict(k=20000, alpha0_deg=68), samples=50)
    with h5py.File(tmp_path / "rm.h5", "r") as f:
        for name in ("apex_height_in", "apex_height_out", "apex_speed_out"):
            assert same_bits(f[name][()], rm[name].values), name
        assert int(f.attrs["fixed_point_count"]) == len(rm.attrs["fixed_points"]) > 0
        for i, fp in enumerate(rm.attrs["fixed_points"]):
            assert f.attrs[f"fixed_point_{i}_apex_height"] == fp["apex_height"]
            assert bool(f.attrs[f"fixed_point_{i}_stable"]) == fp["stable"]
    # Near a fixed point y* of the 1-D map, P(y) - y ~ (P'(y*) - 1)(y - y*): the sample nearest
    # to each fixed point agrees with that line through its multiplier (to 30%, second order).
    y, d = rm.apex_height_in.values, rm.apex_height_out.values - rm.apex_height_in.values
    for fp in rm.attrs["fixed_points"]:
        j = int(np.argmin(np.abs(y - fp["apex_height"])))
        linear = (fp["multiplier"].real - 1.0) * (y[j] - fp["apex_height"])
        assert abs(d[j] - linear) < 0.3 * abs(linear), (fp, y[j], d[j], linear)


def test_ctrl_c_stops_a_run(tmp_path):
    # Seyfarth's 256 x 256 plane takes seconds on one thread; SIGINT after 0.3 s stops it
    # at the next unit: KeyboardInterrupt, and an output stays .partial (resumable).
    import signal
    import threading
    import time

    plane = os.path.join(os.path.dirname(__file__), "..", "..", "sweeps", "seyfarth2002.json")
    out = tmp_path / "stopped.h5"
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        slipsweep.run(plane, threads=1, output=out)
    elapsed = time.perf_counter() - start
    assert elapsed < 1.5, elapsed
    assert not out.exists() and (tmp_path / "stopped.h5.partial").exists()
