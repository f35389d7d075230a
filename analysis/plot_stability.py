#!/usr/bin/env python3
"""Plot a stability atlas (`slipsweep fixedpoints`): where a stable fixed point of the apex
map exists, its spectral radius (0 to 1, a sequential colour map); cells whose fixed points are
all unstable and cells without any in two neutral colours, with counts in the legend.

Examples:
  plot_stability.py results/seyfarth2002_fixedpoints.h5 -o atlas.png --angle-of-attack
  plot_stability.py results/damped_torque_fixedpoints.h5 -o atlas.png --facet gamma_td_deg
  plot_stability.py results/damped_torque_fixedpoints.h5 -o atlas.png --at gamma_td_deg=22 --unstable-radius

A cell with several stable fixed points shows the smallest spectral radius.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
import slipsweep_env  # noqa: E402  (standard library only)

slipsweep_env.require_packages()  # numpy, h5py, matplotlib: or re-exec, or one line and exit 2

import math  # noqa: E402

import numpy as np  # noqa: E402

import slipsweep_cli as cli  # noqa: E402
import slipsweep_figure as fig_out  # noqa: E402
import slipsweep_hdf5 as h5  # noqa: E402
from slipsweep_cli import InputError, at_items  # noqa: E402

DEFAULT_FIGSIZE = (8.0, 6.0)
MAX_PANELS = 16
ONLY_UNSTABLE = "#8c8c8c"  # neutral dark grey
NONE = "#e4e4e4"           # neutral light grey
CMAP = "viridis"
UNSTABLE_CMAP = "YlOrRd"
GAMMA_AXES = ("gamma_td_deg", "gamma_td")
ALPHA_LABEL = "angle of attack $\\alpha_0$ = 90° − $\\gamma_{td}$ [degree]"


def build_parser():
    p = cli.ArgumentParser(
        description="Plot the stability atlas of `slipsweep fixedpoints`: the spectral radius of "
                    "the stable fixed point of the apex map where one exists; cells with only "
                    "unstable fixed points and cells without one in two neutral colours.",
        epilog="--stats-json writes the cell counts. Exit codes: 0 ok, 2 bad input, 1 other failure.")
    p.add_argument("atlas", help="HDF5 file written by slipsweep fixedpoints")
    cli.add_output_arguments(p, DEFAULT_FIGSIZE)
    p.add_argument("--at", action="append", default=[], metavar="P=V",
                   help="fix an axis at its grid value nearest to V (repeat, or separate by commas)")
    p.add_argument("--facet", metavar="P", default=None, help=f"one panel per value of axis P; of an axis with more than {MAX_PANELS} "
                   "values every n-th value (the title says which)")
    p.add_argument("--unstable-radius", action="store_true",
                   help="colour cells with only unstable fixed points by their smallest spectral radius "
                        "(1 to 10, log scale, a second colour bar) instead of one grey: shows ridges of "
                        "weakly unstable gaits")
    p.add_argument("--angle-of-attack", action="store_true",
                   help="show a gamma_td_deg / gamma_td axis as the angle of attack 90° - gamma_td")
    return p


class Atlas:
    def __init__(self, path):
        self.path = path
        f = h5.open_hdf5(path, h5.KIND_ATLAS)
        self.file = f
        h5.check_input_file(path)
        if h5.file_kind(f) != h5.KIND_ATLAS:
            found = h5.file_kind(f)
            f.close()
            raise InputError(f"{path}: not a stability atlas (kind {found!r}, expected {h5.KIND_ATLAS!r}); "
                             "write one with slipsweep fixedpoints")
        for name in ("fixed_point_count", "fixed_point_stable", "fixed_point_spectral_radius"):
            if name not in f:
                f.close()
                raise InputError(f"{path}: not a complete stability atlas (no dataset '{name}')")
        count = f["fixed_point_count"]
        self.count = np.asarray(count[()], dtype=np.int64)
        self.stable = np.asarray(f["fixed_point_stable"][()])
        self.radius = np.asarray(f["fixed_point_spectral_radius"][()], dtype=np.float64)
        self.axes = []
        for dim in count.dims:
            if len(dim) == 0:
                raise InputError(f"{path}: a grid dimension of 'fixed_point_count' has no coordinate")
            scale = dim[0]
            units, long_name = h5.describe(scale)
            self.axes.append((h5.dataset_name(scale), np.asarray(scale[()], dtype=np.float64), units, long_name))
        self.title = h5.attr_str(f, "title") or os.path.basename(path)
        f.close()

    def axis_index(self, name):
        for i, a in enumerate(self.axes):
            if a[0] == name or (name in ("alpha0",) and a[0] in GAMMA_AXES):
                return i
        raise InputError(f"{self.path}: no axis '{name}' (axes: {', '.join(a[0] for a in self.axes) or 'none'})")


def parse_at(items, atlas):
    fixed = {}
    for _, name, v in at_items(items):
        i = atlas.axis_index(name)
        values = atlas.axes[i][1]
        if name == "alpha0":
            v = 90.0 - v if atlas.axes[i][0] == "gamma_td_deg" else math.radians(90.0 - v)
        fixed[i] = int(np.argmin(np.abs(values - v)))
    return fixed


def classes(stable, radius, count):
    """Per cell: the smallest spectral radius of a stable fixed point (NaN if none), and the
    masks of cells with only unstable fixed points and with none."""
    st = stable == 1
    rho = np.where(st, radius, np.inf).min(axis=-1)
    has_stable = np.isfinite(rho)
    rho = np.where(has_stable, rho, np.nan)
    only_unstable = ~has_stable & (count > 0)
    none = ~has_stable & (count == 0)
    return rho, has_stable, only_unstable, none


def edges(v):
    v = np.asarray(v, dtype=np.float64)
    if len(v) == 1:
        h = 0.5 if v[0] == 0 else 0.05 * abs(v[0])
        return np.array([v[0] - h, v[0] + h])
    mids = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mids[0] - v[0])], mids, [v[-1] + (v[-1] - mids[-1])]])


def display_axis(axis, aoa):
    name, values, units, long_name = axis
    label = f"{long_name} [{units}]" if units and units != "1" else long_name
    if aoa and name in GAMMA_AXES:
        deg = values if name == "gamma_td_deg" else np.degrees(values)
        return 90.0 - deg, ALPHA_LABEL
    return values, label


def main():
    args = build_parser().parse_args()
    fmt = cli.check_output_arguments(args)
    atlas = Atlas(args.atlas)
    if args.angle_of_attack and not any(a[0] in GAMMA_AXES for a in atlas.axes):
        raise InputError(f"--angle-of-attack: {atlas.path} has no gamma_td_deg or gamma_td axis")
    fixed = parse_at(args.at, atlas)
    facet = None
    if args.facet:
        facet = atlas.axis_index(args.facet.strip())
        if facet in fixed:
            raise InputError(f"--facet {args.facet}: that axis is also fixed with --at")
    free = [i for i in range(len(atlas.axes)) if i not in fixed and i != facet and len(atlas.axes[i][1]) > 1]
    single = [i for i in range(len(atlas.axes)) if i not in fixed and i != facet and len(atlas.axes[i][1]) == 1]
    for i in single:
        fixed[i] = 0
    if len(free) > 2:
        raise InputError(f"{len(free)} axes left ({', '.join(atlas.axes[i][0] for i in free)}): fix all but two "
                         "with --at P=VALUE or draw panels of one with --facet P")
    if not free:
        raise InputError("nothing left to plot: --at and --facet use every axis")

    rho, has_stable, only_unstable, none = classes(atlas.stable, atlas.radius, atlas.count)
    weakest = np.where(atlas.stable == 0, atlas.radius, np.inf).min(axis=-1)  # least unstable
    weakest = np.where(only_unstable & np.isfinite(weakest), weakest, np.nan)
    # at most MAX_PANELS panels: every step-th value of a longer facet axis
    facet_step = math.ceil(len(atlas.axes[facet][1]) / MAX_PANELS) if facet is not None else 1
    panels = range(0, len(atlas.axes[facet][1]), facet_step) if facet is not None else [None]
    titles = []
    import matplotlib.colors as mcolors
    import matplotlib.patches as mpatches
    fig = fig_out.new_figure(args, DEFAULT_FIGSIZE)
    n = len(panels)
    cols = min(n, 4)
    rows = int(math.ceil(n / cols))
    axs = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).reshape(-1)
    cmap = matplotlib_cmap()
    norm = mcolors.Normalize(0.0, 1.0)
    totals = {"stable": 0, "only_unstable": 0, "none": 0}
    mesh = umesh = None
    for k, p in enumerate(panels):
        index = [slice(None)] * len(atlas.axes)
        for i, j in fixed.items():
            index[i] = j
        if facet is not None:
            index[facet] = p
        sel = tuple(index)
        r, s, u, z, w = rho[sel], has_stable[sel], only_unstable[sel], none[sel], weakest[sel]
        order = [i for i in range(len(atlas.axes)) if isinstance(index[i], slice)]
        if len(free) == 1:
            r, s, u, z, w = (a[np.newaxis, :] for a in (r, s, u, z, w))
            ya, xa = None, free[0]
        else:
            ya, xa = order[0], order[1]
        totals["stable"] += int(s.sum())
        totals["only_unstable"] += int(u.sum())
        totals["none"] += int(z.sum())
        ax = axs[k]
        xv, xl = display_axis(atlas.axes[xa], args.angle_of_attack)
        xo = np.argsort(xv, kind="stable")
        if ya is not None:
            yv, yl = display_axis(atlas.axes[ya], args.angle_of_attack)
            yo = np.argsort(yv, kind="stable")
        else:
            yv, yl, yo = np.array([0.0]), "", np.array([0])
        r, s, u, z, w = (a[np.ix_(yo, xo)] for a in (r, s, u, z, w))
        xe, ye = edges(xv[xo]), edges(yv[yo])
        neutral = np.where(u, 1.0, np.where(z, 0.0, np.nan))
        ax.pcolormesh(xe, ye, np.ma.masked_invalid(neutral),
                      cmap=mcolors.ListedColormap([NONE, ONLY_UNSTABLE]), vmin=0, vmax=1, shading="flat")
        if args.unstable_radius:
            umesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(w), cmap=UNSTABLE_CMAP,
                                  norm=mcolors.LogNorm(1.0, 10.0), shading="flat")
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(r), cmap=cmap, norm=norm, shading="flat")
        ax.set_xlabel(xl, fontsize=8)
        if ya is not None:
            ax.set_ylabel(yl, fontsize=8)
        else:
            ax.set_yticks([])
        ax.tick_params(labelsize=7)
        if facet is not None:
            fv, fl = display_axis(atlas.axes[facet], args.angle_of_attack)
            aoa = args.angle_of_attack and atlas.axes[facet][0] in GAMMA_AXES
            name, units = ("alpha0", "degree") if aoa else (atlas.axes[facet][0], atlas.axes[facet][2])
            titles.append(f"{name} = {fig_out.format_value(float(fv[p]), units)}")
            ax.set_title(titles[-1], fontsize=8)
    for ax in axs[n:]:
        ax.set_visible(False)
    cbar = fig.colorbar(mesh, ax=list(axs[:n]), shrink=0.85)
    cbar.set_label("spectral radius of the stable fixed point", fontsize=8)
    if args.unstable_radius:
        ucbar = fig.colorbar(umesh, ax=list(axs[:n]), shrink=0.85, extend="max")
        ucbar.set_label("smallest spectral radius, only unstable fixed points", fontsize=8)
    handles = [mpatches.Patch(color=cmap(0.4), label=f"stable fixed point ({totals['stable']} cells)"),
               mpatches.Patch(color=matplotlib_cmap(UNSTABLE_CMAP)(0.5) if args.unstable_radius else ONLY_UNSTABLE,
                              label=f"only unstable fixed points ({totals['only_unstable']})"),
               mpatches.Patch(color=NONE, label=f"no fixed point ({totals['none']})")]
    if len(axs) > n:  # a spare panel of the facet grid holds the legend
        axs[n].set_visible(True)
        axs[n].axis("off")
        axs[n].legend(handles=handles, loc="center", fontsize=7.5, frameon=False)
    else:  # below the last panel, inside the constrained layout
        axs[n - 1].legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1),
                          ncol=3 if n == 1 else 1, fontsize=7.5, frameon=False)
    fixed_text = ", ".join(f"{atlas.axes[i][0]} = {atlas.axes[i][1][j]:g}" for i, j in fixed.items()
                           if len(atlas.axes[i][1]) > 1)
    title = args.title if args.title is not None else \
        f"{atlas.title}: fixed points of the apex map" + (f"\n{fixed_text}" if fixed_text else "")
    if facet_step > 1 and args.title is None:
        nth = f"{facet_step}{'nd' if facet_step == 2 else 'rd' if facet_step == 3 else 'th'}"
        title += (f"\npanels: every {nth} of the {len(atlas.axes[facet][1])} values of "
                  f"{atlas.axes[facet][0]} (at most {MAX_PANELS} panels)")
    fig_out.suptitle(fig, title)
    if args.stats_json:
        fig_out.write_json(args.stats_json, {"cells_with_stable_fixed_point": totals["stable"],
                                             "cells_with_only_unstable_fixed_points": totals["only_unstable"],
                                             "cells_without_fixed_point": totals["none"],
                                             "facet_step": facet_step if facet is not None else None,
                                             "panel_titles": titles})
    fig_out.save_figure(fig, args, fmt)
    return 0


def matplotlib_cmap(name=CMAP):
    import matplotlib
    return matplotlib.colormaps[name] if hasattr(matplotlib, "colormaps") else matplotlib.cm.get_cmap(name)


if __name__ == "__main__":
    cli.run(main)
