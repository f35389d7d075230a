#!/usr/bin/env python3
"""Interrupted sweeps: SIGINT / SIGTERM / SIGKILL at seeded random moments, then --resume,
compared field by field with an uninterrupted run; refusals of changed sweeps and damaged
files; readers see undone cells as missing.

Usage: test_resume.py SLIPSWEEP_BINARY"""
import importlib.util
import json
import os
import random
import signal
import sys
import time

import testlib
from testlib import slipsweep as run

h5py, np = testlib.require("h5py", "numpy")
SWEEP = {
    "name": "resume_test",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "energy": 1860, "apex_height": 1.0},
    "axes": [{"param": "k", "linspace": [5000, 50000, 96]},
             {"param": "gamma_td_deg", "linspace": [10, 40, 80]}],
}


def field_names(f):
    """The fields of a result file: the datasets that have dimension scales attached."""
    return [n for n, d in f.items()
            if isinstance(d, h5py.Dataset) and d.ndim > 0 and len(d.dims[0]) > 0]


class Resume(testlib.TempDirCase):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.sweep = os.path.join(cls.dir, "s.json")
        with open(cls.sweep, "w") as f:
            json.dump(SWEEP, f)
        cls.ref = os.path.join(cls.dir, "ref.h5")
        t0 = time.monotonic()
        r = run("run", cls.sweep, "-o", cls.ref, "--quiet")
        cls.seconds = time.monotonic() - t0
        assert r.returncode == 0, testlib.describe(r)
        with h5py.File(cls.ref, "r") as f:
            cls.expected = {k: f[k][()] for k in field_names(f)}
        assert "outcome" in cls.expected and len(cls.expected) >= 7, sorted(cls.expected)

    def assert_same_as_reference(self, path):
        with open(path, "rb") as a, open(self.ref, "rb") as b:  # the whole file, bit for bit
            self.assertEqual(a.read(), b.read(), f"{path} differs from the uninterrupted run")
        with h5py.File(path, "r") as f:
            self.assertEqual(sorted(field_names(f)), sorted(self.expected))
            for k in self.expected:
                self.assertEqual(f[k][()].tobytes(), self.expected[k].tobytes(), k)
            self.assertEqual(int(f.attrs["complete"]), 1)

    def interrupt(self, out, sig, delay, resume):
        args = ["run", self.sweep, "-o", out, "--quiet", "--checkpoint-seconds", "0.1"]
        p = testlib.slipsweep_popen(*args, "--resume" if resume else "--force")
        self.wait_until_open(p, out + ".partial")  # handlers are in place before the file opens
        time.sleep(delay)
        p.send_signal(sig)
        _, err = p.communicate(timeout=600)
        return p.returncode, err

    @staticmethod
    def wait_until_open(p, path, timeout=60.0):
        """Wait until process p holds `path` open (Linux /proc), or has ended: a signal sent
        earlier would reach a process still loading its libraries, before slipsweep's
        handlers exist, and measure nothing of the sweep."""
        target = os.path.realpath(path)
        deadline = time.monotonic() + timeout
        while p.poll() is None and time.monotonic() < deadline:
            try:
                fds = os.listdir(f"/proc/{p.pid}/fd")
                if any(os.path.realpath(f"/proc/{p.pid}/fd/{fd}") == target for fd in fds):
                    return
            except OSError:
                pass
            time.sleep(0.002)

    def check_partial_readable_as_missing(self, partial):
        """Undone chunks read as the fill value (missing), never as outcome 0."""
        with h5py.File(partial, "r") as f:
            outcome = f["outcome"][()]
            self.assertEqual(int(f["outcome"].attrs["_FillValue"]), 255)
            missing = outcome == 255
            # Every computed cell equals the reference; the rest is missing.
            same = outcome == self.expected["outcome"]
            self.assertTrue(np.all(same | missing))
            done = f["progress/done"][()]
            self.assertLess(int(done.sum()), done.size)

    def assert_whole_file_outcomes_printed(self, stdout, out):
        """After a resume the report gives the outcomes of the whole file, which must be the
        counts of its stored outcome field (not only this session's cells)."""
        with h5py.File(out, "r") as f:
            outcome = f["outcome"][()].ravel()
            names = f["outcome"].attrs["flag_meanings"]
            names = (names.decode() if isinstance(names, bytes) else names).split()
        lines = stdout.splitlines()
        head = [i for i, l in enumerate(lines) if l.startswith(f"outcomes of all {outcome.size} cells")]
        self.assertEqual(len(head), 1, stdout)
        printed = dict(l.strip().split(": ") for l in lines[head[0] + 1:head[0] + 1 + len(names)])
        self.assertEqual({n: int(v) for n, v in printed.items()},
                         {n: int((outcome == k).sum()) for k, n in enumerate(names)})

    def test_sigint_and_sigterm_then_resume(self):
        rng = random.Random(20261214)
        for trial, sig in enumerate([signal.SIGINT, signal.SIGINT, signal.SIGTERM]):
            out = os.path.join(self.dir, f"int{trial}.h5")
            rc, err = self.interrupt(out, sig, rng.uniform(0.1, 0.7) * self.seconds, resume=False)
            if rc == 0:  # finished before the signal landed: nothing to resume
                self.assert_same_as_reference(out)
                continue
            self.assertEqual(rc, 128 + sig, err)
            self.assertIn("--resume", err)
            self.assertFalse(os.path.exists(out))
            self.check_partial_readable_as_missing(out + ".partial")
            st = run("status", out + ".partial")
            self.assertEqual(st.returncode, 0, st.stderr)
            self.assertIn("incomplete", st.stdout)
            # Interrupt the resumed run once more, then finish it.
            rc2, err2 = self.interrupt(out, signal.SIGINT, rng.uniform(0.05, 0.3) * self.seconds, resume=True)
            self.assertIn(rc2, (0, 130), err2)
            if rc2 == 130:
                r = run("run", self.sweep, "-o", out, "--quiet", "--resume")
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assert_whole_file_outcomes_printed(r.stdout, out)
            self.assert_same_as_reference(out)

    def test_sigkill_then_resume_or_refuse(self):
        rng = random.Random(7)
        resumed = 0
        for trial in range(4):
            out = os.path.join(self.dir, f"kill{trial}.h5")
            rc, _ = self.interrupt(out, signal.SIGKILL, rng.uniform(0.1, 0.8) * self.seconds, resume=False)
            if rc == 0:
                self.assert_same_as_reference(out)
                continue
            self.assertEqual(rc, -signal.SIGKILL)
            if os.path.exists(out) and not os.path.exists(out + ".partial"):
                # Killed after the result was published (while reporting or exiting): complete.
                self.assert_same_as_reference(out)
                continue
            r = run("run", self.sweep, "-o", out, "--quiet", "--resume")
            if r.returncode == 0:
                self.assert_same_as_reference(out)
                resumed += 1
            else:  # refused: one clear line, never a crash or a wrong file
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
                self.assertIn("damaged", r.stderr)
                self.assertFalse(os.path.exists(out))
        print(f"\nSIGKILL trials resumed: {resumed} of 4", file=sys.stderr)

    def test_plot_of_interrupted_sweep(self):
        """plot_basin.py OUT.h5 of an interrupted sweep plots OUT.h5.partial, with a note;
        its cell counts are those of the partial file."""
        if importlib.util.find_spec("matplotlib") is None:
            self.skipTest("matplotlib missing: analysis/plot_basin.py cannot run")
        out = os.path.join(self.dir, "plotted.h5")
        rc, err = self.interrupt(out, signal.SIGINT, 0.4 * self.seconds, resume=False)
        self.assertEqual(rc, 130, err)
        js = os.path.join(self.dir, "plotted.json")
        r = testlib.run([testlib.PYTHON, os.path.join(testlib.ANALYSIS, "plot_basin.py"), out,
                         "-o", os.path.join(self.dir, "plotted.png"), "--stats-json", js])
        self.assertEqual(r.returncode, 0, testlib.describe(r))
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
        self.assertIn(out + ".partial", r.stderr)
        with open(js) as f:
            counts = json.load(f)["counts"]
        with h5py.File(out + ".partial", "r") as f:
            d = f["outcome"]
            outcome = d[()]
            meanings = d.attrs["flag_meanings"]
            meanings = (meanings.decode() if isinstance(meanings, bytes) else meanings).split()
            values = [int(v) for v in d.attrs["flag_values"]]
            fill = int(d.attrs["_FillValue"])
        expected = {m: int(np.sum(outcome == v)) for m, v in zip(meanings, values)}
        expected["not computed"] = int(np.sum(outcome == fill))
        self.assertGreater(expected["not computed"], 0)
        self.assertLess(expected["not computed"], outcome.size)
        self.assertEqual(counts, expected)

    def test_changed_sweep_truncated_file_and_nothing_to_resume(self):
        out = os.path.join(self.dir, "changed.h5")
        rc, err = self.interrupt(out, signal.SIGINT, 0.3 * self.seconds, resume=False)
        self.assertEqual(rc, 130, err)
        changed = dict(SWEEP, model=dict(SWEEP["model"], energy=1900))
        other = os.path.join(self.dir, "changed.json")
        with open(other, "w") as f:
            json.dump(changed, f)
        r = run("run", other, "-o", out, "--resume")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("model.energy", r.stderr)
        self.assertIn("1900", r.stderr)
        # Truncate a copy of the partial file to half its bytes.
        cut = os.path.join(self.dir, "cut.h5")
        with open(out + ".partial", "rb") as f:
            data = f.read()
        with open(cut + ".partial", "wb") as f:
            f.write(data[: len(data) // 2])
        r = run("run", self.sweep, "-o", cut, "--resume")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
        r = run("run", self.sweep, "-o", os.path.join(self.dir, "none.h5"), "--resume")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("nothing to resume", r.stderr)
        # A plain run next to an interrupted one asks for --resume or --force.
        r = run("run", self.sweep, "-o", out, "--quiet")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("--resume", r.stderr)


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY")
