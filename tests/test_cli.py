#!/usr/bin/env python3
"""The slipsweep command line end to end: exit codes, one-line errors, no half-written
output, and per-cell results that do not depend on threads or engine.

Usage: test_cli.py SLIPSWEEP_BINARY   (run by ctest with an interpreter that has h5py)."""
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import testlib  # tests/testlib.py: the interpreter with the packages, or skip (77)

h5py, np = testlib.require("h5py", "numpy")

BIN = None
SOURCE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIELDS = [name for name, _, _ in testlib.result_fields()]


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


def run(*args, timeout=300, cwd=None):
    return subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def read_csv(path):
    """(attributes, header, rows) of a series CSV."""
    attrs, lines = {}, []
    with open(path) as f:
        for line in f:
            if line.startswith("# "):
                k, v = line[2:].rstrip("\n").split(" = ", 1)
                attrs[k] = v
            else:
                lines.append(line.strip())
    rows = np.array([[float(v) for v in l.split(",")] for l in lines[1:]])
    return attrs, lines[0].split(","), rows


def slow_sweep():
    """Two chunks that end at once (energy below m g y0: no start) and one whose cells take
    minutes (dt = 1e-8 s: 2e7 RK4 steps per stance)."""
    return {"name": "slow", "model": {"m": 80, "l0": 1.0, "g": 9.81, "k": 20000, "apex_height": 1.0},
            "axes": [{"param": "energy", "values": [100, 200, 1860]},
                     {"param": "gamma_td_deg", "linspace": [20, 24, 64]}],
            "integrator": {"dt": 1e-8, "stance_timeout_periods": 1000}}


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
        self.assertIn("--grace-seconds", run("run", "--help").stdout)
        self.assertIn("--apexes", run("trace", "--help").stdout)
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
        """Seeded random edits of a valid sweep: each is accepted (0) or refused (2) with one
        line per error (at most 20 and a count), each naming the file."""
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
                lines = r.stderr.strip().splitlines()
                self.assertTrue(1 <= len(lines) <= 21, r.stderr)
                self.assertTrue(lines[0].startswith("slipsweep: error: " + path + ": "), r.stderr)
                for line in lines[1:]:
                    self.assertTrue(line.startswith(path + ": "), r.stderr)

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
        r = run("trace", path, "--at", "k=20000,gamma_td_deg=22", "-o", os.path.join(blocker, "t.csv"))
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)

    def test_missing_output_directories_are_created(self):
        path = self.write_sweep(sweep_doc(classify={"max_strides": 5}))
        out = os.path.join(self.dir, "new", "sub", "out.h5")
        r = run("run", path, "-o", out, "--quiet")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.isfile(out))
        t = os.path.join(self.dir, "new2", "t.csv")
        r = run("trace", path, "--at", "k=20000,gamma_td_deg=23", "-o", t)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.isfile(t))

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
        quick = run("validate", "--no-estimate", path)  # the same check, no samples
        self.assertEqual(quick.returncode, 0, quick.stderr)
        self.assertEqual(quick.stdout, r.stdout[:r.stdout.index("  expected run time")])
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


    def test_at_range_and_snap(self):
        path = self.write_sweep(sweep_doc())  # k: 8000..40000 in 9 values (step 4000)
        out = os.path.join(self.dir, "t.csv")
        r = run("trace", path, "--at", "k=200000,gamma_td_deg=22", "-o", out)
        self.assert_input_error(r, "--at k=200000", "axis k", "8000", "40000")
        self.assertFalse(os.path.exists(out))
        self.assert_input_error(run("trace", path, "--at", "k=42001,gamma_td_deg=23", "-o", out), "k=42001")
        self.assert_input_error(run("trace", path, "--at", "k=20000,k=24000,gamma_td_deg=23", "-o", out), "twice")
        # Within half a step of the range: snapped, and the cell taken is printed.
        r = run("trace", path, "--at", "k=41999,gamma_td_deg=23", "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        # k index 8, gamma_td_deg = 23 is index 3 of 14..32 in 7: flat 8 * 7 + 3 = 59
        self.assertIn("--at k=41999,gamma_td_deg=23 -> k=40000,gamma_td_deg=23 (cell 59)", r.stdout)
        r = run("trace", path, "--at", "k=20000,gamma_td_deg=23", "-o", out, "--force")  # on the grid: nothing to say
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("->", r.stdout)

    def test_trace_strides_cap_reports_the_full_run(self):
        path = self.write_sweep(sweep_doc())
        res = os.path.join(self.dir, "r.h5")
        self.assertEqual(run("run", path, "-o", res, "--quiet").returncode, 0)
        with h5py.File(res, "r") as f:
            strides, outcome = f["strides"][()], f["outcome"][()]
        i, j = 3, 3  # k = 20000, gamma_td_deg = 23
        self.assertGreater(strides[i, j], 5)
        out = os.path.join(self.dir, "t.h5")
        r = run("trace", path, "--at", "k=20000,gamma_td_deg=23", "-o", out, "--strides", 2)
        self.assertEqual(r.returncode, 0, r.stderr)
        names = ["periodic", "fall", "diverging", "invalid"]
        self.assertIn(f"after {strides[i, j]} strides; the first 2 strides recorded", r.stdout)
        with h5py.File(out, "r") as f:
            a = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
            self.assertEqual(a["outcome"], names[outcome[i, j]])
            self.assertEqual(int(a["strides"]), strides[i, j])
            self.assertEqual(int(a["strides_recorded"]), 2)
            self.assertEqual(int(np.count_nonzero(np.diff(f["phase"][()]) == 1)), 2)  # two touchdowns

    def test_trace_flight_dt_is_bounded(self):
        path = self.write_sweep(sweep_doc())
        out = os.path.join(self.dir, "t.csv")
        for bad in ("0", "-1e-3", "nan", "1e-9"):
            self.assert_input_error(run("trace", path, "--at", "k=20000,gamma_td_deg=23", "-o", out,
                                        "--flight-dt", bad), "--flight-dt")
            self.assertFalse(os.path.exists(out))
        # Flight samples at i * dt: the first flight's times are exact multiples.
        r = run("trace", path, "--at", "k=20000,gamma_td_deg=23", "-o", out, "--flight-dt", "1e-3", "--strides", 1)
        self.assertEqual(r.returncode, 0, r.stderr)
        _, _, rows = read_csv(out)
        first = rows[:np.argmax(rows[:, 5] == 1), 0]
        np.testing.assert_array_equal(first, np.arange(len(first)) * 1e-3)

    def test_apex_trace_matches_the_sweep(self):
        sweep = os.path.join(SOURCE_DIR, "sweeps", "quickstart.json")
        res = os.path.join(self.dir, "q.h5")
        r = run("run", sweep, "-o", res, "--quiet")
        self.assertEqual(r.returncode, 0, r.stderr)
        with h5py.File(res, "r") as f:
            k, g = f["k"][()], f["gamma_td_deg"][()]
            fields = {n: f[n][()] for n in FIELDS}
        reasons = ["periodic", "flight_ground", "stance_ground", "backward", "budget", "unbounded",
                   "stance_timeout", "no_start", "converging"]
        checked = set()
        for i, j in zip(*np.nonzero(np.ones_like(fields["outcome"]))):
            reason = int(fields["reason"][i, j])
            if reason in checked:
                continue
            checked.add(reason)
            out = os.path.join(self.dir, f"apex{reason}.csv")
            r = run("trace", sweep, "--at", f"k={k[i]!r},gamma_td_deg={g[j]!r}", "-o", out, "--apexes")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertNotIn("->", r.stdout)  # exact grid values: no snapping
            attrs, header, rows = read_csv(out)
            self.assertEqual(header, ["stride", "t", "x", "apex_height", "apex_speed", "energy"])
            self.assertEqual(attrs["kind"], "slipsweep apex trace")
            self.assertEqual(attrs["reason"], reasons[reason])
            strides = int(fields["strides"][i, j])
            self.assertEqual(int(attrs["strides"]), strides)
            # One row per apex 0..n; the run ends in stride n (at apex n) or in stride n + 1.
            n = rows[-1, 0]
            np.testing.assert_array_equal(rows[:, 0], np.arange(len(rows)))
            self.assertEqual(n, strides - (0 if reasons[reason] in ("periodic", "budget", "unbounded",
                                                                     "backward", "converging") else 1))
            stored = [fields["apex_height"][i, j], fields["apex_speed"][i, j]]
            if reasons[reason] == "converging":
                # The sweep stores the extrapolated limit: within converge_tol (1e-3 l0) of the last apex.
                np.testing.assert_allclose(rows[-1, 3:5], stored, rtol=0, atol=1e-3)
            else:
                # The last apex is the sweep's apex, bit for bit (CSV keeps 17 digits; NaN equals NaN).
                np.testing.assert_array_equal(rows[-1, 3:5], stored)
            # Passive model: the energy at every apex is the sweep's energy (RK4 error only).
            finite = np.isfinite(rows[:, 5])
            np.testing.assert_allclose(rows[finite, 5], 1860.0, rtol=1e-9)
            self.assertTrue(np.all(np.diff(rows[:, 1]) > 0))
        self.assertGreaterEqual(len(checked), 3, checked)

    def test_signals_stop_a_chunk_that_never_ends(self):
        path = self.write_sweep(slow_sweep())
        out = os.path.join(self.dir, "slow.h5")

        def start(*extra):
            p = subprocess.Popen([BIN, "run", path, "-o", out, "--quiet", "--threads", "1",
                                  "--checkpoint-seconds", "1e-9", *extra],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            time.sleep(1.5)  # the two quick chunks are done and flushed, the slow one runs
            self.assertIsNone(p.poll(), p.stderr.read() if p.poll() is not None else "")
            return p

        p = start("--force")
        p.send_signal(signal.SIGTERM)
        time.sleep(1.0)
        self.assertIsNone(p.poll(), "the first SIGTERM stopped a chunk in flight")
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
        self.assertLess(time.monotonic() - t0, 1.0)
        self.assertEqual(p.returncode, 143, err)
        self.assertIn("second signal: stopped at once", err)
        r = run("status", out)
        self.assertIn("128 of 192 cells", r.stdout)
        # --resume accepts the file (both quick chunks verified); a grace period of 1 s ends it.
        p = start("--resume", "--grace-seconds", "1")
        t0 = time.monotonic()
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
        self.assertLess(time.monotonic() - t0, 2.5)
        self.assertGreater(time.monotonic() - t0, 0.9)
        self.assertEqual(p.returncode, 143, err)
        self.assertNotIn("failed verification", err)
        self.assertIn("did not finish within 1 s", err)
        self.assertIn("128 of 192 cells", run("status", out).stdout)

    def test_resume_summary_counts_session_and_file(self):
        doc = {"name": "resume_summary", "model": {"m": 80, "l0": 1.0, "g": 9.81, "energy": 1860, "apex_height": 1.0},
               "axes": [{"param": "k", "linspace": [5000, 50000, 256]},
                        {"param": "gamma_td_deg", "linspace": [10, 40, 64]}]}
        path = self.write_sweep(doc)
        out = os.path.join(self.dir, "r.h5")
        p = subprocess.Popen([BIN, "run", path, "-o", out, "--quiet", "--threads", "1", "--checkpoint-seconds", "0.01"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        done = 0
        deadline = time.monotonic() + 120
        while done == 0 and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
            st = run("status", out)
            if st.returncode == 0:
                done = int(st.stdout.split(", ")[1].split()[0])
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=120)
        self.assertEqual(p.returncode, 130, "the run ended before it could be interrupted")
        before = int(run("status", out).stdout.split(", ")[1].split()[0])
        self.assertGreater(before, 0)
        self.assertLess(before, 16384)
        r = run("run", path, "-o", out, "--quiet", "--resume")
        self.assertEqual(r.returncode, 0, r.stderr)
        session = 16384 - before
        self.assertIn(f"{session} cells computed in this session", r.stdout)
        self.assertIn(f"the file has 16384 of 16384 cells: {session} from this session, {before} from earlier ones",
                      r.stdout)
        lines = r.stdout.splitlines()
        whole = lines.index("outcomes of all 16384 cells of the file:")
        session_counts = [int(l.split(": ")[1]) for l in lines[:whole] if l.startswith("  ")]
        file_counts = [int(l.split(": ")[1]) for l in lines[whole + 1:] if l.startswith("  ")]
        self.assertEqual(sum(session_counts), session)
        with h5py.File(out, "r") as f:
            outcome = f["outcome"][()].ravel()
        self.assertEqual(file_counts, [int((outcome == k).sum()) for k in range(len(file_counts))])

    def test_bench_json_and_default_workload(self):
        weird = os.path.join(self.dir, 'we"ird\\name.json')
        with open(weird, "w") as f:
            json.dump(sweep_doc(axes=[{"param": "k", "linspace": [15000, 25000, 4]},
                                      {"param": "gamma_td_deg", "linspace": [20, 24, 4]}],
                                classify={"max_strides": 10}), f)
        out = os.path.join(self.dir, "b.json")
        r = run("bench", "--sweep", weird, "--json", out, "--threads", 2)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            doc = json.load(f)
        self.assertEqual(doc["sweep"], weird)
        self.assertTrue(doc["identical"])
        self.assertIsNone(doc["rows"][0]["runs_per_s"])
        self.assertEqual([row["runs"] for row in doc["rows"][1:7]], [16] * 6)  # 4 engine rows, 2 atlas rows
        bounds = doc["rows"][7]  # boundaries along gamma_td_deg: one run per row of k
        self.assertEqual((bounds["name"], bounds["runs"], bounds["threads"]), ("boundaries", 4, 2))
        self.assertGreater(bounds["rk4_steps"], 0)
        self.assertEqual(doc["atlas_cells"], 16)
        atlas = [row for row in doc["rows"] if row["name"].startswith("atlas")]
        self.assertEqual([row["threads"] for row in atlas], [1, 2])
        self.assertGreater(doc["atlas_fraction_of_batch"], 0)
        kernel = [l for l in r.stdout.splitlines() if l.startswith("bare stance kernel")][0]
        self.assertEqual(kernel.split()[5], "-")  # runs/s does not apply
        # Outside the repository the default workload is still found.
        p = subprocess.Popen([BIN, "bench"], cwd=self.dir, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first = p.stdout.readline()
        p.kill()
        p.communicate()
        self.assertIn(os.path.join(SOURCE_DIR, "sweeps", "bench.json"), first)

    def test_set_overrides_a_fixed_parameter(self):
        """--set speed=6 on a sweep that gives the energy: the same bytes as a file that gives
        speed 6 itself (written here by hand), for run; any input form; refusals in one line."""
        doc = sweep_doc()
        path = self.write_sweep(doc)
        by_hand = dict(doc, model=dict({k: v for k, v in doc["model"].items() if k != "energy"}, speed=6))
        hand = self.write_sweep(by_hand, "hand.json")
        a, b = os.path.join(self.dir, "a.h5"), os.path.join(self.dir, "b.h5")
        self.assertEqual(run("run", hand, "-o", a, "--quiet").returncode, 0)
        r = run("run", path, "--set", "speed=6", "-o", b, "--quiet")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(a, "rb") as fa, open(b, "rb") as fb:
            self.assertTrue(fa.read() == fb.read(), "--set speed=6 differs from a file with speed 6")
        # Another form of a fixed parameter: alpha0_deg for a sweep that gives gamma_td_deg.
        row = self.write_sweep({"name": "row", "model": {"m": 80, "l0": 1.0, "g": 9.81, "k": 20000,
                                                         "energy": 1860, "apex_height": 1.0,
                                                         "gamma_td_deg": 30},
                                "axes": []}, "row.json")
        r = run("validate", row, "--set", "alpha0_deg=68")
        self.assertEqual(r.returncode, 0, r.stderr)
        t = os.path.join(self.dir, "t.csv")
        r = run("trace", row, "--set", "alpha0_deg=68", "-o", t, "--apexes")
        self.assertEqual(r.returncode, 0, r.stderr)
        attrs, _, _ = read_csv(t)
        self.assertAlmostEqual(float(attrs["gamma_td"]), math.radians(22), places=12)
        for bad, needle in (("k=2e4", "axis"), ("reynolds=3", "reynolds"), ("speed=abc", "abc"),
                            ("speed=6,energy=2000", "already set"), ("speed", "NAME=VALUE")):
            self.assert_input_error(run("run", path, "--set", bad, "-o", os.path.join(self.dir, "x.h5")), needle)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "x.h5")))


if __name__ == "__main__":
    BIN = os.path.abspath(sys.argv.pop(1))
    unittest.main(verbosity=1)
