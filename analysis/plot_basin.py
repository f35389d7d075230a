#!/usr/bin/env python3
"""Plot a 2-D slice of a field of a slipsweep result file (outcome basins and the like).

Examples:
  plot_basin.py results/r.h5 -o basin.png
  plot_basin.py results/r.h5 -o speed.png --field apex_speed --at energy=1860
  plot_basin.py results/r.h5 -o panels.png --facet energy --angle-of-attack
  plot_basin.py results/r.h5 --list-fields

Everything about the fields (names, flag meanings, units, long names) and the axes comes
from the file itself, so a file with a new field or a new reason plots unchanged.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
import slipsweep_env  # noqa: E402  (standard library only)

slipsweep_env.require_packages()  # numpy, h5py, matplotlib: or re-exec, or one line and exit 2

import math  # noqa: E402

import matplotlib  # noqa: E402
import numpy as np  # noqa: E402

import slipsweep_cli as cli  # noqa: E402
import slipsweep_figure as fig_out  # noqa: E402
import slipsweep_hdf5 as h5  # noqa: E402
from slipsweep_cli import InputError, at_items  # noqa: E402
from slipsweep_result import open_result  # noqa: E402

DEFAULT_FIGSIZE = (8.0, 6.0)
STRIP_FIGSIZE = (8.0, 3.0)  # a categorical field over one axis
MAX_PANELS = 16
NOT_COMPUTED = "#d0d0d0"
NO_VALUE = "white"
NOT_PERIODIC = "#efe6d2"  # computed, but the field describes a periodic orbit the run has not
OTHER = "black"
# Colours of flag meanings by name: periodic green, falls red, diverging blue, invalid
# purple, for the outcome classes and the reasons alike. A meaning not listed here (a new
# reason) takes the next colour of FALLBACK_COLORS not already used in the legend.
CATEGORY_COLORS = {
    "periodic": "#1a9850",
    "fall": "#d73027",
    "diverging": "#4575b4",
    "invalid": "#762a83",
    "flight_ground": "#d73027",
    "stance_ground": "#fc8d59",
    "backward": "#7f0000",
    "budget": "#4575b4",
    "unbounded": "#91bfdb",
    "stance_timeout": "#08306b",
    "no_start": "#762a83",
    "converging": "#91cf60",
}
FALLBACK_COLORS = ["#e6ab02", "#1b9e77", "#e7298a", "#a6761d", "#66a61e", "#7570b3",
                   "#666666", "#a6cee3", "#fb9a99", "#d95f02"]
# Fields that describe the periodic orbit: in cells that are not periodic they hold the last
# apex before a fall (apex_height, apex_speed) or 0 (period), so they are masked there
# unless --all-cells is given. The gait fields (docs/model.md, "Gait quantities") are NaN
# there: those cells are drawn as 'not periodic' too, not as cells without a value.
GAIT_FIELDS = ("peak_grf", "stance_time", "flight_time", "duty_factor", "stride_length",
               "max_leg_compression", "liftoff_angle", "average_speed")
PERIODIC_ORBIT_FIELDS = ("apex_height", "apex_speed", "period") + GAIT_FIELDS
GAMMA_AXES = ("gamma_td_deg", "gamma_td")
ALPHA_LABEL = "angle of attack $\\alpha_0$ = 90° − $\\gamma_{td}$ [degree]"


def build_parser():
    p = cli.ArgumentParser(
        prog=os.path.basename(sys.argv[0]),
        description="Plot a 2-D slice of one field of a slipsweep result file (HDF5). "
                    "With two axes the field is drawn over them (first axis on y, second on x); "
                    "with more, fix axes with --at or draw one panel per value with --facet. "
                    "Cells not computed yet (fill value) are grey.",
        epilog="Flag fields (those with CF flag_meanings: outcome, reason) are drawn with "
               "categorical colours and a legend of the cell counts; the other fields with a "
               "colour bar labelled from their long_name and units. "
               f"{', '.join(PERIODIC_ORBIT_FIELDS)} describe the periodic orbit: cells whose "
               "outcome is not periodic are masked (drawn as 'not periodic') unless "
               "--all-cells is given. When RESULT.h5 does not exist but RESULT.h5.partial "
               "does (an interrupted or running sweep), that file is plotted, with a note. "
               "Exit codes: 0 ok, 2 bad input.")
    p.add_argument("result", metavar="RESULT.h5",
                   help="result file of `slipsweep run` (complete or .partial)")
    p.add_argument("--field", default="outcome",
                   help="field to draw (default outcome); --list-fields lists the fields of "
                        "the file")
    p.add_argument("--list-fields", action="store_true",
                   help="print the axes and fields of RESULT.h5 (names, flags, units) and exit")
    p.add_argument("--all-cells", action="store_true",
                   help=f"for {', '.join(PERIODIC_ORBIT_FIELDS)}: draw every computed cell, "
                        "also those that are not periodic (where apex_height and apex_speed "
                        "are those of the last apex before the fall); default: periodic cells "
                        "only")
    p.add_argument("--at", action="append", default=[], metavar="P=V",
                   help="fix axis P at the coordinate nearest to V (in the axis units); "
                        "repeat or separate by commas; with --angle-of-attack also alpha0=V")
    p.add_argument("--facet", metavar="P", default=None,
                   help=f"one panel per value of axis P; of an axis with more than {MAX_PANELS} "
                        "values every n-th value, at most 16 panels (the title says which)")
    p.add_argument("--angle-of-attack", action="store_true",
                   help="show a gamma_td_deg / gamma_td axis as the angle of attack from the "
                        "ground, alpha0 = 90 deg - gamma_td")
    p.add_argument("--transpose", action="store_true",
                   help="swap the plot axes (default: first free axis on y, second on x)")
    p.add_argument("--log", action="store_true",
                   help="logarithmic colour scale for a numeric field")
    p.add_argument("--vmin", type=float, default=None, help="colour scale minimum (numeric fields)")
    p.add_argument("--vmax", type=float, default=None, help="colour scale maximum (numeric fields)")
    p.add_argument("--cmap", default="viridis", help="colour map of numeric fields (default viridis)")
    cli.add_output_arguments(p, DEFAULT_FIGSIZE, required=False)
    p.epilog += (f" Default size: {DEFAULT_FIGSIZE[0]:g} x {DEFAULT_FIGSIZE[1]:g} in, "
                 f"{STRIP_FIGSIZE[0]:g} x {STRIP_FIGSIZE[1]:g} in for a categorical strip, "
                 "scaled with the number of panels for --facet. -o is required unless "
                 "--list-fields is given.")
    return p


# --- selection -----------------------------------------------------------------------------

def gamma_axis(result):
    for name in GAMMA_AXES:
        i = result.axis_index(name)
        if i is not None:
            return i
    return None


def resolve_axis(result, name, opt, value=None):
    """Axis index of `name` (alpha0 maps to the gamma axis) and `value` in its units."""
    i = result.axis_index(name)
    if i is None and name == "alpha0":
        i = gamma_axis(result)
        if i is not None and value is not None:
            deg = 90.0 - value
            value = deg if result.axes[i].name == "gamma_td_deg" else math.radians(deg)
    if i is None:
        raise InputError(f"{opt} {name}: not an axis of {result.path} "
                         f"(axes: {result.axis_names()})")
    return i, value


def parse_at(items, result):
    fixed = {}
    for item, name, value in at_items(items):
        i, v = resolve_axis(result, name, "--at", value)
        if i in fixed:
            raise InputError(f"--at {item}: axis {result.axes[i].name} is already fixed")
        values = result.axes[i].values
        j = int(np.nanargmin(np.abs(values - v)))
        fixed[i] = {"index": j, "requested": value, "requested_as": name, "auto": False}
    return fixed


def select(args, result):
    ndim = len(result.axes)
    if ndim == 0:
        raise InputError(f"{result.path}: a sweep without axes (a single run): nothing to plot")
    fixed = parse_at(args.at, result)
    facet = None
    if args.facet is not None:
        facet, _ = resolve_axis(result, args.facet.strip(), "--facet")
        if facet in fixed:
            raise InputError(f"--facet {args.facet}: that axis is also fixed with --at")
    free = [i for i in range(ndim) if i not in fixed and i != facet]
    if len(free) > 2:  # single-valued axes need no --at
        for i in list(free):
            if len(free) > 2 and len(result.axes[i]) == 1:
                fixed[i] = {"index": 0, "requested": None, "requested_as": None, "auto": True}
                free.remove(i)
    if len(free) > 2:
        names = ", ".join(result.axes[i].name for i in free)
        raise InputError(f"{result.path} has {len(free)} free axes ({names}): fix all but two "
                         f"with --at P=VALUE or draw panels of one with --facet P")
    if not free:
        raise InputError("nothing left to plot: --at and --facet use every axis of "
                         f"{result.path} (axes: {result.axis_names()})")
    if args.transpose and len(free) == 2:
        free = [free[1], free[0]]
    return fixed, facet, free


class PlotAxis:
    """A coordinate as drawn: values (maybe alpha0), label, sort order, cell edges, scale."""

    def __init__(self, axis, angle_of_attack):
        self.axis = axis
        values = axis.values
        self.name, self.units, self.label = axis.name, axis.units, axis.label()
        if angle_of_attack and axis.name in GAMMA_AXES:
            deg = values if axis.name == "gamma_td_deg" else np.degrees(values)
            values = 90.0 - deg
            self.name, self.units, self.label = "alpha0", "degree", ALPHA_LABEL
        self.order = np.argsort(values, kind="stable")
        self.values = values[self.order]
        self.edges, self.log = cell_edges(self.values)

    def display(self, i):
        """Displayed value of file index i."""
        v = self.axis.values[i]
        if self.name == "alpha0":
            v = 90.0 - (v if self.axis.name == "gamma_td_deg" else math.degrees(v))
        return float(v)


def cell_edges(v):
    """Cell edges halfway between increasing coordinates (geometric for log-spaced ones)."""
    v = np.asarray(v, dtype=np.float64)
    if len(v) == 1:
        h = 0.5 if v[0] == 0 else 0.05 * abs(v[0])
        return np.array([v[0] - h, v[0] + h]), False
    d = np.diff(v)
    log = False
    if len(v) >= 3 and np.all(v > 0):
        ld = np.diff(np.log(v))
        lin_uniform = np.allclose(d, d.mean(), rtol=1e-6, atol=0)
        log = (not lin_uniform) and np.all(ld > 0) and np.allclose(ld, ld.mean(), rtol=1e-6)
    if log:
        lv = np.log(v)
        mids = 0.5 * (lv[1:] + lv[:-1])
        e = np.concatenate([[lv[0] - (mids[0] - lv[0])], mids, [lv[-1] + (lv[-1] - mids[-1])]])
        return np.exp(e), True
    mids = 0.5 * (v[1:] + v[:-1])
    first = v[0] - (mids[0] - v[0]) if mids[0] != v[0] else v[0] - 0.5
    last = v[-1] + (v[-1] - mids[-1]) if mids[-1] != v[-1] else v[-1] + 0.5
    return np.concatenate([[first], mids, [last]]), False


# --- counting ------------------------------------------------------------------------------

def categorical_codes(field, data, missing):
    """Codes 0..n-1 of the categories, n for values outside flag_values; masked when missing."""
    n = len(field.categories)
    codes = np.full(data.shape, n, dtype=np.int16)
    for k, fv in enumerate(field.flag_values):
        codes[data == fv] = k
    return np.ma.masked_array(codes, mask=missing)


def categorical_counts(field, codes):
    n = len(field.categories)
    filled = codes.filled(-1)
    counts = {name: int(np.count_nonzero(filled == k)) for k, name in enumerate(field.categories)}
    other = int(np.count_nonzero(filled == n))
    if other:
        counts["other"] = other
    counts["not computed"] = int(np.count_nonzero(np.ma.getmaskarray(codes)))
    return counts


def numeric_counts(values, not_computed, no_value, not_periodic):
    ok = ~(not_computed | no_value | not_periodic)
    out = {"counts": {"computed": int(np.count_nonzero(~not_computed)),
                      "no value": int(np.count_nonzero(no_value)),
                      "not computed": int(np.count_nonzero(not_computed))}}
    if np.any(not_periodic):
        out["counts"]["not periodic"] = int(np.count_nonzero(not_periodic))
    if np.any(ok):
        v = values[ok]
        out.update(min=fig_out.json_float(v.min()), max=fig_out.json_float(v.max()),
                   mean=fig_out.json_float(v.mean()))
    else:
        out.update(min=None, max=None, mean=None)
    return out


# --- drawing -------------------------------------------------------------------------------

def category_colors(field):
    """A colour per flag meaning: CATEGORY_COLORS by name, else the next unused fallback."""
    known = [CATEGORY_COLORS.get(name) for name in field.categories]
    spare = [c for c in FALLBACK_COLORS if c not in known]
    colors = []
    for c in known:
        if c is None:
            c = spare.pop(0) if spare else FALLBACK_COLORS[len(colors) % len(FALLBACK_COLORS)]
        colors.append(c)
    return colors


def draw_categorical(ax, field, codes, xa, ya):
    from matplotlib.colors import BoundaryNorm, ListedColormap
    n = len(field.categories)
    cmap = ListedColormap(category_colors(field) + [OTHER])
    cmap.set_bad(NOT_COMPUTED)
    norm = BoundaryNorm(np.arange(-0.5, n + 1.0, 1.0), cmap.N)
    draw_mesh(ax, codes, xa, ya, cmap, norm)


def draw_mesh(ax, c, xa, ya, cmap, norm):
    if ya is None:  # 1 axis: a strip
        c = c.reshape(1, -1)
        m = ax.pcolormesh(xa.edges, [0.0, 1.0], c, cmap=cmap, norm=norm, shading="flat",
                          rasterized=True)
        ax.set_yticks([])
        ax.set_ylim(0, 1)
        ax.set_box_aspect(0.12)
    else:
        m = ax.pcolormesh(xa.edges, ya.edges, c, cmap=cmap, norm=norm, shading="flat",
                          rasterized=True)
        ax.set_ylim(ya.edges[0], ya.edges[-1])
        if ya.log:
            ax.set_yscale("log")
    ax.set_xlim(xa.edges[0], xa.edges[-1])
    if xa.log:
        ax.set_xscale("log")
    return m


def draw_numeric(ax, values, not_computed, no_value, not_periodic, xa, ya, cmap, norm):
    from matplotlib.colors import ListedColormap, LogNorm, Normalize
    import matplotlib.transforms as mtransforms
    masked = np.ma.masked_array(values, mask=not_computed | no_value | not_periodic)
    if ya is None:  # 1 axis: a line, gaps where there is no value
        ax.plot(xa.values, masked.filled(np.nan), "-o", ms=3, lw=1.2, color="#2b5c8a")
        trans = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
        if np.any(not_computed):
            ax.plot(xa.values[not_computed], np.full(np.count_nonzero(not_computed), 0.02),
                    "s", ms=5, color="#909090", transform=trans, clip_on=False)
        ax.set_xlim(xa.edges[0], xa.edges[-1])
        if xa.log:
            ax.set_xscale("log")
        if isinstance(norm, LogNorm):
            ax.set_yscale("log")
        return None
    cm = matplotlib.colormaps[cmap].copy()
    cm.set_bad(NO_VALUE)
    m = draw_mesh(ax, masked, xa, ya, cm, norm)
    for mask, color in ((not_computed, NOT_COMPUTED), (not_periodic, NOT_PERIODIC)):
        if np.any(mask):
            draw_mesh(ax, np.ma.masked_array(np.zeros(values.shape), mask=~mask),
                      xa, ya, ListedColormap([color]), Normalize(0, 1))
    return m


def legend_outside(ax, handles, title=None):
    return ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                     borderaxespad=0.0, fontsize=8, title=title, title_fontsize=8,
                     frameon=False)


def main():
    args = build_parser().parse_args()
    fmt = None if args.list_fields else cli.check_output_arguments(args)
    path = args.result
    partial = h5.partial_instead(path)
    if partial is not None:
        cli.note(f"{path} does not exist; plotting {partial}, the file of an interrupted or "
                 "running sweep (cells not computed yet are grey)")
        path = partial
    result = open_result(path)
    try:
        if args.list_fields:
            print("\n".join(result.describe()))
            return 0
        return plot(args, fmt, result)
    finally:
        result.close()


def plot(args, fmt, result):
    field = result.fields.get(args.field)
    if field is None:
        raise InputError(f"--field {args.field}: no such field in {result.path} "
                         f"(fields: {result.field_names()})")
    if args.angle_of_attack and gamma_axis(result) is None:
        raise InputError(f"--angle-of-attack: {result.path} has no gamma_td_deg or gamma_td "
                         f"axis (axes: {result.axis_names()})")
    if field.categorical and (args.log or args.vmin is not None or args.vmax is not None):
        raise InputError(f"--log/--vmin/--vmax: {field.name} is categorical")
    if not field.categorical and args.cmap not in matplotlib.colormaps:
        raise InputError(f"--cmap {args.cmap}: unknown colour map")
    fixed, facet, free = select(args, result)
    ndim = len(result.axes)
    from matplotlib.colors import LogNorm, Normalize  # the input is fine: now the slow imports
    from matplotlib.patches import Patch

    # read the slice: fixed axes by index, the others whole
    idx = tuple(fixed[i]["index"] if i in fixed else slice(None) for i in range(ndim))
    data = np.asarray(field.dset[idx])
    kept = [i for i in range(ndim) if i not in fixed]  # dims of `data`, file order
    want = ([facet] if facet is not None else []) + free  # -> (facet, y, x) or (facet, x)
    data = np.transpose(data, [kept.index(i) for i in want])
    missing = field.missing(data)
    not_computed = missing
    if not field.categorical and "outcome" in result.fields and field.name != "outcome":
        of = result.fields["outcome"]
        odata = np.transpose(np.asarray(of.dset[idx]), [kept.index(i) for i in want])
        not_computed = of.missing(odata)
    no_value = missing & ~not_computed
    # cells that are not periodic, for the fields of the periodic orbit (unless --all-cells)
    not_periodic = np.zeros(data.shape, dtype=bool)
    periodic_only = (not field.categorical and field.name in PERIODIC_ORBIT_FIELDS
                     and (not args.all_cells or field.name in GAIT_FIELDS))
    flag = result.periodic_flag() if periodic_only else None
    if flag is not None:
        pf, pv = flag
        pdata = np.transpose(np.asarray(pf.dset[idx]), [kept.index(i) for i in want])
        if field.name in GAIT_FIELDS:  # NaN exactly where the run is not periodic
            not_periodic = (pdata != pv) & ~not_computed
            no_value &= ~not_periodic
        else:
            not_periodic = (pdata != pv) & ~not_computed & ~no_value

    # the plot axes: y = free[0], x = free[1] (or x = free[0] alone); sorted coordinates
    if len(free) == 2:
        ya = PlotAxis(result.axes[free[0]], args.angle_of_attack)
        xa = PlotAxis(result.axes[free[1]], args.angle_of_attack)
        sort = (np.ix_(ya.order, xa.order))
    else:
        ya = None
        xa = PlotAxis(result.axes[free[0]], args.angle_of_attack)
        sort = (xa.order,)
    fa = PlotAxis(result.axes[facet], args.angle_of_attack) if facet is not None else None

    def panel_index(p):
        """File index along the facet axis of panel p."""
        return fa.order[shown[p]]

    def panel_data(arr, p):
        a = arr[panel_index(p)] if fa is not None else arr
        return a[sort]

    # at most MAX_PANELS panels: every step-th value of a longer facet axis
    facet_step = math.ceil(len(fa.values) / MAX_PANELS) if fa is not None else 1
    shown = list(range(0, len(fa.values), facet_step)) if fa is not None else [0]
    n_panels = len(shown)
    stats = {"file": result.path, "field": field.name,
             "type": "categorical" if field.categorical else "numeric",
             "shape": list(result.shape),
             "axes": [a.name for a in result.axes],
             "x": xa.name, "y": ya.name if ya is not None else None,
             "fixed": [{"axis": result.axes[i].name, "index": f["index"],
                        "value": float(result.axes[i].values[f["index"]]),
                        "requested": f["requested"], "requested_as": f["requested_as"]}
                       for i, f in sorted(fixed.items())],
             "facet": fa.axis.name if fa is not None else None,
             "facet_step": facet_step if fa is not None else None,
             "labels": {"x": xa.label, "y": ya.label if ya is not None else None,
                        "field": field.label()},
             "cells": int(data.size)}

    # figure layout
    if fa is not None:
        ncols = int(math.ceil(math.sqrt(n_panels)))
        nrows = int(math.ceil(n_panels / ncols))
        default = (min(3.0 * ncols + 2.2, 20.0), min(2.6 * nrows + 1.2, 16.0))
    else:
        ncols = nrows = 1
        default = STRIP_FIGSIZE if (ya is None and field.categorical) else DEFAULT_FIGSIZE
    fig = fig_out.new_figure(args, default)
    axs = fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False)
    for k in range(n_panels, nrows * ncols):
        axs.flat[k].set_visible(False)
    panel_axes = [axs.flat[k] for k in range(n_panels)]

    if field.categorical:
        all_codes = categorical_codes(field, data, missing)
        stats["counts"] = categorical_counts(field, all_codes)
        stats["colors"] = dict(zip(field.categories, category_colors(field)))
        panels = []
        for p, ax in enumerate(panel_axes):
            codes = panel_data(all_codes, p)
            draw_categorical(ax, field, codes, xa, ya)
            if fa is not None:
                panels.append({"value": float(fa.axis.values[panel_index(p)]),
                               "counts": categorical_counts(field, codes)})
        if panels:
            stats["panels"] = panels
        counts = stats["counts"]
        handles = [Patch(facecolor=c, edgecolor="0.3", linewidth=0.5,
                         label=f"{name} ({counts[name]})")
                   for name, c in zip(field.categories, category_colors(field))]
        if counts.get("other"):
            handles.append(Patch(facecolor=OTHER, edgecolor="0.3", linewidth=0.5,
                                 label=f"other value ({counts['other']})"))
        if counts["not computed"]:
            handles.append(Patch(facecolor=NOT_COMPUTED, edgecolor="0.3", linewidth=0.5,
                                 label=f"not computed ({counts['not computed']})"))
        legend_outside(axs[0, ncols - 1] if fa is not None else panel_axes[0], handles,
                       title=field.name + (" (all panels)" if fa is not None else ""))
    else:
        values = data.astype(np.float64)
        stats.update(numeric_counts(values, not_computed, no_value, not_periodic))
        stats["cells_shown"] = "periodic" if flag is not None else "all"
        ok = ~(not_computed | no_value | not_periodic)
        finite = values[ok & np.isfinite(values)]
        if args.log:
            finite = finite[finite > 0]
        vmin = args.vmin if args.vmin is not None else (finite.min() if finite.size else None)
        vmax = args.vmax if args.vmax is not None else (finite.max() if finite.size else None)
        if vmin is None or vmax is None:
            vmin, vmax = (1.0, 10.0) if args.log else (0.0, 1.0)
        if args.log and vmin <= 0:
            raise InputError("--log: the colour scale needs positive values")
        if vmax <= vmin:
            vmin, vmax = (vmin / 2, vmin * 2) if args.log else (vmin - 0.5, vmin + 0.5)
        norm = LogNorm(vmin, vmax) if args.log else Normalize(vmin, vmax)
        mappable = None
        for p, ax in enumerate(panel_axes):
            m = draw_numeric(ax, panel_data(values, p), panel_data(not_computed, p),
                             panel_data(no_value, p), panel_data(not_periodic, p), xa, ya,
                             args.cmap, norm)
            mappable = mappable or m
            if ya is None and (args.vmin is not None or args.vmax is not None):
                ax.set_ylim(vmin, vmax)
        if mappable is not None:
            cb = fig.colorbar(mappable, ax=panel_axes, shrink=1.0 if fa is None else 0.9)
            cb.set_label(field.label(), fontsize=9)
        c = stats["counts"]
        handles = []
        if c["not computed"]:
            handles.append(Patch(facecolor=NOT_COMPUTED, edgecolor="0.3", linewidth=0.5,
                                 label=f"not computed ({c['not computed']})"))
        if c["no value"] and ya is not None:
            handles.append(Patch(facecolor=NO_VALUE, edgecolor="0.3", linewidth=0.5,
                                 label=f"no value ({c['no value']})"))
        if c.get("not periodic") and ya is not None:
            handles.append(Patch(facecolor=NOT_PERIODIC, edgecolor="0.3", linewidth=0.5,
                                 label=f"not periodic ({c['not periodic']})"))
        if handles:
            panel_axes[0].legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, 1.0),
                                 ncol=2, fontsize=7, frameon=False, borderaxespad=0.2)

    # labels: one x and one y label for all panels (per-panel labels of a grid overlap)
    y_label = ya.label if ya is not None else (None if field.categorical else field.label())
    titles = []
    for p, ax in enumerate(panel_axes):
        if p + ncols >= n_panels:  # the lowest panel of its column shows the tick labels
            ax.xaxis.set_tick_params(labelbottom=True)
        if fa is not None:
            titles.append(f"{fa.name} = {fig_out.format_value(fa.display(panel_index(p)), fa.units)}")
            ax.set_title(titles[-1], fontsize=9)
        else:
            ax.set_xlabel(xa.label, fontsize=9)
            if y_label:
                ax.set_ylabel(y_label, fontsize=9)
        ax.tick_params(labelsize=8)
    if fa is not None:
        fig.supxlabel(xa.label, fontsize=9)
        if y_label:
            fig.supylabel(y_label, fontsize=9)
        stats["panel_titles"] = titles
    stats["xlabels_drawn"] = sum(1 for ax in panel_axes if ax.get_xlabel()) + (1 if fa is not None else 0)

    title = args.title if args.title is not None else \
        title_text(result, field, fixed, flag is not None)
    if fa is not None and facet_step > 1 and args.title is None:
        title += (f"\npanels: every {facet_step}{ordinal_suffix(facet_step)} of the {len(fa.values)} values "
                  f"of {fa.name} (at most {MAX_PANELS} panels)")
    fig_out.suptitle(fig, title)
    if args.stats_json:
        fig_out.write_json(args.stats_json, stats)
    fig_out.save_figure(fig, args, fmt)
    return 0


def ordinal_suffix(n):
    """'nd' for 2, 'rd' for 3, 'th' for 4 and 11-13, ..."""
    return "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")


def title_text(result, field, fixed, periodic_only=False):
    lines = [f"{result.title}: {field.name} ({field.long_name})"]
    at = []
    for i, f in sorted(fixed.items()):
        a = result.axes[i]
        used = float(a.values[f["index"]])
        s = f"{a.name} = {fig_out.format_value(used, a.units)}"
        if f["requested_as"] == "alpha0":
            s += f" (nearest to alpha0 = {fig_out.format_value(f['requested'], 'degree')})"
        elif f["requested"] is not None and f["requested"] != used:
            s += f" (nearest to {fig_out.format_value(f['requested'], a.units)})"
        at.append(s)
    if at:
        lines.append("at " + ", ".join(at))
    model = result.model_summary(exclude={a.name for a in result.axes})
    if model:
        lines.append(model)
    if periodic_only:
        lines.append("periodic cells only (--all-cells shows every cell)")
    if result.complete is False:
        lines.append("incomplete run: grey cells are not computed yet")
    return "\n".join(lines)


if __name__ == "__main__":
    cli.run(main)
