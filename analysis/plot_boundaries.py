#!/usr/bin/env python3
"""Plot the stability boundaries of `slipsweep boundaries` (HDF5).

Two modes:
  plot_boundaries.py results/boundaries_5ms_boundaries.h5 -o bounds.png [--atlas ATLAS.h5]
      every boundary in the plane (row axis, last axis), marker by kind (flip, fold, graze,
      end), the existence limits of the outer axis (from the file's summary) as dotted lines;
      with --atlas, over the atlas map of the same sweep
      (cells with a stable fixed point shaded). Needs one other axis (a 2-axis sweep).
  plot_boundaries.py results/boundaries_5ms_boundaries.h5 -o bif.png --row 2
      the bifurcation diagram of one row: fixed-point apex height against the last axis, stable
      branches solid, unstable dashed, the boundaries marked.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
import slipsweep_env  # noqa: E402  (standard library only)

slipsweep_env.require_packages()  # numpy, h5py, matplotlib: or re-exec, or one line and exit 2

import json  # noqa: E402

import numpy as np  # noqa: E402

import slipsweep_cli as cli  # noqa: E402
import slipsweep_figure as fig_out  # noqa: E402
import slipsweep_hdf5 as h5  # noqa: E402
from slipsweep_cli import InputError  # noqa: E402

KIND = "slipsweep boundaries"
MARKERS = {"flip": ("v", "#d62728"), "fold": ("o", "#1f77b4"), "graze": ("s", "#2ca02c"),
           "end": ("x", "#7f7f7f"), "neimark_sacker": ("D", "#9467bd")}


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def flags(ds):
    """The CF flag names of a dataset, by value."""
    return text(ds.attrs["flag_meanings"]).split()


def read_rows(f, others):
    """The file's rows (one cell per row of the sweep, records in slots with counts) flattened:
    the boundary records (with the row's index and its values of the other axes) and the branch
    points (row, branch, param, apex_height, apex_speed, multiplier, stable)."""
    counts = f["boundary_count"][()].reshape(-1)
    rows = counts.size
    coords = np.meshgrid(*[f[n][()] for n in others], indexing="ij") if others else []
    row_of = {n: c.reshape(-1) for n, c in zip(others, coords)}
    slots = f["value"].shape[-1]
    kinds = flags(f["kind"])
    pick = np.arange(slots)[None, :] < np.minimum(counts, slots)[:, None]
    recs = {"row": np.repeat(np.arange(rows), slots).reshape(rows, slots)[pick]}
    for name in ("value", "apex_height", "apex_speed", "multiplier_real", "multiplier_imag"):
        recs[name] = f[name][()].reshape(rows, slots)[pick]
    recs["kind"] = np.array([kinds[k] for k in f["kind"][()].reshape(rows, slots)[pick]], dtype=object)
    for n in others:
        recs[n] = row_of[n][recs["row"]]
    points = f["branch_param"].shape[-1]
    branch = f["branch"][()].reshape(rows, points)
    have = branch != 255
    b = {"row": np.repeat(np.arange(rows), points).reshape(rows, points)[have], "branch": branch[have]}
    for name in ("param", "apex_height", "apex_speed", "stable"):
        b[name] = f["branch_" + name][()].reshape(rows, points)[have]
    b["multiplier"] = f["branch_multiplier_real"][()].reshape(rows, points)[have]
    for n in others:
        b[n] = row_of[n][b["row"]]
    return recs, b


def read_existence(f):
    """The existence limits of a complete file of a 2-axis sweep (its `summary` attribute's
    existence_limits: value, row_lo, row_hi, stable_above), or [] when the file has none."""
    summary = json.loads(text(f.attrs.get("summary", "{}")) or "{}")
    return summary.get("existence_limits", [])


def build_parser():
    p = cli.ArgumentParser(description="Plot the boundaries of `slipsweep boundaries`: over the plane of "
                                       "the sweep, or one row's bifurcation diagram (--row).")
    p.add_argument("boundaries", help="HDF5 file written by slipsweep boundaries")
    cli.add_output_arguments(p, (8.0, 6.0))
    p.add_argument("--row", type=int, default=None, help="the bifurcation diagram of this row (grid order)")
    p.add_argument("--atlas", default=None, help="atlas (slipsweep fixedpoints) of the same sweep to draw under")
    return p


def main():
    args = build_parser().parse_args()
    fmt = cli.check_output_arguments(args)
    f = h5.open_hdf5(args.boundaries, "boundaries")
    with f:
        if text(f.attrs.get("kind", "")) != KIND:
            raise InputError(f"{args.boundaries}: not a boundaries file (kind {text(f.attrs.get('kind', ''))!r})")
        sweep = json.loads(text(f.attrs["sweep"]))
        param = text(f.attrs["param"])
        units = text(f.attrs.get("param_units", ""))
        names = [a["param"] for a in sweep["axes"] if a["param"] != "apex_height"]
        others = names[:-1]
        recs, b = read_rows(f, others)
        value, kind, height = recs["value"], recs["kind"], recs["apex_height"]
        row_values = {n: recs[n] for n in others}
        limits = read_existence(f)
    fig = fig_out.new_figure(args, (8.0, 6.0))
    ax = fig.subplots()
    xlabel = f"{param} [{units}]" if units else param
    stats = {}
    if args.row is not None:
        sel = b["row"] == args.row
        if not sel.any():
            raise InputError(f"--row {args.row}: no branch in that row (rows 0..{int(b['row'].max()) if b['row'].size else 0})")
        for br in np.unique(b["branch"][sel]):
            s = sel & (b["branch"] == br)
            p, y, st = b["param"][s], b["apex_height"][s], b["stable"][s] == 1
            for mask, style in ((st, "-"), (~st, "--")):
                yy = np.where(mask, y, np.nan)
                ax.plot(p, yy, style, color="k", lw=1.2)
        ax.set_ylabel("fixed point apex height y* [m]")
        title = f"row {args.row}: fixed points (stable solid, unstable dashed)"
        # the row's records
        picked = recs["row"] == args.row
        for n in others:
            title += f", {n} = {b[n][sel][0]:g}"
        for k, (m, c) in MARKERS.items():
            s = picked & (kind == k)
            if s.any():
                ax.plot(value[s], height[s], m, color=c, label=k, ms=7)
        stats = {"row": args.row, "boundaries": int(picked.sum())}
    else:
        if len(others) != 1:
            raise InputError(f"{args.boundaries}: the plane needs exactly one other axis (the sweep has "
                             f"{len(others)}: {', '.join(others) or 'none'}); use --row")
        yname = others[0]
        if args.atlas:
            a = h5.open_hdf5(args.atlas, "stability atlas")
            with a:
                st = (a["fixed_point_stable"][()] == 1).any(axis=-1)
                ys, xs = a[yname][()], a[param][()]
            ax.pcolormesh(xs, ys, st.astype(float), cmap="Greys", vmin=0, vmax=3, shading="nearest")
        for k, (m, c) in MARKERS.items():
            s = kind == k
            if s.any():
                ax.plot(value[s], row_values[yname][s], m, color=c, label=f"{k} ({int(s.sum())})", ms=5)
        for i, e in enumerate(limits):
            ax.axhline(e["value"], ls=":", color="#8c564b", label="existence limit" if i == 0 else None)
        ax.set_ylabel(yname)
        title = f"stability boundaries along {param}"
        stats = {k: int((kind == k).sum()) for k in MARKERS}
        stats["existence"] = [e["value"] for e in limits]
    ax.set_xlabel(xlabel)
    ax.legend(loc="best")
    fig_out.suptitle(fig, args.title or title)
    if args.stats_json:
        fig_out.write_json(args.stats_json, stats)
    fig_out.save_figure(fig, args, fmt)
    return 0


if __name__ == "__main__":
    cli.run(main)
