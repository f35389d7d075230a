#!/usr/bin/env python3
"""Plot an apex return map written by `slipsweep returnmap`: y_{i+1} against y_i, the
identity line and the fixed points (filled: stable, |slope| < 1; open: unstable).

Example:
  plot_return_map.py rm.h5 -o return_map.png --stats-json fixed_points.json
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
from slipsweep_series import load_returnmap, model_title  # noqa: E402

DEFAULT_FIGSIZE = (7.0, 6.0)
MAP_COLOR = "#2b5c8a"
STABLE_COLOR = "#1a9850"
UNSTABLE_COLOR = "#d73027"


def build_parser():
    p = cli.ArgumentParser(
        prog=os.path.basename(sys.argv[0]),
        description="Plot the apex return map of `slipsweep returnmap`: next apex height against "
                    "apex height, the identity line and the fixed points, found at the sign "
                    "changes of y_out - y_in between consecutive samples (linear interpolation) "
                    "with the slope of a local quadratic fit; stable (|slope| < 1) filled, "
                    "unstable open.",
        epilog="--stats-json writes the fixed points as a JSON list of "
               '{"apex_height": .., "slope": .., "stable": ..}. Exit codes: 0 ok, 2 bad input.')
    p.add_argument("returnmap", metavar="RETURNMAP.h5", help="output of `slipsweep returnmap`")
    cli.add_output_arguments(p, DEFAULT_FIGSIZE)
    return p


def fixed_points(y_in, y_out):
    """Fixed points of a sampled map y_out(y_in): [{'apex_height', 'slope', 'stable'}].

    A fixed point lies where d = y_out - y_in changes sign between two consecutive samples
    that both have a next apex (or where d is exactly 0 at a sample). Its height is the
    linear interpolation of the zero of d; the slope dy_out/dy_in there is the derivative of
    a quadratic fitted to the four samples nearest to it inside the same stretch of samples
    with a next apex, or the secant when that stretch has only two.
    """
    order = np.argsort(y_in, kind="stable")
    y_in, y_out = np.asarray(y_in, float)[order], np.asarray(y_out, float)[order]
    ok = np.isfinite(y_in) & np.isfinite(y_out)
    d = y_out - y_in
    n = len(y_in)
    found = []  # (y*, a, b): the bracket of samples a <= b
    for i in range(n):
        if not ok[i]:
            continue
        if d[i] == 0.0:
            found.append((y_in[i], i, i))
            continue
        if i + 1 < n and ok[i + 1] and d[i + 1] != 0.0 and (d[i] < 0) != (d[i + 1] < 0) \
                and y_in[i + 1] > y_in[i]:
            ys = y_in[i] - d[i] * (y_in[i + 1] - y_in[i]) / (d[i + 1] - d[i])
            found.append((ys, i, i + 1))
    result = []
    for ys, a, b in found:
        s0, s1 = a, b  # the stretch of samples with a next apex around the bracket
        while s0 > 0 and ok[s0 - 1]:
            s0 -= 1
        while s1 + 1 < n and ok[s1 + 1]:
            s1 += 1
        idx = np.arange(s0, s1 + 1)
        idx = np.sort(idx[np.argsort(np.abs(y_in[idx] - ys), kind="stable")[:4]])
        xs, vs = y_in[idx], y_out[idx]
        if len(xs) >= 3 and np.unique(xs).size >= 3:
            _, c1, _ = np.polyfit(xs - ys, vs, 2)
            slope = float(c1)  # derivative at ys (shifted abscissa)
        elif len(xs) >= 2 and xs[-1] != xs[0]:
            slope = float((vs[-1] - vs[0]) / (xs[-1] - xs[0]))
        else:
            slope = float("nan")
        result.append({"apex_height": float(ys), "slope": slope,
                       "stable": bool(math.isfinite(slope) and abs(slope) < 1.0)})
    return result


def finder_fixed_points(attrs):
    """The fixed points `slipsweep returnmap` found with the atlas finder (its attributes
    fixed_point_<i>_*), as [{'apex_height', 'slope', 'stable'}], or None when the file has none
    (older files). 'slope' is the first multiplier's real part: P_E' on the 1-D map, the
    eigenvalue of largest modulus on the 2-D map."""
    n = attrs.get("fixed_point_count")
    if not isinstance(n, float):
        return None
    out = []
    for i in range(int(n)):
        key = f"fixed_point_{i}_"
        y = attrs.get(key + "apex_height")
        if not isinstance(y, float):
            return None
        out.append({"apex_height": y, "slope": attrs.get(key + "multiplier_real", float("nan")),
                    "stable": bool(attrs.get(key + "stable", 0.0) == 1.0)})
    return out


def main():
    args = build_parser().parse_args()
    fmt = cli.check_output_arguments(args)
    rmap = load_returnmap(args.returnmap)
    cols, attrs = rmap.cols, rmap.attrs
    order = np.argsort(cols["apex_height_in"], kind="stable")
    y_in = cols["apex_height_in"][order]
    y_out = cols["apex_height_out"][order]
    fps = finder_fixed_points(attrs)
    if fps is None:  # a file without the finder's fixed points: find them on the samples
        fps = fixed_points(y_in, y_out)

    import matplotlib.transforms as mtransforms
    fig = fig_out.new_figure(args, DEFAULT_FIGSIZE)
    ax = fig.subplots()
    finite = np.isfinite(y_in) & np.isfinite(y_out)
    vals = np.concatenate([y_in[np.isfinite(y_in)], y_out[finite]])
    lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    pad = 0.05 * max(hi - lo, 1e-3)
    lo, hi = lo - pad, hi + pad
    ax.plot([lo, hi], [lo, hi], color="0.45", lw=1.0, ls="--", label="identity $y_{i+1} = y_i$")
    ax.plot(y_in, y_out, "-", color=MAP_COLOR, lw=1.5, label="return map", zorder=3)
    ax.plot(y_in[finite], y_out[finite], "o", color=MAP_COLOR, ms=2.5, zorder=3)
    nan_in = y_in[np.isfinite(y_in) & ~np.isfinite(y_out)]
    if nan_in.size:
        trans = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
        ax.plot(nan_in, np.full(nan_in.size, 0.015), "x", color=UNSTABLE_COLOR, ms=4, mew=1,
                transform=trans, clip_on=False, zorder=4,
                label=f"no next apex: falls or fails ({nan_in.size})")
    ytd, ymx = attrs.get("y_touchdown"), attrs.get("y_max")
    if isinstance(ytd, float) and lo <= ytd <= hi:
        ax.axvline(ytd, color="0.3", lw=0.8, ls=":",
                   label=f"touchdown height $l_0\\cos\\gamma_{{td}}$ = {ytd:.3f} m")
    if isinstance(ymx, float) and lo <= ymx <= hi:
        ax.axvline(ymx, color="0.3", lw=0.8, ls="-.", label=f"$y_{{max}}$ = E/(m g) = {ymx:.3f} m")
    first_s = first_u = True
    mid = 0.5 * (lo + hi)
    labels = []
    for fp in fps:
        y, s = fp["apex_height"], fp["slope"]
        if fp["stable"]:
            ax.plot([y], [y], "o", ms=9, color=STABLE_COLOR, mec="black", mew=1.0, zorder=6,
                    label="stable fixed point (|slope| < 1)" if first_s else None)
            first_s = False
        else:
            ax.plot([y], [y], "o", ms=9, mfc="white", mec=UNSTABLE_COLOR, mew=1.8, zorder=6,
                    label="unstable fixed point" if first_u else None)
            first_u = False
        # the label toward the middle of the plot, so that it stays inside the axes (off the ticks)
        toward = 1 if y < mid else -1
        labels.append(ax.annotate(f"$y^*$ = {y:.4f} m\nslope {s:.3f}", (y, y), xytext=(16 * toward, 28 * toward),
                                  textcoords="offset points", fontsize=8, ha="left" if toward > 0 else "right",
                                  va="bottom" if toward > 0 else "top",
                                  arrowprops={"arrowstyle": "-", "color": "0.4", "lw": 0.6},
                                  bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7", "lw": 0.5}))
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("apex height $y_i$ [m]", fontsize=9)
    ax.set_ylabel("next apex height $y_{i+1}$ [m]", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.grid(True, color="0.92", lw=0.6)
    ax.legend(loc="upper left", fontsize=7.5, framealpha=0.9)
    # a zoom around the first stable fixed point, which the whole feasible range squeezes
    # next to the touchdown height (a corner of the plot)
    stable = [fp for fp in fps if fp["stable"]]
    zoom = None
    if stable:
        ys = stable[0]["apex_height"]
        w = 0.06 * (hi - lo)
        zoom = [ys - w, ys + w]
        ins = ax.inset_axes([0.6, 0.07, 0.36, 0.36])
        ins.plot(zoom, zoom, color="0.45", lw=0.8, ls="--")
        ins.plot(y_in, y_out, "-", color=MAP_COLOR, lw=1.2)
        ins.plot(y_in[finite], y_out[finite], "o", color=MAP_COLOR, ms=2)
        ins.plot([ys], [ys], "o", ms=7, color=STABLE_COLOR, mec="black", mew=0.8)
        ins.set_xlim(*zoom)
        ins.set_ylim(*zoom)
        ins.set_aspect("equal", adjustable="box")
        ins.tick_params(labelsize=6)
        ins.set_title("near the stable fixed point", fontsize=7)
        ax.indicate_inset_zoom(ins, edgecolor="0.5")
    fig.draw_without_rendering()  # the laid-out label boxes, for the stats
    box = ax.get_window_extent()
    inside = [box.contains(b.x0, b.y0) and box.contains(b.x1, b.y1)
              for b in (label.get_window_extent() for label in labels)]
    if args.title is not None:
        title = args.title
    else:
        title = f"apex return map, {len(fps)} fixed point(s)"
        if isinstance(attrs.get("map"), str):
            title += f" of the {attrs['map']}"
        model = model_title(attrs)
        if model:
            title += "\n" + model
    fig_out.suptitle(fig, title)
    if args.stats_json:
        fig_out.write_json(args.stats_json, [
            {"apex_height": fp["apex_height"], "slope": fig_out.json_float(fp["slope"]),
             "stable": fp["stable"], "label_inside_axes": inside[i],
             "zoom": zoom if stable and fp is stable[0] else None} for i, fp in enumerate(fps)])
    fig_out.save_figure(fig, args, fmt)
    return 0


if __name__ == "__main__":
    cli.run(main)
