#!/usr/bin/env python3
"""`slipsweep run --shard` and `slipsweep merge` end to end: the merged file equals a single
run byte for byte (also after one shard was stopped by SIGTERM and resumed), and every bad
command line or unfit set of shards is one line on stderr with exit code 2 and no output.

Usage: test_shard_cli.py SLIPSWEEP_BINARY"""
import filecmp
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import testlib  # tests/testlib.py: the interpreter with the packages, or skip (77)

h5py = testlib.require("h5py")

BIN = None
SWEEP = {
    "name": "shard_cli",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "energy": 1860, "apex_height": 1.0},
    "axes": [{"param": "k", "linspace": [5000, 50000, 42]},
             {"param": "gamma_td_deg", "linspace": [10, 40, 32]}],   # 1344 cells: 21 chunks of 2 x 32
    "classify": {"max_strides": 30},
    "output": "results/shard_cli.h5",
}
UNITS = 21


def run(*args, env=None, cwd=None, timeout=300):
    e = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
    e.update(env or {})
    return subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=e, cwd=cwd)


class ShardCli(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        cls.sweep = os.path.join(cls.dir, "s.json")
        with open(cls.sweep, "w") as f:
            json.dump(SWEEP, f)
        cls.single = os.path.join(cls.dir, "single.h5")
        r = run("run", cls.sweep, "-o", cls.single, "--quiet")
        assert r.returncode == 0, r.stderr

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def out(self, name):
        d = os.path.join(self.dir, self.id().rsplit(".", 1)[-1])
        os.makedirs(d, exist_ok=True)
        return os.path.join(d, name)

    def assert_refused(self, r, *needles):
        lines = r.stderr.strip().splitlines()
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertEqual(len(lines), 1, r.stderr)
        for n in needles:
            self.assertIn(n, lines[0])
        return lines[0]

    def shards(self, out, n, threads=1):
        for i in range(n):
            r = run("run", self.sweep, "--shard", f"{i}/{n}", "-o", out, "--quiet", "--threads", threads)
            self.assertEqual(r.returncode, 0, r.stderr)
        return [f"{out[:-3]}.shard-{i}-of-{n}.h5" for i in range(n)]

    def test_bad_shard_text(self):
        out = self.out("q.h5")
        for text, needle in [("3/2", "'3/2'"), ("x", "'x'"), ("1/0", "'1/0'"), ("-1/2", "'-1/2'"), ("1/2/3", "'1/2/3'")]:
            with self.subTest(text=text):
                self.assert_refused(run("run", self.sweep, "--shard", text, "-o", out), "--shard", needle)
        self.assert_refused(run("run", self.sweep, "--shard", f"0/{UNITS + 1}", "-o", out),
                            f"only {UNITS} chunks")
        self.assertEqual(os.listdir(os.path.dirname(out)), [])

    def test_slurm_variables(self):
        out = self.out("q.h5")
        self.assert_refused(run("run", self.sweep, "--shard", "slurm", "-o", out),
                            "SLURM_ARRAY_TASK_ID is not set")
        self.assert_refused(run("run", self.sweep, "--shard", "slurm", "-o", out,
                                env={"SLURM_ARRAY_TASK_ID": "3", "SLURM_ARRAY_TASK_MIN": "1",
                                     "SLURM_ARRAY_TASK_MAX": "3", "SLURM_ARRAY_TASK_COUNT": "2"}),
                            "not one contiguous range")
        self.assertEqual(os.listdir(os.path.dirname(out)), [])
        # --array=4-6, task 5: shard 1 of 3.
        r = run("run", self.sweep, "--shard", "slurm", "-o", out, "--quiet",
                env={"SLURM_ARRAY_TASK_ID": "5", "SLURM_ARRAY_TASK_MIN": "4",
                     "SLURM_ARRAY_TASK_MAX": "6", "SLURM_ARRAY_TASK_COUNT": "3"})
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(os.listdir(os.path.dirname(out)), ["q.shard-1-of-3.h5"])

    def test_merge_equals_single_run(self):
        for n in (1, 4, 5):   # 21 chunks: 4 and 5 do not divide them
            with self.subTest(n=n):
                out = self.out(f"m{n}.h5")
                paths = self.shards(out, n, threads=2)
                r = run("status", paths[-1])
                per = len(range(n - 1, UNITS, n))
                self.assertIn(f"shard {n - 1}/{n}: {per} of its {per} chunks done", r.stdout)
                self.assertTrue(r.stdout.strip().endswith("complete"), r.stdout)
                r = run("merge", "--sweep", self.sweep, "--shards", n, "-o", out)
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertIn(f"merged {n} shards ({UNITS} chunks, 1344 cells", r.stdout)
                self.assertTrue(filecmp.cmp(out, self.single, shallow=False))
                by_list = self.out(f"l{n}.h5")
                r = run("merge", by_list, *reversed(paths))
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertTrue(filecmp.cmp(by_list, self.single, shallow=False))

    def test_sigterm_resume_merge(self):
        """One shard stopped by SIGTERM keeps its .partial; --resume finishes it; the merge
        equals the single run."""
        slow = dict(SWEEP, integrator={"dt": 1e-6})   # about 100x the steps: seconds per shard
        sweep = self.out("slow.json")
        with open(sweep, "w") as f:
            json.dump(slow, f)
        single = self.out("slow-single.h5")
        t0 = time.monotonic()
        r = run("run", sweep, "-o", single, "--quiet", "--threads", 2, timeout=900)
        t_single = time.monotonic() - t0
        self.assertEqual(r.returncode, 0, r.stderr)
        out = self.out("slow.h5")
        for i in (0, 2):
            r = run("run", sweep, "--shard", f"{i}/3", "-o", out, "--quiet", "--threads", 2, timeout=900)
            self.assertEqual(r.returncode, 0, r.stderr)
        shard1 = f"{out[:-3]}.shard-1-of-3.h5"
        p = subprocess.Popen([BIN, "run", sweep, "--shard", "1/3", "-o", out, "--quiet", "--threads", "2",
                              "--checkpoint-seconds", "0.1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
        # Once the shard holds its partial file open (its handlers are in place), a quarter of
        # its expected compute time: the signal lands while chunks remain to be started.
        deadline = time.monotonic() + 60
        while p.poll() is None and time.monotonic() < deadline and not os.path.exists(shard1 + ".partial"):
            time.sleep(0.002)
        time.sleep(max(0.02, t_single / 3 / 4))
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=600)
        self.assertEqual(p.returncode, 143, err)
        self.assertIn(f"resume with: slipsweep run {sweep} -o {out} --shard 1/3 --resume", err)
        self.assertTrue(os.path.exists(shard1 + ".partial"))
        self.assertFalse(os.path.exists(shard1))
        st = run("status", shard1)
        self.assertIn("shard 1/3:", st.stdout)
        self.assertIn("incomplete", st.stdout)
        # The merge refuses, naming the chunks missing and the resume command.
        r = run("merge", "--sweep", sweep, "--shards", 3, "-o", out)
        line = self.assert_refused(r, "shard 1/3 is incomplete", "chunks missing",
                                   f"slipsweep run {sweep} --shard 1/3 -o {out} --resume")
        self.assertFalse(os.path.exists(out))
        r = run("run", sweep, "--shard", "1/3", "-o", out, "--quiet", "--resume", "--threads", 2, timeout=900)
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run("merge", "--sweep", sweep, "--shards", 3, "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(filecmp.cmp(out, single, shallow=False), line)

    def test_merge_refusals(self):
        out = self.out("r.h5")
        paths = self.shards(out, 3)
        # Missing shard.
        os.rename(paths[1], paths[1] + ".away")
        self.assert_refused(run("merge", "--sweep", self.sweep, "--shards", 3, "-o", out),
                            "shard 1 of 3 is missing", f"--shard 1/3 -o {out}")
        self.assert_refused(run("merge", out, paths[0], paths[2]), "shard 1 of 3 is missing")
        os.rename(paths[1] + ".away", paths[1])
        # Duplicate, wrong count.
        self.assert_refused(run("merge", out, paths[0], paths[1], paths[1]), "are both shard 1/3")
        other = self.out("o.h5")
        four = self.shards(other, 4)
        self.assert_refused(run("merge", out, paths[0], paths[1], four[2]), "different shard counts")
        # Another sweep (k range changed).
        doc = json.loads(json.dumps(SWEEP))
        doc["axes"][0]["linspace"][1] = 60000
        s2 = self.out("s2.json")
        with open(s2, "w") as f:
            json.dump(doc, f)
        self.assert_refused(run("merge", "--sweep", s2, "--shards", 3, "-o", out),
                            "written for a different sweep", "60000")
        # Bad command lines.
        self.assert_refused(run("merge"), "expected OUT.h5 SHARD")
        self.assert_refused(run("merge", out), "expected OUT.h5 SHARD")
        self.assert_refused(run("merge", "--sweep", self.sweep, "-o", out), "--shards N is required")
        self.assert_refused(run("merge", out, paths[0], "--shards", 3), "go with --sweep")
        self.assert_refused(run("merge", "--sweep", self.sweep, "--shards", 0, "-o", out), "--shards")
        self.assertFalse(os.path.exists(out))
        self.assertFalse(os.path.exists(out + ".tmp"))
        # Existing output: refused without --force, replaced with it.
        with open(out, "w") as f:
            f.write("old")
        self.assert_refused(run("merge", out, *paths), "exists; use --force")
        with open(out) as f:
            self.assertEqual(f.read(), "old")
        r = run("merge", out, *paths, "--force")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(filecmp.cmp(out, self.single, shallow=False))
        # A damaged chunk: one value of chunk 1 (shard 1 of 2) rewritten behind the file's back.
        out2 = self.out("d.h5")
        bad = self.shards(out2, 2)
        with h5py.File(bad[1], "r+") as f:
            f["apex_height"][2, 0] = 123.0
        self.assert_refused(run("merge", "--sweep", self.sweep, "--shards", 2, "-o", out2),
                            f"{bad[1]}: chunk 1 does not match its checksum", "--shard 1/2", "--force")
        self.assertFalse(os.path.exists(out2))
        self.assertFalse(os.path.exists(out2 + ".tmp"))

if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: test_shard_cli.py SLIPSWEEP_BINARY")
    BIN = os.path.abspath(sys.argv.pop(1))
    unittest.main(verbosity=2)
