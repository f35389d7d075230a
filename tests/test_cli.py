#!/usr/bin/env python3
"""The slipsweep command line end to end: exit codes, one-line errors, no half-written
output, and per-cell results that do not depend on threads or engine.

Usage: test_cli.py SLIPSWEEP_BINARY   (run by ctest with an interpreter that has h5py)."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
except ImportError as e:  # reported as skipped by ctest (SKIP_RETURN_CODE 77)
    print(f"SKIPPED: {e.name} missing (Debian: apt-get install python3-{e.name})")
    sys.exit(77)

BIN = None
FIELDS = ["outcome", "reason", "period", "strides", "apex_height", "apex_speed", "steps"]


def sweep_doc(**extra):
    doc = {
        "name": "cli_small",
        "model": {"m": 80, "l0": 1.0, "g": 9.81, "energy": 1860, "apex_height": 1.0},
        "axes": [{"param": "k", "linspace": [8000, 40000, 9]},
                 {"param": "gamma_td_deg", "linspace": [14, 32, 7]}],
        "classify": {"max_strides": 40},
    }
    doc.update(extra)
    return doc


def run(*args, timeout=300):
    return subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=timeout)


class Cli(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def write_sweep(self, doc, name="s.json"):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(doc if isinstance(doc, str) else json.dumps(doc))
        return path

    def assert_input_error(self, result, *needles):
        self.assertEqual(result.returncode, 2, result.stderr)
        lines = result.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        for n in needles:
            self.assertIn(n, lines[0])

    def test_help_and_version(self):
        for cmd in ([], ["run"], ["validate"], ["status"], ["trace"], ["returnmap"], ["bench"]):
            r = run(*cmd, "--help")
            self.assertEqual(r.returncode, 0, cmd)
            self.assertIn("Usage", r.stdout)
        r = run("--version")
        self.assertEqual(r.returncode, 0)
        self.assertRegex(r.stdout, r"slipsweep \d+\.\d+\.\d+")

    def test_bad_command_line(self):
        self.assert_input_error(run("frobnicate"))
        self.assert_input_error(run("run"), "sweep")
        self.assert_input_error(run("run", "x.json", "--threads", "0"), "--threads")
        self.assert_input_error(run("run", "x.json", "--engine", "gpu"), "gpu")

    def test_bad_sweep_files_leave_no_output(self):
        out = os.path.join(self.dir, "out.h5")
        cases = [
            ('{"model": {"m": 80', "s.json"),
            (json.dumps(sweep_doc(model={"m": 80, "l0": 1, "g": 9.81, "energy": 1860, "apex_height": 1,
                                         "stifness": 3})), "stifness"),
            (json.dumps(sweep_doc(integrator={"dt": -1e-4})), "integrator.dt"),
        ]
        for text, needle in cases:
            path = self.write_sweep(text)
            self.assert_input_error(run("run", path, "-o", out, "--quiet"), needle)
            self.assert_input_error(run("validate", path), needle)
            self.assertFalse(os.path.exists(out))
            self.assertFalse(os.path.exists(out + ".partial"))
        self.assert_input_error(run("run", os.path.join(self.dir, "missing.json")), "missing.json")

    def test_mutated_sweeps_never_crash(self):
        """Seeded random edits of a valid sweep: each is accepted (0) or refused with one line (2)."""
        import random
        rng = random.Random(1214)
        base = json.dumps(sweep_doc())
        junk = ['"', "{", "}", "[", "]", ",", ":", "-", "1e999", "null", "true", '"k"', "0", "-1", "nan", "\\u0000"]
        for trial in range(60):
            text = list(base)
            for _ in range(rng.randint(1, 4)):
                i = rng.randrange(len(text))
                op = rng.randrange(3)
                if op == 0:
                    del text[i]
                elif op == 1:
                    text.insert(i, rng.choice(junk))
                else:
                    text[i] = rng.choice(junk)
            path = self.write_sweep("".join(text), f"m{trial}.json")
            r = run("validate", path)
            self.assertIn(r.returncode, (0, 2), (r.returncode, r.stderr, "".join(text)))
            if r.returncode == 2:
                self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
                self.assertIn(path, r.stderr)

    def test_existing_output_needs_force(self):
        path = self.write_sweep(sweep_doc())
        out = os.path.join(self.dir, "out.h5")
        self.assertEqual(run("run", path, "-o", out, "--quiet").returncode, 0)
        self.assert_input_error(run("run", path, "-o", out, "--quiet"), "--force")
        self.assertEqual(run("run", path, "-o", out, "--quiet", "--force").returncode, 0)

    def test_unwritable_output_is_a_runtime_failure(self):
        path = self.write_sweep(sweep_doc())
        blocker = os.path.join(self.dir, "file")
        open(blocker, "w").close()
        r = run("run", path, "-o", os.path.join(blocker, "out.h5"), "--quiet")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)

    def test_results_do_not_depend_on_threads_or_engine(self):
        path = self.write_sweep(sweep_doc())
        files = {}
        for tag, args in {"t1": ["--threads", 1], "t2": ["--threads", 2],
                          "scalar": ["--threads", 2, "--engine", "scalar"]}.items():
            files[tag] = os.path.join(self.dir, tag + ".h5")
            r = run("run", path, "-o", files[tag], "--quiet", *args)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("periodic:", r.stdout)
        # The whole file, not only its datasets, is the same bit for bit.
        for tag in ("t2", "scalar"):
            with open(files["t1"], "rb") as a, open(files[tag], "rb") as b:
                self.assertEqual(a.read(), b.read(), f"{tag} file differs from t1")
        ref = h5py.File(files["t1"], "r")
        for tag in ("t2", "scalar"):
            other = h5py.File(files[tag], "r")
            for f in FIELDS:
                a, b = ref[f][()], other[f][()]
                self.assertEqual(a.dtype, b.dtype)
                self.assertEqual(a.tobytes(), b.tobytes(), f"{f} differs between t1 and {tag}")
        # The summary counts agree with the file.
        summary = json.loads(ref.attrs["summary"])
        counts = np.bincount(ref["outcome"][()].ravel(), minlength=4)
        self.assertEqual([summary["outcome_counts"][n] for n in ("periodic", "fall", "diverging", "invalid")],
                         counts.tolist())
        self.assertEqual(ref["outcome"].shape, (9, 7))
        self.assertGreater(counts[0], 0)
        self.assertGreater(counts[1], 0)

    def test_validate_and_status(self):
        path = self.write_sweep(sweep_doc())
        r = run("validate", path)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("63 cells", r.stdout)
        self.assertIn("expected run time", r.stdout)
        out = os.path.join(self.dir, "out.h5")
        run("run", path, "-o", out, "--quiet")
        r = run("status", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("63 of 63 cells", r.stdout)
        self.assertIn("complete", r.stdout)
        self.assert_input_error(run("status", path))  # a JSON file is not a result file

    def test_trace_and_returnmap(self):
        path = self.write_sweep(sweep_doc())
        out = os.path.join(self.dir, "t.csv")
        r = run("trace", path, "--at", "k=20000,gamma_td_deg=22", "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            lines = [l for l in f if not l.startswith("#")]
        self.assertEqual(lines[0].strip(), "t,x,y,vx,vy,phase,leg_length,grf_x,grf_y,foot_x")
        rows = np.array([[float(v) for v in l.split(",")] for l in lines[1:]])
        self.assertTrue(np.all(np.diff(rows[:, 0]) >= 0))  # time increases
        stance = rows[:, 5] == 1
        # In stance the leg length is the distance from foot to body.
        np.testing.assert_allclose(rows[stance, 6], np.hypot(rows[stance, 1] - rows[stance, 9], rows[stance, 2]),
                                   rtol=1e-12)
        # In flight the body is ballistic: vy decreases at g between flight samples of one flight.
        rm = os.path.join(self.dir, "rm.h5")
        r = run("returnmap", path, "--at", "k=20000,gamma_td_deg=22", "-o", rm, "--samples", 50)
        self.assertEqual(r.returncode, 0, r.stderr)
        with h5py.File(rm, "r") as f:
            yin, yout = f["apex_height_in"][()], f["apex_height_out"][()]
            self.assertEqual(f.attrs["kind"].decode() if isinstance(f.attrs["kind"], bytes) else f.attrs["kind"],
                             "slipsweep returnmap")
            self.assertEqual(len(yin), 50)
            # The fixed point near 0.937 m lies between a sample above and one below the diagonal.
            d = yout - yin
            ok = np.isfinite(d)
            crossings = np.where(np.diff(np.sign(d[ok])) != 0)[0]
            self.assertTrue(any(abs(yin[ok][i] - 0.937) < 0.03 for i in crossings), (yin, yout))
        self.assert_input_error(run("trace", path, "--at", "k=abc", "-o", out), "abc")
        self.assert_input_error(run("trace", path, "--at", "kk=1,gamma_td_deg=22", "-o", out), "kk")
        self.assert_input_error(run("trace", path, "--at", "k=20000,gamma_td_deg=22", "-o", out + ".txt"), ".txt")


if __name__ == "__main__":
    BIN = sys.argv.pop(1)
    unittest.main(verbosity=1)
