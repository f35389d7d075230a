#!/usr/bin/env python3
"""slipsweep run --verbose: after the run, the wall time of each phase; the top-level phases
add up to the total, and the total is the process's wall time measured from outside, less
what happens outside main (process creation and exit).

Usage: test_verbose.py SLIPSWEEP_BINARY SWEEP.json"""
import re
import time

import testlib

LINE = re.compile(r"^(  +)(\S.*?)\s+(-?[0-9]+\.[0-9]+) s$")
TOP = ["start-up before main (CPU time)", "start-up: sweep, output check, new file",
       "run-time estimate (progress ETA)", "set-up of the compute", "compute", "last checkpoint",
       "finish: last commit", "finish: canonical copy", "finish: fsync",
       "finish: close, rename, remove partial", "report and the rest"]
PARTS = ["tail: from the opening of the last unit", "chunk writes (one thread at a time)", "checkpoints"]


def phases(stdout):
    """{name: seconds} of the top-level lines and of the parts of compute."""
    head = stdout.index("phases (wall time")
    top, parts = {}, {}
    for line in stdout[head:].splitlines()[1:]:
        m = LINE.match(line)
        if m:
            (top if len(m.group(1)) == 2 else parts)[m.group(2)] = float(m.group(3))
    return top, parts


class Verbose(testlib.TempDirCase):
    def run_timed(self, *args):
        start = time.perf_counter()
        r = testlib.slipsweep("run", *args)
        wall = time.perf_counter() - start
        self.assert_ok(r)
        return r, wall

    def check(self, r, wall, copied):
        top, parts = phases(r.stdout)
        self.assertEqual(list(top), TOP + ["total"], r.stdout)
        self.assertEqual(list(parts), PARTS, r.stdout)
        total = top.pop("total")
        # Every phase is a non-negative time (the last one is a difference: rounding only).
        for name, s in top.items():
            self.assertGreaterEqual(s, -1e-3, name)
        for name, s in parts.items():
            self.assertGreaterEqual(s, 0.0, name)
            self.assertLessEqual(s, top["compute"] + 1e-4, name)
        # The lines add up to the total (each is rounded to 0.1 ms) ...
        self.assertAlmostEqual(sum(top.values()), total, delta=1e-3)
        # ... and the total is the wall time seen from outside, less process creation and exit.
        self.assertLessEqual(total, wall + 1e-3)
        self.assertGreaterEqual(total, wall - max(0.1 * wall, 0.05), (total, wall))
        # The compute is most of a run of this size; the report's time is set-up + compute + last checkpoint.
        m = re.search(r"cells computed in ([0-9.e+-]+) s", r.stdout)
        self.assertIsNotNone(m, r.stdout)
        self.assertAlmostEqual(float(m.group(1)), top["set-up of the compute"] + top["compute"] +
                               top["last checkpoint"], delta=1e-3)
        self.assertGreater(top["compute"], 0.3 * total)
        if not copied:
            self.assertEqual(top["finish: canonical copy"], 0.0)

    def test_run(self):
        out = self.path("run.h5")
        r, wall = self.run_timed(testlib.ARGS["SWEEP"], "-o", out, "--quiet", "--verbose", "--threads", "2")
        self.check(r, wall, copied=True)
        # Without the progress line the estimate is not made.
        self.assertEqual(phases(r.stdout)[0]["run-time estimate (progress ETA)"], 0.0)

    def test_shard_is_not_copied(self):
        out = self.path("shard.h5")
        r, wall = self.run_timed(testlib.ARGS["SWEEP"], "-o", out, "--quiet", "--verbose", "--shard", "1/3")
        self.check(r, wall, copied=False)

    def test_quiet_without_verbose_prints_no_phases(self):
        r, _ = self.run_timed(testlib.ARGS["SWEEP"], "-o", self.path("plain.h5"), "--quiet")
        self.assertNotIn("phases", r.stdout)


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY", "SWEEP")
