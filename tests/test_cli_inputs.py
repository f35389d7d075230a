#!/usr/bin/env python3
"""Hostile and mistaken sweep files on every command that reads one (validate, run,
fixedpoints, trace, returnmap): each is refused in one line with exit 2 within seconds and
writes nothing, or accepted with the warnings and notes it deserves. Deep nesting, devices,
pipes and oversized files, names that leave results/, an event tolerance or a step that
doubles or the stance cannot resolve, absurd scales, all errors of a file at once, starts that
fall at once, the energy of a speed sweep, one word for the rate; and the claim of the docs
about where the flip of the Seyfarth band lies, against the atlas.

Usage: test_cli_inputs.py SLIPSWEEP_BINARY
"""

import json
import math
import os
import pty
import select
import subprocess
import threading

import testlib

h5py, np = testlib.require("h5py", "numpy")

ROOT = testlib.ROOT
MODEL = {"m": 80, "l0": 1.0, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "energy": 1860, "apex_height": 1.0}
TIMEOUT = 20  # seconds: every refusal comes at once; more is a hang


def sweep(**extra):
    doc = {"name": "inputs", "model": dict(MODEL), "classify": {"max_strides": 10}}
    doc.update(extra)
    return doc


class Inputs(testlib.TempDirCase):
    def write(self, name, doc):
        path = self.path(name)
        with open(path, "w") as f:
            f.write(doc if isinstance(doc, str) else json.dumps(doc))
        return path

    def commands(self, path, out):
        """Every command that reads a sweep, writing (if at all) to `out`."""
        return [["validate", path], ["run", path, "-o", out, "--quiet"], ["fixedpoints", path, "-o", out, "--quiet"],
                ["trace", path, "-o", out], ["returnmap", path, "-o", out]]

    def assert_refused_everywhere(self, path, *needles):
        out = self.path("out.h5")
        for cmd in self.commands(path, out):
            with self.subTest(cmd=cmd[0]):
                r = testlib.slipsweep(*cmd, timeout=TIMEOUT, cwd=self.dir)
                self.assert_input_error(r, *needles)
                self.assertLess(len(r.stderr), 400, r.stderr)
                self.assertFalse(any(n.startswith("out.h5") for n in os.listdir(self.dir)), os.listdir(self.dir))

    def test_deep_nesting(self):
        path = self.write("deep.json", "[" * 60000 + "]" * 60000)
        self.assert_refused_everywhere(path, "deep.json", "nested deeper than 64 levels")
        path = self.write("deep_obj.json", '{"model": ' + '{"a": ' * 100 + "1" + "}" * 101)
        self.assert_refused_everywhere(path, "nested deeper than 64 levels")

    def test_devices_directories_and_size(self):
        for dev in ("/dev/zero", "/dev/urandom"):
            self.assert_refused_everywhere(dev, dev, "not a regular file or a pipe")
        self.assert_refused_everywhere(self.dir, self.dir, "Is a directory")
        big = self.path("big.json")
        with open(big, "w") as f:
            f.write(json.dumps(sweep()) + " " * (16 << 20))
        self.assert_refused_everywhere(big, "big.json", "more than the 16 MiB")

    def test_pipes(self):
        fifo = self.path("fifo.json")
        os.mkfifo(fifo)
        # no writer: read as empty at once, not waited for
        self.assert_input_error(testlib.slipsweep("validate", fifo, timeout=TIMEOUT), "fifo.json", "invalid JSON")
        # a pipe that carries a sweep is read; one that never ends stops at the bound
        good = json.dumps(sweep()).encode()
        r = subprocess.run([testlib.slipsweep_binary(), "validate", "/dev/stdin"], input=good, capture_output=True,
                           timeout=TIMEOUT)
        self.assertEqual(r.returncode, 0, r.stderr)
        p = subprocess.Popen([testlib.slipsweep_binary(), "validate", "/dev/stdin"], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)

        def feed():
            try:
                while True:
                    p.stdin.write(b" " * 65536)
            except (BrokenPipeError, ValueError, OSError):
                pass

        writer = threading.Thread(target=feed, daemon=True)
        writer.start()
        killer = threading.Timer(TIMEOUT, p.kill)  # a reader that never stops fails, not hangs
        killer.start()
        try:
            err = p.stderr.read()
            code = p.wait()
        finally:
            killer.cancel()
            p.kill()
        self.assertEqual(code, 2, err)
        self.assertEqual(len(err.decode().strip().splitlines()), 1, err)
        self.assertIn(b"more than the 16 MiB", err)

    def test_name_stays_in_results(self):
        nest = self.path(os.path.join("a", "b", "c"))
        os.makedirs(nest)
        for name in ("../../../escape", "x/y", "..", "bad\u0001name"):
            with self.subTest(name=name):
                path = self.write("named.json", sweep(name=name))
                for cmd in (["validate", path], ["run", path, "--quiet"], ["fixedpoints", path, "--quiet"]):
                    r = testlib.slipsweep(*cmd, timeout=TIMEOUT, cwd=nest)
                    self.assert_input_error(r, "named.json: name: ", "plain file name")
                self.assertFalse(os.path.exists(self.path("escape.h5")))
                self.assertFalse(os.path.exists(os.path.join(nest, "results")))

    def test_event_tol_floor(self):
        dt = 1e-4
        floor = 4 * math.ulp(dt)  # the spacing of doubles just above dt, four times
        path = self.write("tol.json", sweep(integrator={"dt": dt, "event_tol": 1e-21}))
        self.assert_refused_everywhere(path, "integrator.event_tol", "event_tol = 1e-21", "4 ulp of dt")
        line = testlib.slipsweep("validate", path, timeout=TIMEOUT).stderr
        shown = float(line.split("must be >= ")[1].split()[0])  # the floor, 3 digits, rounded up
        self.assertTrue(floor <= shown <= 1.01 * floor, line)
        # at the floor the bisection ends: one cell runs to its end
        path = self.write("floor.json", sweep(integrator={"dt": dt, "event_tol": floor}))
        r = testlib.slipsweep("run", path, "-o", self.path("floor.h5"), "--quiet", timeout=120)
        self.assert_ok(r)
        with h5py.File(self.path("floor.h5")) as f:
            self.assertEqual(int(f["strides"][()]), 10)  # the periodic Seyfarth cell runs its budget

    def test_step_size_and_scales(self):
        T = math.pi * math.sqrt(MODEL["m"] / MODEL["k"])
        for dt in (1e12, 2.5, 0.02):
            with self.subTest(dt=dt):
                path = self.write("dt.json", sweep(integrator={"dt": dt, "event_tol": dt * 1e-6}))
                self.assert_refused_everywhere(path, "integrator.dt", "more than T/20 = ", f"= {T:.3g} s")
                line = testlib.slipsweep("validate", path, timeout=TIMEOUT).stderr
                shown = float(line.split("T/20 = ")[1].split()[0])  # T/20, 3 digits, rounded down
                self.assertTrue(0.99 * T / 20 <= shown <= T / 20, line)
        r = testlib.slipsweep("validate", self.write("dt.json", sweep(integrator={"dt": T / 50})), timeout=TIMEOUT)
        self.assert_ok(r)
        self.assertIn("integrator.dt: warning: dt = ", r.stderr)
        self.assertIn("is coarse: 50 steps per stance", r.stderr)
        for key, value, needle in (("k", 1e300, "k = 1e+300"), ("m", 1e-300, "m = 1e-300"), ("g", 1e30, "g = 1e+30")):
            with self.subTest(key=key):
                path = self.write("scale.json", sweep(model=dict(MODEL, **{key: value})))
                self.assert_refused_everywhere(path, f"model.{key}", needle, "outside the supported range")

    def test_every_error_at_once(self):
        doc = sweep(froude=1, model=dict(MODEL, m=-1, stifness=3), integrator={"dt": -1},
                    classify={"max_period": 0})
        r = testlib.slipsweep("validate", self.write("many.json", doc), timeout=TIMEOUT)
        self.assert_exit(r, 2)
        lines = r.stderr.strip().splitlines()
        self.assertEqual(len(lines), 5, r.stderr)
        self.assertIn("(root): unknown key 'froude'; the keys of the sweep are name, description, model", lines[0])
        self.assertIn("model: unknown key 'stifness'; did you mean 'k'?", lines[1])
        self.assertIn("model.m: m = -1: must be > 0", lines[2])
        self.assertIn("integrator.dt: dt = -1", lines[3])
        self.assertIn("classify.max_period: max_period = 0", lines[4])

    def test_starts_that_fall_are_counted_and_do_fall(self):
        model = {k: v for k, v in MODEL.items() if k not in ("gamma_td_deg", "apex_height")}
        doc = sweep(model=model, axes=[{"param": "alpha0_deg", "values": [60, 68, 90, 95]},
                                       {"param": "apex_height", "values": [0.85, 0.95, 1.0, 1.1]}])
        path = self.write("falls.json", doc)
        r = testlib.slipsweep("validate", path, timeout=TIMEOUT)
        self.assert_ok(r)
        # counted here: gamma_td = 90 - alpha0, touchdown height l0 cos(gamma_td)
        cells = [(a, y) for a in (60, 68, 90, 95) for y in (0.85, 0.95, 1.0, 1.1)]
        behind = sum(1 for a, y in cells if 90 - a < 0)
        low = sum(1 for a, y in cells if y <= math.cos(math.radians(90 - a)))
        self.assertIn(f"warning: {behind} of 16 cells have gamma_td < 0", r.stderr)
        self.assertIn(f"warning: {low} of 16 cells start at or below the touchdown height", r.stderr)
        # and every cell that starts at or below touchdown falls in the first stride
        out = self.path("falls.h5")
        self.assert_ok(testlib.slipsweep("run", path, "-o", out, "--quiet", timeout=120))
        with h5py.File(out) as f:
            meanings = f["outcome"].attrs["flag_meanings"]
            meanings = (meanings.decode() if isinstance(meanings, bytes) else meanings).split()
            outcome, strides = f["outcome"][...], f["strides"][...]
        for i, (a, y) in enumerate(cells):
            if y <= math.cos(math.radians(90 - a)):
                self.assertEqual(meanings[outcome.flat[i]], "fall", (a, y))
                self.assertEqual(strides.flat[i], 1, (a, y))

    def test_speed_note(self):
        model = {k: v for k, v in MODEL.items() if k not in ("energy", "apex_height")}
        doc = sweep(model=dict(model, speed=5), axes=[{"param": "apex_height", "values": [0.95, 1.05]}])
        r = testlib.slipsweep("validate", self.write("speed.json", doc), timeout=TIMEOUT)
        self.assert_ok(r)
        e = [80 * 9.81 * y + 0.5 * 80 * 25 for y in (0.95, 1.05)]
        self.assertIn(f"note: speed is the forward speed at the start apex, so with apex_height swept the energy", r.stdout)
        self.assertIn(f"{e[0]:.4g} to {e[1]:.4g} J", r.stdout)
        # The Froude form of the same speed: Fr = v^2 / (g l0) = 25 / 9.81, the same energies.
        doc = sweep(model=dict(model, froude=25 / 9.81), axes=[{"param": "apex_height", "values": [0.95, 1.05]}])
        r = testlib.slipsweep("validate", self.write("froude.json", doc), timeout=TIMEOUT)
        self.assert_ok(r)
        self.assertIn("note: froude is the Froude number v^2 / (g l0) of the forward speed at the start apex, so "
                      "with apex_height swept the energy", r.stdout)
        self.assertIn(f"{e[0]:.4g} to {e[1]:.4g} J", r.stdout)
        # the docs say so where speed is documented
        with open(os.path.join(ROOT, "docs", "model.md")) as f:
            row = [l for l in f if l.startswith("| v0 | `speed`")][0]
        self.assertIn("apex_height", row)

    def test_rates_are_cells_per_second(self):
        """The progress line (drawn on a terminal: stderr is a pseudo-terminal here) and the
        summary of run and fixedpoints name the rate alike."""
        doc = sweep(axes=[{"param": "k", "values": [15000, 20000]}], model={k: v for k, v in MODEL.items() if k != "k"})
        path = self.write("rate.json", doc)
        for cmd in ("run", "fixedpoints"):
            with self.subTest(cmd=cmd):
                master, slave = pty.openpty()
                try:
                    r = subprocess.run([testlib.slipsweep_binary(), cmd, path, "-o", self.path(f"rate_{cmd}.h5")],
                                       stdout=subprocess.PIPE, stderr=slave, text=True, timeout=120)
                    os.close(slave)
                    slave = -1
                    progress = b""
                    while select.select([master], [], [], 0.5)[0]:
                        try:
                            chunk = os.read(master, 65536)
                        except OSError:
                            break
                        if not chunk:
                            break
                        progress += chunk
                finally:
                    os.close(master)
                    if slave >= 0:
                        os.close(slave)
                self.assertEqual(r.returncode, 0, progress)
                progress = progress.decode()
                self.assertIn("2/2 cells", progress)
                self.assertIn("cells/s", progress)  # the progress line
                self.assertIn("cells/s", r.stdout)  # the summary
                self.assertNotIn("runs/s", progress + r.stdout)

    def test_flip_lies_at_the_low_gamma_td_end(self):
        """The stable band of the Seyfarth plane at k = 20 kN/m: its multiplier nears -1 (the
        flip) at the smallest gamma_td (the steeper leg, the larger alpha0) and +1 at the largest."""
        model = dict(MODEL, energy=1784.8, c=0, tau=0)
        del model["gamma_td_deg"]
        doc = sweep(model=model, axes=[{"param": "gamma_td_deg", "linspace": [20.5, 24.5, 17]}], name="flip")
        out = self.path("flip.h5")
        self.assert_ok(testlib.slipsweep("fixedpoints", self.write("flip.json", doc), "-o", out, "--quiet", timeout=300))
        with h5py.File(out) as f:
            gammas = f["gamma_td_deg"][...]
            stable = f["fixed_point_stable"][...]
            mult = f["fixed_point_multiplier_real"][...][:, :, 0]  # P_E' of the 1-D map
        band = sorted((g, m) for g, s_row, m_row in zip(gammas, stable, mult) for s, m in zip(s_row, m_row) if s == 1)
        self.assertGreater(len(band), 3, band)
        band.sort()
        self.assertLess(band[0][1], -0.5, band)   # low gamma_td end: towards the flip at -1
        self.assertGreater(band[-1][1], 0.5, band)  # high gamma_td end: towards the saddle-node at +1
        for doc_path, needle in (("README.md", "low gamma_td end"), (os.path.join("docs", "model.md"), "low gamma_td")):
            with open(os.path.join(ROOT, doc_path)) as f:
                text = f.read()
            self.assertIn(needle, text, doc_path)
            self.assertNotIn("flat-angle end", text, doc_path)


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY")
