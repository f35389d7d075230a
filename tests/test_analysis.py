#!/usr/bin/env python3
"""Tests of the analysis/ scripts.

Builds small synthetic result, trace and return-map files with h5py in the layouts the C++
program writes (and variants of them: another reason, another field, a lone .partial),
runs each script and checks exit codes, PNG sizes, the --stats-json summaries against
counts computed here with numpy, and the bad-input handling.

  tests/test_analysis.py [-v] [--slipsweep BIN --sweep SWEEP.json]

With --slipsweep and --sweep it also runs the real pipeline (slipsweep run / trace /
returnmap) and checks the scripts against those files.
Exit code: 0 pass, 1 fail, 77 skip (numpy, h5py or matplotlib missing).
"""

import argparse
import json
import math
import os
import struct
import sys

import testlib
from testlib import ANALYSIS

np, h5py, _ = testlib.require("numpy", "h5py", "matplotlib")

ENV_HELPER = os.path.join(ANALYSIS, "slipsweep_env.py")
BASIN = os.path.join(ANALYSIS, "plot_basin.py")
TRAJECTORY = os.path.join(ANALYSIS, "plot_trajectory.py")
RETURNMAP = os.path.join(ANALYSIS, "plot_return_map.py")

OUTCOMES = ["periodic", "fall", "diverging", "invalid"]
REASONS = ["periodic", "flight_ground", "stance_ground", "backward", "budget", "unbounded",
           "stance_timeout", "no_start", "converging"]
OUTCOME_OF_REASON = [0, 1, 1, 1, 2, 2, 2, 3, 0]
U8_FILL, U32_FILL, U64_FILL = 255, 2**32 - 1, 2**64 - 1
MODEL = {"m": 80.0, "l0": 1.0, "g": 9.81, "k": 20000.0, "c": 0.0, "tau": 0.0,
         "gamma_td": math.radians(22.0), "energy": 1860.0, "apex_height": 1.0}
COORDS = {  # name -> (units, long_name), as the C++ writer names them
    "k": ("N m-1", "leg stiffness"),
    "gamma_td_deg": ("degree", "touchdown leg angle from vertical"),
    "gamma_td": ("rad", "touchdown leg angle from vertical"),
    "energy": ("J", "system energy"),
    "apex_height": ("m", "start apex height"),
}
CONFIG = {"slipsweep": None, "sweep": None}


# --- synthetic files -----------------------------------------------------------------------

def write_result(path, axes, outcome, reason=None, complete=True, title="synthetic",
                 string_type="vlen", reasons=None, reason_values=None, extra=(), coords=None):
    """A result file like `slipsweep run` writes: fields over `axes` [(name, values)].

    reasons / reason_values replace the reason flag meanings and values; extra adds fields
    (name, data, units, long_name, fill); coords replaces the (units, long_name) of axes."""
    reasons = REASONS if reasons is None else reasons
    reason_values = list(range(len(reasons))) if reason_values is None else reason_values
    coords = dict(COORDS, **(coords or {}))
    outcome = np.asarray(outcome, dtype=np.uint8)
    shape = outcome.shape
    computed = outcome != U8_FILL
    rng = np.random.default_rng(7)
    if reason is None:
        reason = np.full(shape, U8_FILL, dtype=np.uint8)
        choices = {0: [0], 1: [1, 2, 3], 2: [4, 5, 6], 3: [7]}
        for idx in np.ndindex(shape):
            if computed[idx]:
                reason[idx] = rng.choice(choices[int(outcome[idx])])
    apex_h = np.where(computed, 0.9 + 0.1 * rng.random(shape), np.nan)
    apex_v = np.where(computed, 4.0 + rng.random(shape), np.nan)
    period = np.where(outcome == 0, 1 + (rng.random(shape) < 0.3), 0).astype(np.uint8)
    period[~computed] = U8_FILL
    strides = rng.integers(1, 100, shape).astype(np.uint32)
    strides[~computed] = U32_FILL
    steps = rng.integers(1000, 10**6, shape).astype(np.uint64)
    steps[~computed] = U64_FILL

    def s(text):
        return np.bytes_(text) if string_type == "fixed" else text

    sweep = {"name": title, "model": {k: v for k, v in MODEL.items()},
             "axes": [{"name": n, "values": list(map(float, v))} for n, v in axes]}
    with h5py.File(path, "w") as f:
        scales = []
        for name, values in axes:
            d = f.create_dataset(name, data=np.asarray(values, dtype=np.float64))
            d.make_scale(name)
            d.attrs["units"] = s(coords[name][0])
            d.attrs["long_name"] = s(coords[name][1])
            scales.append(d)
        fields = [
            ("outcome", outcome, "1", "outcome class of the run", np.uint8(U8_FILL),
             ("periodic fall diverging invalid", range(4))),
            ("reason", reason, "1", "why the run ended", np.uint8(U8_FILL),
             (" ".join(reasons), reason_values)),
            ("period", period, "1", "period of the periodic orbit in strides (0 if not periodic)",
             np.uint8(U8_FILL), None),
            ("strides", strides, "1", "number of the stride in which the run ended",
             np.uint32(U32_FILL), None),
            ("apex_height", apex_h, "m", "apex height of the periodic orbit, or of the last apex reached",
             np.float64(np.nan), None),
            ("apex_speed", apex_v, "m s-1", "forward speed at that apex", np.float64(np.nan), None),
            ("steps", steps, "1", "RK4 steps taken, event bisection included", np.uint64(U64_FILL),
             None),
        ] + [(name, data, units, long_name, fill, None)
             for name, data, units, long_name, fill in extra]
        for name, data, units, long_name, fill, flags in fields:
            d = f.create_dataset(name, data=data, fillvalue=fill)
            d.attrs["units"] = s(units)
            d.attrs["long_name"] = s(long_name)
            d.attrs["_FillValue"] = fill
            if flags:
                d.attrs["flag_values"] = np.array(list(flags[1]), dtype=np.uint8)
                d.attrs["flag_meanings"] = s(flags[0])
            for i, sc in enumerate(scales):
                d.dims[i].attach_scale(sc)
        f.attrs["title"] = s(title)
        f.attrs["sweep"] = json.dumps(sweep)
        f.attrs["slipsweep_version"] = s("0.1.0")
        f.attrs["model_conventions"] = s("docs/model.md")
        f.attrs["Conventions"] = s("CF-1.8")
        f.attrs["complete"] = np.uint8(1 if complete else 0)
        if complete:
            f.attrs["summary"] = json.dumps({"cells": int(outcome.size)})
        g = f.create_group("progress")
        g.create_dataset("done", data=np.ones(1, dtype=np.uint8))


# 3 x 4 grid, k on axis 0, gamma_td_deg on axis 1, two cells not computed
GRID_K = [15000.0, 20000.0, 25000.0]
GRID_G = [18.0, 20.0, 22.0, 24.0]
GRID_OUTCOME = np.array([[0, 0, 1, 2],
                         [3, 0, U8_FILL, 1],
                         [1, U8_FILL, 2, 0]], dtype=np.uint8)
GRID_COUNTS = {"periodic": 4, "fall": 3, "diverging": 2, "invalid": 1, "not computed": 2}
NUMERIC_FIELDS = ("apex_height", "apex_speed", "period", "strides", "steps")


def counts_of(arr, names, values=None):
    """Category counts of a flag array, computed independently of the scripts."""
    arr = np.asarray(arr)
    values = range(len(names)) if values is None else values
    c = {name: int(np.sum(arr == k)) for k, name in zip(values, names)}
    c["not computed"] = int(np.sum(arr == U8_FILL))
    return c


def ballistic_trace(n_strides=2, dt=1e-3):
    """A trace with closed-form ballistic flights and a symmetric, smooth stance arc.

    Flight: x = x0 + vx t, y = y0 + vy0 t - g t^2 / 2. Stance: the leg angle sweeps from
    -gamma_td to +gamma_td while the leg length dips by 5 cm (a stand-in for the spring).
    """
    m, l0, g, k = MODEL["m"], MODEL["l0"], MODEL["g"], MODEL["k"]
    gtd = MODEL["gamma_td"]
    y0 = 1.0
    vx = math.sqrt(2.0 * (MODEL["energy"] / m - g * y0))
    ytd = l0 * math.cos(gtd)
    t_fall = math.sqrt(2.0 * (y0 - ytd) / g)
    t_stance = 2.0 * l0 * math.sin(gtd) / vx
    rows = []
    t0, x0 = 0.0, 0.0

    def flight(t_start, x_start, y_start, vy_start, duration, include_end):
        ts = np.arange(0.0, duration, dt)
        if include_end:
            ts = np.append(ts, duration)
        for s in ts:
            rows.append((t_start + s, x_start + vx * s, y_start + vy_start * s - 0.5 * g * s * s,
                         vx, vy_start - g * s, 0, l0, 0.0, 0.0, np.nan))

    for _ in range(n_strides):
        flight(t0, x0, y0, 0.0, t_fall, False)  # apex -> touchdown (excl.)
        t_td, x_td = t0 + t_fall, x0 + vx * t_fall
        foot = x_td + l0 * math.sin(gtd)
        ts = np.arange(0.0, t_stance, dt)
        for s in ts:
            u = s / t_stance
            theta = -gtd + 2.0 * gtd * u
            leg = l0 - 0.05 * math.sin(math.pi * u)
            xb, yb = foot + leg * math.sin(theta), leg * math.cos(theta)
            f = k * (l0 - leg)
            rows.append((t_td + s, xb, yb, vx, 0.0, 1, leg, f * math.sin(theta),
                         f * math.cos(theta), foot))
        # liftoff at the mirror image of the touchdown state, then up to the next apex
        t_lo, x_lo = t_td + t_stance, foot + l0 * math.sin(gtd)
        vy_lo = g * t_fall
        flight(t_lo, x_lo, ytd, vy_lo, t_fall, False)
        t0, x0 = t_lo + t_fall, x_lo + vx * t_fall
    flight(t0, x0, y0, 0.0, 0.1, True)
    return np.array(rows, dtype=np.float64)


TRACE_COLS = ["t", "x", "y", "vx", "vy", "phase", "leg_length", "grf_x", "grf_y", "foot_x"]


def write_trace_h5(path, table, outcome="periodic", reason="periodic"):
    with h5py.File(path, "w") as f:
        for j, name in enumerate(TRACE_COLS):
            data = table[:, j].astype(np.uint8) if name == "phase" else table[:, j]
            f.create_dataset(name, data=data)
        f.attrs["kind"] = "slipsweep trace"
        for key, value in MODEL.items():
            f.attrs[key] = np.float64(value)
        f.attrs["outcome"] = outcome
        f.attrs["reason"] = reason


def write_trace_csv(path, table):
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("# kind = slipsweep trace\n")
        for key, value in MODEL.items():
            fh.write(f"# {key} = {value!r}\n")
        fh.write("# outcome = periodic\n# reason = periodic\n")
        fh.write(",".join(TRACE_COLS) + "\n")
        for row in table:
            fh.write(",".join("nan" if not math.isfinite(v) else
                              (str(int(v)) if j == 5 else repr(float(v)))
                              for j, v in enumerate(row)) + "\n")


def write_returnmap(path, y_in, y_out):
    m, g, l0, gtd, e = MODEL["m"], MODEL["g"], MODEL["l0"], MODEL["gamma_td"], MODEL["energy"]
    y_out = np.asarray(y_out, dtype=np.float64)
    with h5py.File(path, "w") as f:
        f.create_dataset("apex_height_in", data=np.asarray(y_in, dtype=np.float64))
        f.create_dataset("apex_height_out", data=y_out)
        f.create_dataset("apex_speed_out", data=np.sqrt(2.0 * (e / m - g * y_out)))
        f.attrs["kind"] = "slipsweep returnmap"
        for key, value in MODEL.items():
            f.attrs[key] = np.float64(value)
        f.attrs["y_touchdown"] = np.float64(l0 * math.cos(gtd))
        f.attrs["y_max"] = np.float64(e / (m * g))


# --- helpers -------------------------------------------------------------------------------

def png_size(path):
    with open(path, "rb") as fh:
        head = fh.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise AssertionError(f"{path}: not a PNG file")
    return struct.unpack(">II", head[16:24])


def run_script(script, *args, env=None, python=None):
    return testlib.run([python or testlib.PYTHON, script, *args], timeout=300, env=env)


class Case(testlib.TempDirCase):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.tmp = cls.dir

    def ok(self, script, *args, size=None, note=None, **kw):
        """Exit 0 with nothing on stderr (or exactly one line containing `note`)."""
        r = run_script(script, *args, **kw)
        self.assert_ok(r)
        if note is None:
            self.assertEqual(r.stderr.strip(), "", "unexpected output on stderr")
        else:
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
            self.assertIn(note, r.stderr)
        out = args[list(args).index("-o") + 1]
        self.assertTrue(os.path.isfile(out), f"{out} not written")
        if size is not None:
            self.assertEqual(png_size(out), size)
        return r

    def fails(self, script, *args, out=None, contains=None):
        """Exit 2, exactly one line on stderr, no traceback and no output file."""
        if out is not None and os.path.exists(out):
            os.unlink(out)
        r = run_script(script, *args)
        needles = [] if not contains else [contains] if isinstance(contains, str) else contains
        line = self.assert_input_error(r, *needles)
        if out is not None:
            self.assertFalse(os.path.exists(out), f"{out} written despite the error")
            leftovers = [n for n in os.listdir(os.path.dirname(out)) if n.endswith(".tmp")]
            self.assertEqual(leftovers, [], "temporary files left behind")
        return line

    def stats(self, path):
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)


# --- plot_basin.py --------------------------------------------------------------------------

class BasinTests(Case):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.grid = os.path.join(cls.tmp, "grid.h5")
        write_result(cls.grid, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME,
                     complete=False)
        # A gait field: a value in the periodic cells, NaN in the others (docs/model.md).
        cls.peak_grf = np.where(GRID_OUTCOME == 0, 2.5 + 0.1 * np.arange(GRID_OUTCOME.size).reshape(
            GRID_OUTCOME.shape), np.nan)
        cls.gait_grid = os.path.join(cls.tmp, "gait.h5")
        write_result(cls.gait_grid, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME,
                     extra=[("peak_grf", cls.peak_grf, "1", "peak ground reaction force",
                             np.float64(np.nan))])
        cls.grid_fixed = os.path.join(cls.tmp, "grid_fixed_strings.h5")
        write_result(cls.grid_fixed, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME,
                     string_type="fixed")
        rng = np.random.default_rng(3)
        cls.e3 = [1700.0, 1780.0, 1860.0, 1940.0, 2020.0]
        cube = rng.integers(0, 4, (3, 4, 5)).astype(np.uint8)
        cube[0, 1, 2] = cube[2, 3, 4] = cube[1, 1, 0] = U8_FILL
        cls.cube = cube
        cls.cube_path = os.path.join(cls.tmp, "cube.h5")
        write_result(cls.cube_path, [("k", GRID_K), ("gamma_td_deg", GRID_G),
                                     ("energy", cls.e3)], cube, complete=False)
        cls.line_path = os.path.join(cls.tmp, "line.h5")
        cls.line = np.array([0, 0, 1, U8_FILL, 2, 3, 0], dtype=np.uint8)
        write_result(cls.line_path, [("energy", np.linspace(1600, 2200, 7))], cls.line)
        cls.wide_path = os.path.join(cls.tmp, "wide.h5")
        write_result(cls.wide_path, [("k", np.geomspace(5e3, 8e4, 20)),
                                     ("gamma_td_deg", [20.0, 22.0, 24.0])],
                     rng.integers(0, 4, (20, 3)).astype(np.uint8))

    def test_outcome_grid_counts_and_size(self):
        out, js = self.path("grid.png"), self.path("grid.json")
        self.ok(BASIN, self.grid, "-o", out, "--stats-json", js, size=(800, 600))
        st = self.stats(js)
        self.assertEqual(st["counts"], GRID_COUNTS)
        with h5py.File(self.grid, "r") as f:
            self.assertEqual(st["counts"], counts_of(f["outcome"][()], OUTCOMES))
        self.assertEqual((st["y"], st["x"]), ("k", "gamma_td_deg"))
        self.assertEqual(st["cells"], 12)

    def test_fixed_length_string_attributes(self):
        out, js = self.path("grid_fixed.png"), self.path("grid_fixed.json")
        self.ok(BASIN, self.grid_fixed, "-o", out, "--stats-json", js, "--figsize", "5", "4",
                "--dpi", "60", size=(300, 240))
        self.assertEqual(self.stats(js)["counts"], GRID_COUNTS)

    def test_reason_counts(self):
        out, js = self.path("reason.png"), self.path("reason.json")
        self.ok(BASIN, self.grid, "-o", out, "--field", "reason", "--stats-json", js,
                "--figsize", "6", "4", "--dpi", "50", size=(300, 200))
        with h5py.File(self.grid, "r") as f:
            expected = counts_of(f["reason"][()], REASONS)
        self.assertEqual(self.stats(js)["counts"], expected)
        self.assertEqual(sum(expected.values()), 12)

    def test_numeric_fields(self):
        with h5py.File(self.grid, "r") as f:
            values = {n: f[n][()].astype(np.float64) for n in NUMERIC_FIELDS}
        periodic = GRID_OUTCOME == 0
        computed = GRID_OUTCOME != U8_FILL
        for field in NUMERIC_FIELDS:
            out, js = self.path(f"{field}.png"), self.path(f"{field}.json")
            self.ok(BASIN, self.grid, "-o", out, "--field", field, "--stats-json", js,
                    size=(800, 600))
            st = self.stats(js)
            self.assertEqual(st["counts"]["not computed"], 2, field)
            self.assertEqual(st["counts"]["computed"], 10, field)
            # the fields of the periodic orbit show the 4 periodic cells, the others all 10
            orbit = field in ("apex_height", "apex_speed", "period")
            shown = periodic if orbit else computed
            self.assertEqual(st["counts"].get("not periodic", 0), 6 if orbit else 0, field)
            self.assertEqual(st["cells_shown"], "periodic" if orbit else "all", field)
            self.assertEqual((st["min"], st["max"]), (float(values[field][shown].min()),
                                                      float(values[field][shown].max())), field)
            self.assertAlmostEqual(st["mean"], float(values[field][shown].mean()), places=9)
            if orbit:  # --all-cells: every computed cell
                js = self.path(f"{field}_all.json")
                self.ok(BASIN, self.grid, "-o", self.path(f"{field}_all.png"), "--field", field,
                        "--all-cells", "--stats-json", js)
                st = self.stats(js)
                self.assertNotIn("not periodic", st["counts"])
                self.assertEqual(st["cells_shown"], "all")
                self.assertEqual((st["min"], st["max"]),
                                 (float(values[field][computed].min()),
                                  float(values[field][computed].max())), field)
        # the periodic cells differ from the rest, so the two ranges are not the same
        self.assertNotEqual(float(values["apex_height"][periodic].min()),
                            float(values["apex_height"][computed].min()))
        self.ok(BASIN, self.grid, "-o", self.path("steps_log.png"), "--field", "steps", "--log")

    def test_gait_field_masks_the_cells_that_are_not_periodic(self):
        periodic = GRID_OUTCOME == 0
        for extra in ([], ["--all-cells"]):  # NaN outside the periodic cells either way
            js = self.path(f"peak_grf{len(extra)}.json")
            self.ok(BASIN, self.gait_grid, "-o", self.path(f"peak_grf{len(extra)}.png"), "--field", "peak_grf",
                    "--stats-json", js, *extra)
            st = self.stats(js)
            self.assertEqual(st["counts"], {"computed": 10, "no value": 0, "not computed": 2, "not periodic": 6})
            self.assertEqual(st["cells_shown"], "periodic")
            self.assertEqual((st["min"], st["max"]), (float(self.peak_grf[periodic].min()),
                                                      float(self.peak_grf[periodic].max())))

    def test_help_explains_periodic_mask_and_partial(self):
        r = run_script(BASIN, "--help")
        self.assert_ok(r)
        text = " ".join(r.stdout.split())
        for needle in ("--all-cells", "apex_height, apex_speed, period", "not periodic",
                       ".partial", "--list-fields"):
            self.assertIn(needle, text)

    def test_axis_label_says_its_unit_once(self):
        """An alpha0_deg axis (long_name '... (degrees)', units degree): the unit once."""
        path = self.path("alpha.h5")
        write_result(path, [("k", GRID_K), ("alpha0_deg", [66.0, 68.0, 70.0, 72.0])], GRID_OUTCOME,
                     coords={"alpha0_deg": ("degree", "angle of attack: touchdown leg angle from the ground (degrees)")})
        js = self.path("alpha.json")
        self.ok(BASIN, path, "-o", self.path("alpha.png"), "--stats-json", js)
        x = self.stats(js)["labels"]["x"]
        self.assertEqual(x, "angle of attack: touchdown leg angle from the ground alpha0_deg [degree]")
        self.assertEqual(x.count("degree"), 1)

    def test_angle_of_attack_and_transpose(self):
        js = self.path("aoa.json")
        self.ok(BASIN, self.grid, "-o", self.path("aoa.png"), "--angle-of-attack",
                "--transpose", "--stats-json", js, size=(800, 600))
        st = self.stats(js)
        self.assertEqual((st["x"], st["y"]), ("k", "alpha0"))
        self.assertEqual(st["counts"], GRID_COUNTS)

    def test_pdf_and_svg(self):
        for ext, magic in (("pdf", b"%PDF"), ("svg", b"<svg")):
            out = self.path(f"grid.{ext}")
            self.ok(BASIN, self.grid, "-o", out)
            with open(out, "rb") as fh:
                self.assertIn(magic, fh.read(4096))

    def test_cube_needs_at_or_facet(self):
        out = self.path("cube_bad.png")
        self.fails(BASIN, self.cube_path, "-o", out, out=out,
                   contains=["k", "gamma_td_deg", "energy", "--at", "--facet"])

    def test_cube_at_nearest(self):
        js = self.path("cube_at.json")
        self.ok(BASIN, self.cube_path, "-o", self.path("cube_at.png"), "--at", "energy=1850",
                "--stats-json", js, size=(800, 600))
        st = self.stats(js)
        self.assertEqual(len(st["fixed"]), 1)
        fx = st["fixed"][0]
        self.assertEqual((fx["axis"], fx["index"], fx["value"], fx["requested"]),
                         ("energy", 2, 1860.0, 1850.0))
        self.assertEqual(st["counts"], counts_of(self.cube[:, :, 2], OUTCOMES))

    def test_cube_facet(self):
        js = self.path("cube_facet.json")
        self.ok(BASIN, self.cube_path, "-o", self.path("cube_facet.png"), "--facet", "energy",
                "--figsize", "10", "8", "--dpi", "80", "--stats-json", js, size=(800, 640))
        st = self.stats(js)
        self.assertEqual(st["facet"], "energy")
        self.assertEqual(st["facet_step"], 1)
        self.assertEqual(st["panel_titles"], [f"energy = {e:g} J" for e in self.e3])  # with units
        self.assertEqual(st["xlabels_drawn"], 1)  # shared by the panels: no overlapping labels
        self.assertEqual(st["counts"], counts_of(self.cube, OUTCOMES))
        self.assertEqual(len(st["panels"]), 5)
        for j, panel in enumerate(st["panels"]):
            self.assertEqual(panel["value"], self.e3[j])
            self.assertEqual(panel["counts"], counts_of(self.cube[:, :, j], OUTCOMES))

    def test_cube_facet_with_at(self):
        js = self.path("cube_facet_at.json")
        self.ok(BASIN, self.cube_path, "-o", self.path("cube_facet_at.png"), "--facet", "k",
                "--at", "alpha0=68", "--stats-json", js)
        st = self.stats(js)
        self.assertEqual(st["fixed"][0]["axis"], "gamma_td_deg")
        self.assertEqual(st["fixed"][0]["value"], 22.0)
        self.assertEqual(st["counts"], counts_of(self.cube[:, 2, :], OUTCOMES))

    def test_strip_of_one_free_axis(self):
        js = self.path("strip.json")
        self.ok(BASIN, self.cube_path, "-o", self.path("strip.png"),
                "--at", "k=20000,gamma_td_deg=22", "--stats-json", js, size=(800, 300))
        self.assertEqual(self.stats(js)["counts"], counts_of(self.cube[1, 2, :], OUTCOMES))
        js = self.path("line.json")
        self.ok(BASIN, self.line_path, "-o", self.path("line.png"), "--stats-json", js,
                size=(800, 300))
        self.assertEqual(self.stats(js)["counts"], counts_of(self.line, OUTCOMES))
        self.ok(BASIN, self.line_path, "-o", self.path("line_speed.png"), "--field",
                "apex_speed", size=(800, 600))

    def test_log_spaced_axis_and_facet_cap(self):
        js = self.path("wide.json")
        self.ok(BASIN, self.wide_path, "-o", self.path("wide.png"), "--stats-json", js)
        with h5py.File(self.wide_path, "r") as f:
            self.assertEqual(self.stats(js)["counts"], counts_of(f["outcome"][()], OUTCOMES))
        # a 20-value facet axis: every 2nd value, 10 panels, each titled with its value and units
        js = self.path("wide_facet.json")
        self.ok(BASIN, self.wide_path, "-o", self.path("wide_facet.png"), "--facet", "k", "--stats-json", js)
        st = self.stats(js)
        k = np.geomspace(5e3, 8e4, 20)
        self.assertEqual(st["facet_step"], 2)
        self.assertEqual([p["value"] for p in st["panels"]], [float(v) for v in k[0::2]])
        self.assertEqual(len(st["panel_titles"]), 10)
        for title, v in zip(st["panel_titles"], k[0::2]):
            self.assertTrue(title.startswith("k = ") and title.endswith(" N m-1"), title)
            self.assertAlmostEqual(float(title[4:-6]), v, delta=v * 1e-5)
        # a 17-value axis: every 2nd, 9 panels
        seventeen = self.path("seventeen.h5")
        write_result(seventeen, [("k", np.linspace(5e3, 5.8e4, 17)), ("gamma_td_deg", [20.0, 22.0])],
                     np.zeros((17, 2), dtype=np.uint8))
        js = self.path("seventeen.json")
        self.ok(BASIN, seventeen, "-o", self.path("seventeen.png"), "--facet", "k", "--stats-json", js)
        st = self.stats(js)
        self.assertEqual((st["facet_step"], len(st["panels"])), (2, 9))
        self.assertEqual(st["xlabels_drawn"], 1)  # one shared x label, not one per column

    def test_bad_input(self):
        out = self.path("bad.png")
        text = self.path("not_hdf5.h5")
        with open(text, "w") as fh:
            fh.write("this is not HDF5\n")
        bare = self.path("bare.h5")
        with h5py.File(bare, "w") as f:
            f.create_dataset("outcome", data=np.zeros((2, 2), dtype=np.uint8))
        trace = self.path("a_trace.h5")
        write_trace_h5(trace, ballistic_trace(1))
        self.fails(BASIN, text, "-o", out, out=out, contains="not an HDF5 file")
        self.fails(BASIN, bare, "-o", out, out=out, contains="not a slipsweep result")
        self.fails(BASIN, self.path("missing.h5"), "-o", out, out=out, contains="no such file")
        self.fails(BASIN, trace, "-o", out, out=out, contains="plot_trajectory.py")
        self.fails(BASIN, self.grid, "-o", out, "--field", "nosuch", out=out,
                   contains=["nosuch", "outcome"])
        self.fails(BASIN, self.grid, "-o", out, "--at", "nosuch=1", out=out,
                   contains=["nosuch", "gamma_td_deg"])
        self.fails(BASIN, self.grid, "-o", out, "--at", "k=abc", out=out, contains="abc")
        self.fails(BASIN, self.grid, "-o", out, "--at", "k", out=out, contains="P=VALUE")
        self.fails(BASIN, self.grid, "-o", out, "--facet", "nosuch", out=out, contains="nosuch")
        self.fails(BASIN, self.line_path, "-o", out, "--angle-of-attack", out=out,
                   contains="gamma_td")
        self.fails(BASIN, self.grid, "-o", out, "--field", "outcome", "--log", out=out)
        self.fails(BASIN, self.grid, "-o", self.path("bad.jpg"), out=self.path("bad.jpg"),
                   contains=".jpg")
        self.fails(BASIN, self.grid, "-o", self.path("nodir/x.png"), contains="does not exist")
        self.fails(BASIN, self.grid, out=None, contains="-o")  # argparse: one line too
        # a 'sweep' attribute nested 100000 levels deep: refused, not a RecursionError
        deep = self.path("deep_sweep.h5")
        write_result(deep, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME)
        with h5py.File(deep, "a") as f:
            f.attrs["sweep"] = "[" * 100000 + "]" * 100000
        self.fails(BASIN, deep, "-o", out, out=out, contains=["deep_sweep.h5", "not a JSON object"])
        # flag names and values that do not pair up (fewer names than values, or more)
        for names, values in ((REASONS[:-1], range(len(REASONS))), (REASONS, range(len(REASONS) - 1))):
            unpaired = self.path("unpaired.h5")
            write_result(unpaired, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME,
                         reasons=list(names), reason_values=list(values))
            self.fails(BASIN, unpaired, "-o", out, "--field", "reason", out=out,
                       contains=["unpaired.h5", "'reason'", f"{len(names)} names in flag_meanings",
                                 f"{len(values)} flag_values"])

    def test_help(self):
        for script in (BASIN, TRAJECTORY, RETURNMAP):
            r = run_script(script, "--help")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("usage:", r.stdout)
            self.assertIn("--stats-json", r.stdout)


# --- files that describe themselves differently --------------------------------------------

class SelfDescriptionTests(Case):
    """Names, flags, units and axes come from the file: a reason and a field the scripts have
    never heard of, flag values that are not 0..n-1, other units and long names."""

    REASONS_PLUS = REASONS + ["foot_slip"]
    REASON_VALUES = list(range(9)) + [12]  # a gap: CF flag_values need not be 0..n-1

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        reason = np.full(GRID_OUTCOME.shape, U8_FILL, dtype=np.uint8)
        # periodic cells: periodic or a new reason; the others one reason of their class
        first = {0: 0, 1: 1, 2: 4, 3: 7}
        for idx in np.ndindex(GRID_OUTCOME.shape):
            o = int(GRID_OUTCOME[idx])
            if o != U8_FILL:
                reason[idx] = first[o]
        reason[0, 0] = reason[1, 1] = 12  # two cells with the new reason
        cls.reason = reason
        cls.energy_error = np.where(GRID_OUTCOME != U8_FILL,
                                    np.arange(GRID_OUTCOME.size).reshape(GRID_OUTCOME.shape)
                                    * 1e-9, np.nan)
        cls.file = os.path.join(cls.tmp, "new_reason.h5")
        write_result(cls.file, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME,
                     reason=reason, reasons=cls.REASONS_PLUS, reason_values=cls.REASON_VALUES,
                     extra=[("energy_drift", cls.energy_error, "kJ",
                             "energy drift over the run", np.float64(np.nan))],
                     coords={"k": ("kN mm-1", "spring rate")})

    def test_new_reason_is_counted_and_coloured(self):
        js = self.path("new_reason.json")
        self.ok(BASIN, self.file, "-o", self.path("new_reason.png"), "--field", "reason",
                "--stats-json", js, size=(800, 600))
        st = self.stats(js)
        expected = counts_of(self.reason, self.REASONS_PLUS, self.REASON_VALUES)
        self.assertEqual(expected["foot_slip"], 2)
        self.assertEqual(st["counts"], expected)  # no "other": 12 is a known flag value
        colors = st["colors"]
        self.assertEqual(list(colors), self.REASONS_PLUS)
        # the new reason gets a colour of its own, not one of the reasons it could be confused
        # with, nor the grey of cells not computed or the black of unknown values
        self.assertNotIn(colors["foot_slip"], [colors[r] for r in REASONS])
        self.assertNotIn(colors["foot_slip"].lower(), ("#d0d0d0", "black", "#000000"))

    def test_new_field_units_and_axis_attributes(self):
        js = self.path("drift.json")
        self.ok(BASIN, self.file, "-o", self.path("drift.png"), "--field", "energy_drift",
                "--stats-json", js, size=(800, 600))
        st = self.stats(js)
        computed = GRID_OUTCOME != U8_FILL
        self.assertEqual(st["counts"], {"computed": 10, "no value": 0, "not computed": 2})
        self.assertEqual(st["cells_shown"], "all")  # not a field of the periodic orbit
        self.assertEqual((st["min"], st["max"]), (float(self.energy_error[computed].min()),
                                                  float(self.energy_error[computed].max())))
        for needle in ("energy drift over the run", "kJ"):
            self.assertIn(needle, st["labels"]["field"])
        for needle in ("spring rate", "kN mm-1"):
            self.assertIn(needle, st["labels"]["y"])

    def test_list_fields(self):
        r = run_script(BASIN, self.file, "--list-fields")
        self.assert_ok(r)
        lines = r.stdout.splitlines()
        fields = [ln.split()[1] for ln in lines if ln.strip().startswith("field ")]
        # every field, the flag fields first
        self.assertEqual(sorted(fields), sorted(["outcome", "reason", "period", "strides",
                                                 "apex_height", "apex_speed", "steps",
                                                 "energy_drift"]))
        self.assertEqual(fields[:2], ["outcome", "reason"])
        axes = [ln.split()[1].rstrip(":") for ln in lines if ln.strip().startswith("axis ")]
        self.assertEqual(axes, ["k", "gamma_td_deg"])
        text = r.stdout
        self.assertIn("12=foot_slip", text)
        self.assertIn("units kJ", text)
        out = self.path("nosuch.png")
        self.fails(BASIN, self.file, "-o", out, "--field", "nosuch", out=out,
                   contains=["nosuch", "energy_drift", "reason"])
        self.fails(BASIN, self.file, out=None, contains="-o")


class PartialTests(Case):
    """A sweep that was interrupted leaves only OUT.h5.partial: plotting OUT.h5 plots it."""

    def test_lone_partial_is_plotted_with_a_note(self):
        mid = self.path("mid.h5")
        write_result(mid + ".partial", [("k", GRID_K), ("gamma_td_deg", GRID_G)],
                     GRID_OUTCOME, complete=False)
        js = self.path("mid.json")
        self.ok(BASIN, mid, "-o", self.path("mid.png"), "--stats-json", js, size=(800, 600),
                note="mid.h5.partial")
        st = self.stats(js)
        self.assertEqual(st["file"], mid + ".partial")
        self.assertEqual(st["counts"], GRID_COUNTS)
        r = run_script(BASIN, mid, "--list-fields")
        self.assert_ok(r)
        self.assertIn("incomplete", r.stdout)
        # the complete file wins when both exist; neither: no such file
        write_result(mid, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME)
        self.ok(BASIN, mid, "-o", self.path("mid2.png"), "--stats-json", js)
        self.assertEqual(self.stats(js)["file"], mid)
        out = self.path("none.png")
        self.fails(BASIN, self.path("none.h5"), "-o", out, out=out, contains="no such file")


# --- plot_trajectory.py ------------------------------------------------------------------------

class TrajectoryTests(Case):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.table = ballistic_trace(2)
        cls.h5 = os.path.join(cls.tmp, "trace.h5")
        cls.csv = os.path.join(cls.tmp, "trace.csv")
        write_trace_h5(cls.h5, cls.table)
        write_trace_csv(cls.csv, cls.table)

    def check_stats(self, js):
        st = self.stats(js)
        phase = self.table[:, 5]
        self.assertEqual(st["samples"], len(phase))
        self.assertEqual(st["touchdowns"], 2)
        self.assertEqual(st["liftoffs"], 2)
        self.assertEqual(st["stance_samples"], int(np.sum(phase == 1)))
        self.assertEqual(len(st["apex_heights"]), 3)  # the start apex and one per stride
        for h in st["apex_heights"]:
            self.assertAlmostEqual(h, 1.0, delta=1e-4)

    def test_hdf5(self):
        js = self.path("trace_h5.json")
        self.ok(TRAJECTORY, self.h5, "-o", self.path("trace_h5.png"), "--stats-json", js,
                size=(900, 700))
        self.check_stats(js)

    def test_csv(self):
        js = self.path("trace_csv.json")
        self.ok(TRAJECTORY, self.csv, "-o", self.path("trace_csv.png"), "--stats-json", js,
                "--figsize", "8", "6", "--dpi", "75", size=(600, 450))
        self.check_stats(js)

    def test_a_fall_is_marked_where_and_why(self):
        table = ballistic_trace(1)
        path, js = self.path("fall.h5"), self.path("fall.json")
        write_trace_h5(path, table, outcome="fall", reason="stance_ground")
        self.ok(TRAJECTORY, path, "-o", self.path("fall.png"), "--stats-json", js)
        end = self.stats(js)["end"]
        self.assertEqual((end["t"], end["x"], end["y"]), tuple(float(v) for v in table[-1, :3]))
        self.assertEqual(end["text"], "fall: the body reached the ground in stance")
        # a periodic run has no end marker
        js2 = self.path("periodic.json")
        self.ok(TRAJECTORY, self.h5, "-o", self.path("periodic.png"), "--stats-json", js2)
        self.assertIsNone(self.stats(js2)["end"])

    def test_bad_input(self):
        out = self.path("bad_trace.png")
        junk = self.path("junk.csv")
        with open(junk, "w") as fh:
            fh.write("a,b\n1,2\n")
        binary = self.path("binary.bin")
        with open(binary, "wb") as fh:
            fh.write(bytes(range(256)) * 4)
        result = self.path("result_for_trace.h5")
        write_result(result, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME)
        rmap = self.path("rm_for_trace.h5")
        write_returnmap(rmap, [1.0, 1.1], [1.0, 1.1])
        self.fails(TRAJECTORY, self.path("missing.h5"), "-o", out, out=out,
                   contains="no such file")
        self.fails(TRAJECTORY, junk, "-o", out, out=out, contains="not a slipsweep trace")
        self.fails(TRAJECTORY, binary, "-o", out, out=out, contains="not a slipsweep trace")
        self.fails(TRAJECTORY, result, "-o", out, out=out, contains="plot_basin.py")
        self.fails(TRAJECTORY, rmap, "-o", out, out=out, contains="plot_return_map.py")


# --- plot_return_map.py ------------------------------------------------------------------------

class ReturnMapTests(Case):
    def test_stable_fixed_point(self):
        y_in = np.linspace(0.90, 1.05, 61)
        y_out = 0.937 + 0.5 * (y_in - 0.937)
        y_out[y_in <= MODEL["l0"] * math.cos(MODEL["gamma_td"])] = np.nan  # falls
        path, js = self.path("rm.h5"), self.path("rm.json")
        write_returnmap(path, y_in, y_out)
        self.ok(RETURNMAP, path, "-o", self.path("rm.png"), "--stats-json", js,
                size=(700, 600))
        fps = self.stats(js)
        self.assertEqual(len(fps), 1, fps)
        self.assertAlmostEqual(fps[0]["apex_height"], 0.937, delta=1e-3)
        self.assertAlmostEqual(fps[0]["slope"], 0.5, delta=0.05)
        self.assertIs(fps[0]["stable"], True)
        # near the touchdown height the point sits in a corner: its label points inward and
        # stays inside the axes, and a zoom centred on it shows it
        self.assertIs(fps[0]["label_inside_axes"], True)
        lo, hi = fps[0]["zoom"]
        self.assertAlmostEqual(0.5 * (lo + hi), fps[0]["apex_height"], delta=1e-9)
        self.assertLess(hi - lo, 0.2 * (1.05 - 0.90))

    def test_stable_and_unstable(self):
        # y_out = y + 2 (y - 0.94)(y - 1.0): fixed points 0.94 (slope 0.88) and 1.0 (slope 1.12),
        # sampled off the grid points, with a stretch of falls in the middle of nowhere
        y_in = np.linspace(0.9013, 1.0413, 50)
        y_out = y_in + 2.0 * (y_in - 0.94) * (y_in - 1.0)
        y_out[:3] = np.nan
        path, js = self.path("rm2.h5"), self.path("rm2.json")
        write_returnmap(path, y_in, y_out)
        self.ok(RETURNMAP, path, "-o", self.path("rm2.png"), "--stats-json", js,
                "--figsize", "6", "6", "--dpi", "100", size=(600, 600))
        fps = self.stats(js)
        self.assertEqual(len(fps), 2, fps)
        self.assertAlmostEqual(fps[0]["apex_height"], 0.94, delta=1e-3)
        self.assertAlmostEqual(fps[0]["slope"], 0.88, delta=0.02)
        self.assertIs(fps[0]["stable"], True)
        self.assertAlmostEqual(fps[1]["apex_height"], 1.0, delta=1e-3)
        self.assertAlmostEqual(fps[1]["slope"], 1.12, delta=0.02)
        self.assertIs(fps[1]["stable"], False)

    def test_no_fixed_point(self):
        y_in = np.linspace(0.95, 1.05, 11)
        path, js = self.path("rm3.h5"), self.path("rm3.json")
        write_returnmap(path, y_in, y_in - 0.05)
        self.ok(RETURNMAP, path, "-o", self.path("rm3.png"), "--stats-json", js)
        self.assertEqual(self.stats(js), [])

    def test_bad_input(self):
        out = self.path("bad_rm.png")
        trace = self.path("trace_for_rm.h5")
        write_trace_h5(trace, ballistic_trace(1))
        bare = self.path("bare_rm.h5")
        with h5py.File(bare, "w") as f:
            f.create_dataset("apex_height_in", data=np.ones(3))
        text = self.path("rm.txt")
        with open(text, "w") as fh:
            fh.write("0.9 0.9\n")
        self.fails(RETURNMAP, self.path("missing.h5"), "-o", out, out=out,
                   contains="no such file")
        self.fails(RETURNMAP, text, "-o", out, out=out, contains="not an HDF5 file")
        self.fails(RETURNMAP, bare, "-o", out, out=out, contains="not a slipsweep returnmap")
        self.fails(RETURNMAP, trace, "-o", out, out=out, contains="plot_trajectory.py")


# --- the interpreter bootstrap ---------------------------------------------------------------

class BootstrapTests(Case):
    def setUp(self):
        self.py = testlib.python_without("numpy")
        if self.py is None:
            self.skipTest("no python3 without numpy on PATH to test the re-exec with")
        if not os.path.exists(testlib.FALLBACK_PYTHON):
            self.skipTest("no /usr/bin/python3")

    def test_reexec_and_missing_package_message(self):
        py = self.py
        grid = self.path("boot.h5")
        write_result(grid, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME)
        out = self.path("boot.png")
        self.ok(BASIN, grid, "-o", out, size=(800, 600), python=py)
        r = run_script(BASIN, "--help", python=py)
        self.assertEqual(r.returncode, 0, r.stderr)
        env = dict(os.environ, SLIPSWEEP_ANALYSIS_NO_REEXEC="1")
        for script in (BASIN, TRAJECTORY, RETURNMAP):
            r = run_script(script, grid, "-o", self.path("never.png"), python=py, env=env)
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertEqual(r.stderr.strip(),
                             f"{os.path.basename(script)}: missing Python package 'numpy' "
                             "(Debian: apt-get install python3-numpy)")
        self.assertFalse(os.path.exists(self.path("never.png")))

    def test_env_helper_is_a_python_with_the_packages(self):
        """`analysis/slipsweep_env.py -c CODE` run by a python3 without numpy: the code runs
        with /usr/bin/python3, reads a file with h5py and xarray (as the README shows)."""
        r = run_script(ENV_HELPER, "--which", python=self.py)
        self.assert_ok(r)
        self.assertEqual(r.stdout.strip(), testlib.FALLBACK_PYTHON)
        grid = self.path("env.h5")
        write_result(grid, [("k", GRID_K), ("gamma_td_deg", GRID_G)], GRID_OUTCOME)
        code = ("import sys, h5py, numpy; f = h5py.File(sys.argv[1], 'r'); "
                "print(int(numpy.sum(f['outcome'][()] == 0)), sys.argv[2])")
        r = run_script(ENV_HELPER, "-c", code, grid, "second", python=self.py)
        self.assert_ok(r)
        self.assertEqual(r.stdout.split(), [str(GRID_COUNTS["periodic"]), "second"])
        if testlib.run([testlib.FALLBACK_PYTHON, "-c", "import xarray, netCDF4"]).returncode:
            self.skipTest("xarray or netCDF4 missing for /usr/bin/python3")
        code = ("import sys, xarray as xr; ds = xr.open_dataset(sys.argv[1], engine='netcdf4'); "
                "print(int(ds.outcome.sel(k=25100, gamma_td_deg=22.9, method='nearest')))")
        r = run_script(ENV_HELPER, "-c", code, grid, python=self.py)
        self.assert_ok(r)
        self.assertEqual(int(r.stdout), int(GRID_OUTCOME[GRID_K.index(25000.0), GRID_G.index(22.0)]))


# --- the real pipeline (only with --slipsweep and --sweep) -----------------------------------

def flags_of(dset):
    """(meanings, values) of a CF flag dataset, read with h5py."""
    meanings = dset.attrs["flag_meanings"]
    meanings = (meanings.decode() if isinstance(meanings, bytes) else str(meanings)).split()
    return meanings, [int(v) for v in dset.attrs["flag_values"]]


class PipelineTests(Case):
    def setUp(self):
        if not (CONFIG["slipsweep"] and CONFIG["sweep"]):
            self.skipTest("needs --slipsweep BIN --sweep SWEEP.json")

    def slipsweep(self, *args):
        r = testlib.run([CONFIG["slipsweep"], *args], timeout=3600)
        self.assert_ok(r)
        return r

    def test_pipeline(self):
        sweep = CONFIG["sweep"]
        res, trace, rmap = self.path("r.h5"), self.path("t.h5"), self.path("rm.h5")
        self.slipsweep("run", sweep, "-o", res, "--quiet", "--force")
        self.slipsweep("trace", sweep, "--at", "k=20000,gamma_td_deg=22", "-o", trace)
        self.slipsweep("returnmap", sweep, "--at", "k=20000,gamma_td_deg=22", "-o", rmap)

        # the basin of the real result: fix every axis beyond two at its first value
        with h5py.File(res, "r") as f:
            outcome = f["outcome"]
            names = [outcome.dims[i][0].name.rsplit("/", 1)[-1] for i in range(outcome.ndim)]
            coords = [f[n][()] for n in names]
            data = outcome[()]
            reason = f["reason"][()]
            flags = {"outcome": flags_of(f["outcome"]), "reason": flags_of(f["reason"])}
            apex = {n: f[n][()] for n in ("apex_height", "apex_speed")}
        at, idx = [], []
        for i, name in enumerate(names):
            if i >= 2 and len(coords[i]) > 1:
                at += ["--at", f"{name}={coords[i][0]!r}"]
                idx.append(0)
            else:
                idx.append(slice(None))
        idx = tuple(idx)
        for field, arr in (("outcome", data), ("reason", reason)):
            js = self.path(f"real_{field}.json")
            self.ok(BASIN, res, "-o", self.path(f"real_{field}.png"), "--field", field,
                    "--stats-json", js, *at, size=(800, 600))
            got = self.stats(js)["counts"]
            self.assertNotIn("other", got)  # every stored value is one of the file's flags
            self.assertEqual(got, counts_of(arr[idx], *flags[field]))
        for field in ("apex_height", "apex_speed", "period", "strides", "steps"):
            self.ok(BASIN, res, "-o", self.path(f"real_{field}.png"), "--field", field, *at,
                    size=(800, 600))

        # apex_height / apex_speed: periodic cells only by default, every cell with --all-cells
        periodic_value = flags["outcome"][1][flags["outcome"][0].index("periodic")]
        periodic = data[idx] == periodic_value
        self.assertTrue(periodic.any() and (~periodic).any(), "the sweep needs both kinds")
        for field, values in apex.items():
            v = values[idx]
            js = self.path(f"real_{field}.json")
            self.ok(BASIN, res, "-o", self.path(f"real_{field}.png"), "--field", field, *at,
                    "--stats-json", js)
            st = self.stats(js)
            self.assertEqual(st["counts"]["not periodic"], int(np.sum(~periodic)))
            self.assertEqual((st["min"], st["max"]), (float(v[periodic].min()),
                                                      float(v[periodic].max())))
            js = self.path(f"real_{field}_all.json")
            self.ok(BASIN, res, "-o", self.path(f"real_{field}_all.png"), "--field", field,
                    *at, "--all-cells", "--stats-json", js)
            st = self.stats(js)
            self.assertNotIn("not periodic", st["counts"])
            self.assertEqual((st["min"], st["max"]), (float(np.nanmin(v)), float(np.nanmax(v))))

        js = self.path("real_trace.json")
        self.ok(TRAJECTORY, trace, "-o", self.path("real_trace.png"), "--stats-json", js,
                size=(900, 700))
        with h5py.File(trace, "r") as f:
            phase = f["phase"][()]
        st = self.stats(js)
        self.assertEqual(st["samples"], len(phase))
        self.assertEqual(st["touchdowns"], int(np.sum((phase[1:] == 1) & (phase[:-1] == 0))))
        self.assertEqual(st["liftoffs"], int(np.sum((phase[1:] == 0) & (phase[:-1] == 1))))

        js = self.path("real_rm.json")
        self.ok(RETURNMAP, rmap, "-o", self.path("real_rm.png"), "--stats-json", js,
                size=(700, 600))
        with h5py.File(rmap, "r") as f:
            y_in, y_out = f["apex_height_in"][()], f["apex_height_out"][()]
            attrs = {k: f.attrs[k] for k in f.attrs}
        o = np.argsort(y_in)
        d = (y_out - y_in)[o]
        ok = np.isfinite(d)
        crossings = int(np.sum(ok[:-1] & ok[1:] & (np.sign(d[:-1]) * np.sign(d[1:]) < 0))
                        + np.sum(ok & (d == 0)))
        fps = self.stats(js)
        self.assertEqual(len(fps), crossings)
        seyfarth = all(abs(float(attrs.get(k, np.nan)) - v) < 1e-9 * max(1.0, abs(v))
                       for k, v in (("m", 80.0), ("l0", 1.0), ("k", 20000.0),
                                    ("energy", 1860.0), ("gamma_td", math.radians(22.0)),
                                    ("c", 0.0), ("tau", 0.0)))
        if seyfarth:  # docs/model.md: a stable fixed point near 0.937 m
            near = [fp for fp in fps if abs(fp["apex_height"] - 0.937) < 0.01]
            self.assertTrue(near and near[0]["stable"], fps)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--slipsweep", metavar="BIN", help="slipsweep executable")
    parser.add_argument("--sweep", metavar="SWEEP.json", help="sweep for the pipeline test")
    args, rest = parser.parse_known_args()
    if bool(args.slipsweep) != bool(args.sweep):
        parser.error("--slipsweep and --sweep go together")
    CONFIG.update(slipsweep=args.slipsweep and os.path.abspath(args.slipsweep),
                  sweep=args.sweep and os.path.abspath(args.sweep))
    testlib.main(argv=[sys.argv[0]] + rest)


if __name__ == "__main__":
    main()
