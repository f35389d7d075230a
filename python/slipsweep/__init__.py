"""slipsweep from Python: run sweeps, atlases, boundaries and traces in memory as xarray/pandas.

    import slipsweep
    ds = slipsweep.run("sweeps/seyfarth2002.json", set=dict(speed=6))
    atlas = slipsweep.fixed_points("sweeps/seyfarth2002.json")
    atlas.slip.stable_any.plot()

`sweep` is a dict (the JSON form of a sweep file), a path to a sweep file, or a Sweep from
slipsweep.sweep(). The Datasets hold the variables, dimensions, coordinates and attributes of
the HDF5 files the command line writes (flag fields as their integer codes with flag_values and
flag_meanings). Bad input raises ValueError with the library's one-line message.
"""

import json
import os

import numpy as np

from . import _core
from ._core import Sweep

__all__ = ["Sweep", "sweep", "run", "fixed_points", "boundaries", "trace", "return_map", "open"]
__version__ = _core.__version__


def sweep(sweep, set=None):
    """A parsed and validated Sweep from a dict, a path or a Sweep; `set` overrides fixed
    model parameters (dict of name -> value, any input form of the parameter table), as the
    command line's --set does (the library's override of the "model" block)."""
    overrides = [(str(k), float(v)) for k, v in (set or {}).items()]
    if isinstance(sweep, Sweep):
        if not overrides:
            return sweep
        text, source = sweep.normalized_json, sweep.name
    elif isinstance(sweep, dict):
        text, source = json.dumps(sweep), "<dict>"
    elif isinstance(sweep, (str, os.PathLike)):
        source = os.fspath(sweep)
        text = _core.read_sweep_file(source)
    else:
        raise TypeError(f"sweep: expected a dict, a path or a slipsweep.Sweep, not {type(sweep).__name__}")
    return _core.parse_sweep(text, source, overrides)


def _threads(threads):
    if threads is None:
        return 0
    if not isinstance(threads, int) or isinstance(threads, bool) or threads < 0:
        raise ValueError(f"threads: {threads!r} is not a whole number >= 0 (0 or None: all cores)")
    return threads


def _inputs(sweep):
    """The files an output must not replace: the sweep's file when it was given as a path."""
    return [os.fspath(sweep)] if isinstance(sweep, (str, os.PathLike)) else []


def _dataset(records):
    import xarray as xr

    coords = {name: xr.Variable((name,), values, attrs) for name, (values, attrs) in records["coords"].items()}
    data_vars = {name: xr.Variable(tuple(dims), values, attrs) for name, (values, dims, attrs) in records["fields"].items()}
    ds = xr.Dataset(data_vars, coords=coords, attrs=records["attrs"])
    return ds


def run(sweep, threads=None, progress=True, set=None, output=None, force=False):
    """Run every cell of `sweep` (basin results) -> xarray.Dataset, the variables of the file
    `slipsweep run` writes. `output`: also write that file (the command line's file, through
    the library); `force`: replace an existing one."""
    s = globals()["sweep"](sweep, set=set)
    out = "" if output is None else os.fspath(output)
    return _dataset(_core.run_records(s, False, _threads(threads), bool(progress), out, bool(force), _inputs(sweep)))


def fixed_points(sweep, threads=None, progress=True, set=None, output=None, force=False):
    """The stability atlas of `sweep` (every fixed point of the apex map per cell) ->
    xarray.Dataset, the variables of the file `slipsweep fixedpoints` writes; ds.slip.stable_any
    is the mask of cells with a stable fixed point."""
    s = globals()["sweep"](sweep, set=set)
    out = "" if output is None else os.fspath(output)
    return _dataset(_core.run_records(s, True, _threads(threads), bool(progress), out, bool(force), _inputs(sweep)))


def boundaries(sweep, threads=None, progress=True, set=None):
    """Stability boundaries along the sweep's last axis -> pandas.DataFrame, one row per
    boundary with the columns of `slipsweep boundaries -o FILE.csv` (the other axes' values,
    param, value, kind, the fixed point, the critical multiplier, stable_side);
    attrs["existence"] lists the existence limits of the outer axis."""
    import pandas as pd

    s = globals()["sweep"](sweep, set=set)
    r = _core.boundaries(s, _threads(threads), bool(progress))
    columns = [*r["row_params"], "param", "value", "kind", "apex_height", "apex_speed", "multiplier_real",
               "multiplier_imag", "stable_side"]
    df = pd.DataFrame(r["boundaries"], columns=columns)
    df.attrs.update(param=r["param"], units=r["units"], existence=r["existence"])
    return df


def trace(sweep, at=None, samples=True, flight_dt=2e-3, strides=0, set=None):
    """One run of the cell nearest to `at` (dict axis name -> value, in the axis' units or
    another input form of its parameter, e.g. alpha0_deg for a gamma_td_deg axis) as a time
    series (samples=True: dimension `sample`) or its apexes (dimension `apex`) -> Dataset."""
    import xarray as xr

    s = globals()["sweep"](sweep, set=set)
    items = [(str(k), float(v)) for k, v in (at or {}).items()]
    r = _core.trace(s, items, bool(samples), float(flight_dt), int(strides))
    dim = "sample" if samples else "apex"
    ds = xr.Dataset({name: ((dim,), values) for name, values in r["columns"].items()})
    ds.attrs.update({k: v for k, v in r["params"].items()})
    ds.attrs.update(kind="slipsweep trace" if samples else "slipsweep apex trace", cell=r["cell"],
                    outcome=r["outcome"], reason=r["reason"], strides=r["strides"],
                    strides_recorded=r["strides_recorded"])
    for (name, coord, units, values), j in zip(s.axes, r["index"]):
        ds.attrs[name] = values[j]
    return ds


def return_map(sweep, at=None, samples=200, set=None):
    """The apex return map of the cell nearest to `at` (as for trace): the next apex height
    after `samples` apex heights between touchdown height and E/(m g) at the cell's energy
    (NaN where no feasible stride), with the cell's fixed points in attrs["fixed_points"]
    (apex_height, apex_speed, multipliers, spectral_radius, stable) -> Dataset."""
    import xarray as xr

    s = globals()["sweep"](sweep, set=set)
    items = [(str(k), float(v)) for k, v in (at or {}).items()]
    r = _core.return_map(s, items, int(samples))
    ds = xr.Dataset(
        {"apex_height_out": (("apex_height_in",), r["apex_height_out"], {"units": "m", "long_name": "next apex height"}),
         "apex_speed_out": (("apex_height_in",), r["apex_speed_out"], {"units": "m s-1"})},
        coords={"apex_height_in": ("apex_height_in", r["apex_height_in"], {"units": "m"})})
    ds.attrs.update(r["params"])
    ds.attrs.update(kind="slipsweep returnmap", cell=r["cell"], map_dimension=r["map_dimension"],
                    y_touchdown=r["y_touchdown"], y_max=r["y_max"])
    ds.attrs["fixed_points"] = r["fixed_points"]
    return ds


def open(path):
    """A result file of slipsweep as an xarray.Dataset with flag fields as their integer codes
    (flag_values and flag_meanings kept): not turned into floats with NaN by the fill value."""
    import xarray as xr

    raw = xr.open_dataset(path, mask_and_scale=False)
    ds = xr.open_dataset(path)
    for name, var in raw.data_vars.items():
        if "flag_meanings" in var.attrs or np.issubdtype(var.dtype, np.integer):
            ds[name] = var
    return ds


try:
    import xarray as _xr

    @_xr.register_dataset_accessor("slip")
    class _SlipAccessor:
        """ds.slip: masks of slipsweep results."""

        def __init__(self, ds):
            self._ds = ds

        @property
        def stable_any(self):
            """Cells with at least one stable fixed point (an atlas)."""
            return (self._ds["fixed_point_stable"] == 1).any("fixed_point")

        def flag_names(self, name):
            """The flag field `name` as its flag names (string array)."""
            var = self._ds[name]
            meanings = np.array(var.attrs["flag_meanings"].split())
            codes = var.values.astype(np.int64)
            names = np.where((codes >= 0) & (codes < len(meanings)), meanings[np.clip(codes, 0, len(meanings) - 1)], "")
            return _xr.DataArray(names, dims=var.dims, coords=var.coords, name=name)
except ImportError:  # xarray missing: run() etc. raise ImportError when called
    pass
