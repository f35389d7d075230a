#!/usr/bin/env python3
"""Plot a trace written by `slipsweep trace` (HDF5 or CSV): the body path with its stance
phases and the leg at each touchdown and liftoff, and the ground reaction force over time.

Example:
  plot_trajectory.py t.h5 -o trajectory.png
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
from slipsweep_cli import InputError  # noqa: E402
from slipsweep_series import load_trace, model_title  # noqa: E402

DEFAULT_FIGSIZE = (9.0, 7.0)
FLIGHT_COLOR = "#2b5c8a"
STANCE_COLOR = "#d73027"
LEG_COLOR = "#333333"
STANCE_SHADE = "#fdd9c4"


END_COLOR = "#c51b2a"
# why a run ended, in words, by reason (docs/model.md, "Classification of a run")
END_REASONS = {
    "flight_ground": "the body reached the ground in flight",
    "stance_ground": "the body reached the ground in stance",
    "backward": "no forward speed left at an apex",
    "budget": "the stride budget ran out",
    "unbounded": "the apex rose above max_apex_height",
    "stance_timeout": "the stance did not end",
    "no_start": "the energy is too low for the start apex",
}

def build_parser():
    p = cli.ArgumentParser(
        prog=os.path.basename(sys.argv[0]),
        description="Plot a trace of `slipsweep trace` (HDF5 or CSV): body path y(x) with stance "
                    "segments, the leg at each touchdown and liftoff and the ground line; below, "
                    "the ground reaction force over time with the stance phases shaded.",
        epilog="--stats-json writes the numbers of samples, touchdowns, liftoffs and apexes. "
               "Exit codes: 0 ok, 2 bad input.")
    p.add_argument("trace", metavar="TRACE", help="trace file (.h5 or .csv) of `slipsweep trace`")
    p.add_argument("--aspect", choices=("auto", "equal", "free"), default="auto",
                   help="scales of the path panel: equal (x and y to scale), free, or auto "
                        "(default: equal unless the path is more than 5 times longer than high)")
    p.add_argument("--strides", type=int, default=None, metavar="N",
                   help="draw only the first N strides (up to the touchdown of stride N+1)")
    cli.add_output_arguments(p, DEFAULT_FIGSIZE)
    return p


def column_label(trace, name, long_name, units):
    """Axis label of a column from its units and long_name in the file (a CSV has none)."""
    units, long_name = trace.meta.get(name, (units, long_name))
    return fig_out.label(long_name, name, units)


def runs(mask):
    """[(begin, end)) index ranges of consecutive True values."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def main():
    args = build_parser().parse_args()
    fmt = cli.check_output_arguments(args)
    if args.strides is not None and args.strides < 1:
        raise InputError(f"--strides {args.strides}: must be >= 1")
    trace = load_trace(args.trace)
    cols, attrs = trace.cols, trace.attrs
    cut = False  # whether the plot stops before the run's end
    if args.strides is not None:
        st = cols["phase"] == 1
        td = np.flatnonzero(st[1:] & ~st[:-1]) + 1
        if len(td) > args.strides:  # cut just before the touchdown of stride N+1
            cols = {k: v[:td[args.strides]] for k, v in cols.items()}
            cut = True
    t, x, y = cols["t"], cols["x"], cols["y"]
    phase = cols["phase"]
    stance = phase == 1
    n = len(t)
    foot = cols["foot_x"]
    l0 = attrs.get("l0") if isinstance(attrs.get("l0"), float) else None
    gtd = attrs.get("gamma_td") if isinstance(attrs.get("gamma_td"), float) else None

    # phase transitions: touchdown flight -> stance at i, liftoff stance -> flight at i
    change = np.flatnonzero(stance[1:] != stance[:-1]) + 1
    touchdowns = [int(i) for i in change if stance[i]]
    liftoffs = [int(i) for i in change if not stance[i]]

    # extent of the path panel
    ymax = float(np.nanmax(y)) if np.any(np.isfinite(y)) else 1.0
    ytop = max(ymax, 0.0) * 1.15 + 0.05
    ybottom = min(0.0, float(np.nanmin(y))) - 0.08 * ytop
    xs = np.concatenate([x[np.isfinite(x)], foot[np.isfinite(foot)]])
    if xs.size:
        pad = 0.03 * max(xs.max() - xs.min(), 1e-3)
        xleft, xright = xs.min() - pad, xs.max() + pad
    else:
        xleft, xright = 0.0, 1.0
    equal = args.aspect == "equal" or (args.aspect == "auto" and
                                       xright - xleft <= 5.0 * (ytop - ybottom))

    fig = fig_out.new_figure(args, DEFAULT_FIGSIZE)
    fw, fh = fig.get_size_inches()
    ratios = [1.4, 1.0]
    if equal:  # give the path panel about the height it needs at equal scales
        need = 0.7 * fw * (ytop - ybottom) / (xright - xleft)
        ratios = [min(max(need, 0.25 * fh), 0.6 * fh), max(0.35 * fh, 2.6)]
    ax, axf = fig.subplots(2, 1, gridspec_kw={"height_ratios": ratios})

    # --- body path -----------------------------------------------------------------------
    ax.axhline(0.0, color="black", lw=1.2, zorder=1)
    first = True
    for lo, hi in runs(~stance):
        hi2 = min(hi + 1, n)  # join up with the next segment
        ax.plot(x[lo:hi2], y[lo:hi2], color=FLIGHT_COLOR, lw=1.4, zorder=3,
                label="flight" if first else None)
        first = False
    first = True
    for lo, hi in runs(stance):
        hi2 = min(hi + 1, n)
        ax.plot(x[lo:hi2], y[lo:hi2], color=STANCE_COLOR, lw=2.6, zorder=4,
                label="stance" if first else None)
        first = False

    def leg(i_body, i_foot, style, lab):
        fx = foot[i_foot]
        if not math.isfinite(fx) and l0 is not None and gtd is not None:
            fx = x[i_body] + l0 * math.sin(gtd)  # the foot placed at touchdown
        if not math.isfinite(fx):
            return
        ax.plot([fx, x[i_body]], [0.0, y[i_body]], style, color=LEG_COLOR, lw=1.3, zorder=5,
                label=lab)
        ax.plot([fx], [0.0], "^", color=LEG_COLOR, ms=6, zorder=6)
        ax.plot([x[i_body]], [y[i_body]], "o", color=LEG_COLOR, ms=5, zorder=6)

    for k, i in enumerate(touchdowns):
        leg(i, i, "-", "leg at touchdown" if k == 0 else None)
    for k, i in enumerate(liftoffs):
        leg(i - 1, i - 1, "--", "leg at liftoff" if k == 0 else None)

    # apexes: the highest point of each flight phase that is a vertex (vy changes sign)
    vy = cols["vy"]
    apexes = []
    for lo, hi in runs(~stance):
        if not np.any(np.isfinite(y[lo:hi])):
            continue
        j = lo + int(np.nanargmax(y[lo:hi]))
        # an interior maximum, or the first sample when it is itself an apex (vy = 0)
        is_vertex = lo < j < hi - 1 or (j == lo and math.isfinite(vy[j]) and abs(vy[j]) < 1e-3)
        if is_vertex:
            apexes.append(j)
    if apexes:
        ax.plot(x[apexes], y[apexes], "v", color="#1a9850", ms=7, zorder=7, label="apex")
        for j in (apexes if len(apexes) <= 8 else [apexes[0], apexes[-1]]):
            ax.annotate(f"{y[j]:.3f} m", (x[j], y[j]), xytext=(0, 6), textcoords="offset points",
                        ha="center", fontsize=7, color="#1a6630")
    if l0 is not None and gtd is not None:
        ytd = l0 * math.cos(gtd)
        ax.axhline(ytd, color="0.5", lw=0.8, ls=":", zorder=2,
                   label=f"touchdown height $l_0\\cos\\gamma_{{td}}$ = {ytd:.3f} m")
    # where and why a run that is not periodic ended: its last sample
    outcome, reason = attrs.get("outcome"), attrs.get("reason")
    end = None
    if isinstance(outcome, str) and outcome and outcome != "periodic" and n and not cut:
        why = END_REASONS.get(reason, reason) if isinstance(reason, str) else ""
        text = f"{outcome}" + (f": {why}" if why else "")
        ax.plot([x[-1]], [y[-1]], "X", color=END_COLOR, mec="black", mew=0.6, ms=10, zorder=8,
                label=f"end of the run ({outcome})")
        ax.annotate(text, (x[-1], y[-1]), xytext=(-10, 12), textcoords="offset points", ha="right",
                    fontsize=7.5, color=END_COLOR, zorder=8,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": END_COLOR, "lw": 0.5})
        end = {"t": float(t[-1]), "x": float(x[-1]), "y": float(y[-1]), "text": text}
    ax.axhspan(ybottom - 10.0 * (ytop - ybottom), 0.0, color="0.88", zorder=0)
    ax.set_ylim(ybottom, ytop)
    ax.set_xlim(xleft, xright)
    if equal:
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(column_label(trace, "x", "horizontal position", "m"), fontsize=9)
    ax.set_ylabel(column_label(trace, "y", "height", "m"), fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
              borderaxespad=0.0)
    ax.tick_params(labelsize=8)

    # --- ground reaction force -----------------------------------------------------------
    for lo, hi in runs(stance):
        t1 = t[hi] if hi < n else t[hi - 1]
        t0 = t[lo - 1] if lo > 0 else t[lo]
        axf.axvspan(t0, t1, color=STANCE_SHADE, lw=0, zorder=0)
    grf_x, grf_y = cols["grf_x"], cols["grf_y"]
    axf.plot(t, grf_y, color=STANCE_COLOR, lw=1.5, label="vertical GRF $F_y$")
    axf.plot(t, grf_x, color=FLIGHT_COLOR, lw=1.2, label="horizontal GRF $F_x$")
    axf.axhline(0.0, color="black", lw=0.6)
    m_, g_ = attrs.get("m"), attrs.get("g")
    if isinstance(m_, float) and isinstance(g_, float):
        axf.axhline(m_ * g_, color="0.4", lw=0.8, ls="--", label=f"body weight m g = {m_ * g_:.0f} N")
    if end is not None:
        axf.axvline(end["t"], color=END_COLOR, lw=1.0, label=f"end: {reason}")
    axf.fill_between([], [], color=STANCE_SHADE, label="stance")  # legend entry only
    axf.set_xlim(t[0], t[-1])
    axf.set_xlabel(column_label(trace, "t", "time", "s"), fontsize=9)
    axf.set_ylabel("ground reaction force [N]", fontsize=9)
    axf.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
               borderaxespad=0.0)
    axf.tick_params(labelsize=8)

    if args.title is not None:
        title = args.title
    else:
        head = "trace"
        if isinstance(outcome, str) and outcome:
            head += f": {outcome}"
            if isinstance(reason, str) and reason and reason != outcome:
                head += f" ({reason})"
        head += f", {len(touchdowns)} touchdown(s), {len(liftoffs)} liftoff(s), t = {t[-1] - t[0]:.3f} s"
        model = model_title(attrs)
        title = head + ("\n" + model if model else "")
    fig_out.suptitle(fig, title)

    if args.stats_json:
        fig_out.write_json(args.stats_json, {
            "file": args.trace, "samples": n, "stance_samples": int(np.count_nonzero(stance)),
            "touchdowns": len(touchdowns), "liftoffs": len(liftoffs),
            "touchdown_t": [float(t[i]) for i in touchdowns],
            "liftoff_t": [float(t[i]) for i in liftoffs],
            "apex_heights": [float(y[j]) for j in apexes],
            "outcome": attrs.get("outcome"), "reason": attrs.get("reason"), "end": end})
    fig_out.save_figure(fig, args, fmt)
    return 0


if __name__ == "__main__":
    cli.run(main)
