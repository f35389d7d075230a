"""docs/python.md runs as written: its Python blocks in order, in one namespace, in a scratch
directory holding the sweep they read; then the numbers the page quotes are checked against
what the blocks computed and against the trace (a second look at the same stride)."""

import contextlib
import io
import os
import re
import shutil

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")


def python_blocks(path):
    with open(path) as f:
        return re.findall(r"```python\n(.*?)```", f.read(), flags=re.S)


def test_python_docs_example_runs_and_its_numbers_hold(tmp_path):
    blocks = python_blocks(os.path.join(ROOT, "docs", "python.md"))
    assert len(blocks) >= 4
    os.makedirs(tmp_path / "sweeps")
    shutil.copy(os.path.join(ROOT, "sweeps", "seyfarth2002.json"), tmp_path / "sweeps")
    ns, out = {}, io.StringIO()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        with contextlib.redirect_stdout(out):
            for block in blocks:
                exec(compile(block, "docs/python.md", "exec"), ns)
    finally:
        os.chdir(cwd)
    for png in ("seyfarth_basin_atlas.png", "seyfarth_cell_force.png"):
        assert (tmp_path / png).stat().st_size > 10_000, png
    # A periodic run from the 1 m apex ends on a stable fixed point: periodic cells are stable ones.
    periodic, stable = ns["periodic"].values, ns["stable"].transpose(*ns["periodic"].dims).values
    assert periodic.sum() > 20
    assert not (periodic & ~stable).any()
    assert stable.sum() >= periodic.sum()
    # The chosen cell is the grid point the page names, and it runs periodically.
    cell = ns["cell"]
    assert float(cell.k) == 20000 and abs(float(cell.gamma_td_deg) - 22) < 1e-9
    assert ns["tr"].attrs["outcome"] == "periodic"
    # The trace's last stance: its duration to round-off (its ends are the event samples), its peak vertical
    # force below the peak force along the leg and within 1 % of it (at midstance the leg is
    # near vertical).
    assert abs(ns["stance_time_from_trace"] - float(cell.stance_time)) < 1e-12
    assert ns["peak_from_trace"] <= float(cell.peak_grf) * (1 + 1e-12)
    assert ns["peak_from_trace"] > 0.99 * float(cell.peak_grf)
    # The band's peak force: nearly constant along its steep-leg edge, where each row's least
    # value sits (the row's smallest periodic gamma_td), and spread wide across it.
    band, edge = ns["band"], ns["edge"]
    assert len(edge) >= 10
    assert 2.2 < float(edge.min()) and float(edge.max()) < 3.0
    assert float(band.max()) - float(band.min()) > 1.5
    for k in edge.k.values:
        row = band.sel(k=k).dropna("gamma_td_deg")
        assert float(row.gamma_td_deg[int(row.argmin())]) == float(row.gamma_td_deg.min())
    # The gait of a stride adds up: stance + flight is the stride time, duty factor its share.
    stride_time = float(cell.stance_time) + float(cell.flight_time)
    assert np.isclose(float(cell.duty_factor), float(cell.stance_time) / stride_time, rtol=1e-12)
    assert np.isclose(float(cell.average_speed) * stride_time, float(cell.stride_length), rtol=1e-12)
    assert "peak force at the steep-leg edge" in out.getvalue()
