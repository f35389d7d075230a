#!/usr/bin/env python3
"""What slipsweep promises about the files it writes (docs/safety.md), tried as a hostile user
would: links planted at every name a command writes, a second command on a running command's
output, two commands started at the same instant, outputs that are inputs, and numeric options
out of bounds. Real processes throughout. Usage: test_safety.py SLIPSWEEP_BINARY"""
import filecmp
import json
import os
import signal
import subprocess
import threading
import time

import testlib

PRECIOUS = "precious data of the user\n"


def small_doc(name="small", n=6, **extra):
    doc = {"name": name,
           "model": {"m": 80, "l0": 1.0, "g": 9.81, "energy": 1860, "apex_height": 1.0},
           "axes": [{"param": "k", "linspace": [8000, 40000, n]},
                    {"param": "gamma_td_deg", "linspace": [14, 32, n]}],
           "classify": {"max_strides": 30}}
    doc.update(extra)
    return doc


def slow_doc():
    """Two chunks that end at once (no start) and a third whose cells take minutes (dt 1e-8)."""
    return {"name": "slow", "model": {"m": 80, "l0": 1.0, "g": 9.81, "k": 20000, "apex_height": 1.0},
            "axes": [{"param": "energy", "values": [100, 200, 1860]},
                     {"param": "gamma_td_deg", "linspace": [20, 24, 64]}],
            "integrator": {"dt": 1e-8, "stance_timeout_periods": 1000}}


# One row of the Seyfarth plane (a flip and a fold): a quick `boundaries` run.
ROW_DOC = {"name": "row", "model": {"m": 80, "l0": 1.0, "g": 9.81, "k": 20000, "speed": 5, "apex_height": 1.0},
           "axes": [{"param": "gamma_td_deg", "linspace": [20, 25, 6]}]}


class Safety(testlib.TempDirCase):
    def setUp(self):
        self.work = self.path(f"{self._testMethodName}")
        os.makedirs(self.work, exist_ok=True)

    def write(self, name, doc):
        p = os.path.join(self.work, name)
        with open(p, "w") as f:
            f.write(doc if isinstance(doc, str) else json.dumps(doc))
        return p

    def precious(self, name="precious.txt"):
        p = os.path.join(self.work, name)
        with open(p, "w") as f:
            f.write(PRECIOUS)
        return p

    def assert_precious(self, p):
        with open(p) as f:
            self.assertEqual(f.read(), PRECIOUS, f"{p} was written through a link")

    def reference(self, sweep, out, *extra):
        self.assert_ok(testlib.slipsweep("run", sweep, "-o", out, "--quiet", *extra))
        return out

    # --- 1. links planted beside the output ---------------------------------------------------

    def test_links_at_every_name_a_command_writes(self):
        sweep = self.write("s.json", small_doc())
        row = self.write("row.json", ROW_DOC)
        ref = self.reference(sweep, os.path.join(self.work, "ref.h5"))
        at = "k=20000,gamma_td_deg=22"
        # (command and arguments for output OUT, whether it replaces an existing OUT)
        commands = [
            (lambda out: ["run", sweep, "-o", out, "--quiet"], "--force"),
            (lambda out: ["fixedpoints", sweep, "-o", out, "--quiet"], "--force"),
            (lambda out: ["trace", sweep, "--at", at, "-o", out], "--force"),
            (lambda out: ["trace", sweep, "--at", at, "-o", out.replace(".h5", ".csv")], "--force"),
            (lambda out: ["returnmap", sweep, "--at", at, "-o", out, "--samples", 20], "--force"),
            (lambda out: ["boundaries", row, "-o", out, "--quiet"], "--force"),
            (lambda out: ["boundaries", row, "-o", out.replace(".h5", ".csv"), "--quiet"], "--force"),
        ]
        for i, (cmd, force) in enumerate(commands):
            for suffix in (".tmp", ".partial", ".lock"):
                for kind in ("symlink", "hardlink"):
                    for forced in ((), (force,)):
                        with self.subTest(cmd=cmd("OUT")[0], suffix=suffix, kind=kind, forced=forced):
                            out = os.path.join(self.work, f"c{i}{suffix}{kind}{len(forced)}.h5")
                            argv = cmd(out)
                            target = argv[argv.index("-o") + 1]
                            victim = self.precious(f"v{i}{suffix}{kind}{len(forced)}.txt")
                            (os.symlink if kind == "symlink" else os.link)(victim, target + suffix)
                            r = testlib.slipsweep(*argv, *forced, timeout=120)
                            self.assert_precious(victim)
                            if r.returncode == 0:
                                self.assertTrue(os.path.isfile(target) and not os.path.islink(target))
                                for s in (".tmp", ".partial", ".lock"):
                                    if s != suffix:
                                        self.assertFalse(os.path.lexists(target + s), target + s)
                            else:
                                self.assert_one_line_error(r, 2)
                                self.assertFalse(os.path.lexists(target), "a refused command wrote OUT")
                            if suffix == ".lock":  # never taken over, never removed
                                self.assertEqual(r.returncode, 2, testlib.describe(r))
                                self.assertTrue(os.path.lexists(target + suffix))
        # A link at OUT itself: --force replaces the link by the file (rename), never writes
        # through it; without --force it is an existing output.
        victim = self.precious("at_out.txt")
        out = os.path.join(self.work, "link_out.h5")
        os.symlink(victim, out)
        self.assert_input_error(testlib.slipsweep("run", sweep, "-o", out, "--quiet"), "exists")
        self.assert_ok(testlib.slipsweep("run", sweep, "-o", out, "--quiet", "--force"))
        self.assert_precious(victim)
        self.assertFalse(os.path.islink(out))
        self.assertTrue(filecmp.cmp(out, ref, shallow=False))

    def test_links_planted_for_merge(self):
        sweep = self.write("s.json", small_doc(n=40))
        ref = self.reference(sweep, os.path.join(self.work, "ref.h5"))
        out = os.path.join(self.work, "m.h5")
        for i in range(2):
            self.assert_ok(testlib.slipsweep("run", sweep, "--shard", f"{i}/2", "-o", out, "--quiet"))
        for suffix in (".tmp", ".lock"):
            victim = self.precious(f"merge{suffix}.txt")
            os.symlink(victim, out + suffix)
            r = testlib.slipsweep("merge", "--sweep", sweep, "--shards", 2, "-o", out, "--force")
            self.assert_precious(victim)
            if suffix == ".lock":
                self.assert_input_error(r, out + ".lock", "link")
                os.remove(out + ".lock")
            else:
                self.assert_ok(r)
                self.assertTrue(filecmp.cmp(out, ref, shallow=False))
                self.assertFalse(os.path.lexists(out + ".tmp"))

    # --- 2. a second command never touches a running command's file ---------------------------

    def test_second_command_leaves_a_running_command_alone(self):
        sweep = self.write("slow.json", slow_doc())
        out = os.path.join(self.work, "slow.h5")
        p = testlib.slipsweep_popen("run", sweep, "-o", out, "--quiet", "--threads", 1,
                                    "--checkpoint-seconds", "0.05")
        try:
            import test_resume
            test_resume.Resume.wait_until_open(p, out + ".partial")
            time.sleep(0.5)
            before = os.stat(out + ".partial").st_ino
            for extra in (["--force"], ["--resume"], []):
                r = testlib.slipsweep("run", sweep, "-o", out, "--quiet", *extra, timeout=60)
                self.assert_input_error(r, "another slipsweep is writing", out, f"pid {p.pid}")
            r = testlib.slipsweep("fixedpoints", sweep, "-o", out, "--force", "--quiet", timeout=60)
            self.assert_input_error(r, "another slipsweep is writing")
            r = testlib.slipsweep("trace", sweep, "--at", "energy=1860,gamma_td_deg=22", "-o", out, "--force",
                                  timeout=60)
            self.assert_input_error(r, "another slipsweep is writing")
            self.assertEqual(os.stat(out + ".partial").st_ino, before, "the running command's file was replaced")
            self.assertIsNone(p.poll(), "the running command died")
            # `status` only reads: it works while the run writes.
            self.assert_ok(testlib.slipsweep("status", out, timeout=60))
        finally:
            p.send_signal(signal.SIGINT)
            p.send_signal(signal.SIGINT)
            p.communicate(timeout=60)
        self.assertEqual(p.returncode, 130)
        self.assertTrue(os.path.isfile(out + ".partial"), "nothing left to resume")
        st = testlib.slipsweep("status", out)
        self.assert_ok(st)
        self.assertIn("incomplete", st.stdout)
        # Stopped at once (second signal), its lock file stays behind, held by nobody: the next
        # command takes it over and resumes.
        self.assertTrue(os.path.isfile(out + ".lock"))
        q = testlib.slipsweep_popen("run", sweep, "-o", out, "--quiet", "--threads", 1, "--resume")
        try:
            import test_resume
            test_resume.Resume.wait_until_open(q, out + ".partial")
            self.assertIsNone(q.poll(), q.stderr.read() if q.poll() is not None else "")
            with open(out + ".lock") as f:
                self.assertEqual(f.read(), f"slipsweep pid {q.pid}\n")
        finally:
            q.kill()
            q.communicate(timeout=60)

    # --- 3. two commands at the same instant ----------------------------------------------------

    def race(self, argv, tries):
        """Start two copies of `argv` released at the same instant, `tries` times; yields the
        pair of CompletedProcess of each try."""
        for _ in range(tries):
            barrier = threading.Barrier(2)
            out = [None, None]

            def one(i):
                barrier.wait()
                out[i] = testlib.slipsweep(*argv, timeout=120)
            threads = [threading.Thread(target=one, args=(i,)) for i in range(2)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            yield out

    def test_two_runs_at_once_leave_one_correct_file(self):
        sweep = self.write("s.json", small_doc(n=40))
        ref = self.reference(sweep, os.path.join(self.work, "ref.h5"))
        out = os.path.join(self.work, "race.h5")
        for pair in self.race(["run", sweep, "-o", out, "--quiet"], tries=8):
            codes = sorted(r.returncode for r in pair)
            self.assertEqual(codes, [0, 2], [testlib.describe(r) for r in pair])
            loser = [r for r in pair if r.returncode == 2][0]
            self.assert_one_line_error(loser, 2)
            self.assertTrue("another slipsweep is writing" in loser.stderr or "exists" in loser.stderr,
                            loser.stderr)
            self.assertTrue(filecmp.cmp(out, ref, shallow=False))
            os.remove(out)
            self.assertEqual(sorted(f for f in os.listdir(self.work) if f.startswith("race")), [])

    def test_two_merges_at_once_leave_one_correct_file(self):
        sweep = self.write("s.json", small_doc(n=40))
        ref = self.reference(sweep, os.path.join(self.work, "ref.h5"))
        out = os.path.join(self.work, "mg.h5")
        for i in range(3):
            self.assert_ok(testlib.slipsweep("run", sweep, "--shard", f"{i}/3", "-o", out, "--quiet"))
        for pair in self.race(["merge", "--sweep", sweep, "--shards", 3, "-o", out, "--force"], tries=8):
            for r in pair:
                if r.returncode:
                    self.assert_input_error(r, "another slipsweep is writing")
            self.assertIn(0, [r.returncode for r in pair])
            self.assertTrue(filecmp.cmp(out, ref, shallow=False), "the merged file is damaged")
            self.assertFalse(os.path.lexists(out + ".tmp"))
            self.assertFalse(os.path.lexists(out + ".lock"))

    # --- 5. an output that is an input ----------------------------------------------------------

    def test_output_equal_to_an_input_is_refused(self):
        sweep = self.write("s.json", small_doc(n=40))
        with open(sweep) as f:
            original = f.read()
        sub = os.path.join(self.work, "sub")
        os.makedirs(sub, exist_ok=True)
        alias = os.path.join(self.work, "alias.json")
        os.link(sweep, alias)
        names = [sweep, os.path.join(self.work, ".", "s.json"), os.path.join(sub, "..", "s.json"), alias]
        at = "k=20000,gamma_td_deg=22"
        for name in names:
            for argv in (["run", sweep, "-o", name], ["run", sweep, "-o", name, "--force"],
                         ["fixedpoints", sweep, "-o", name, "--force"],
                         ["trace", sweep, "--at", at, "-o", name, "--force"],
                         ["returnmap", sweep, "--at", at, "-o", name, "--force"],
                         ["boundaries", sweep, "-o", name, "--force"]):
                with self.subTest(argv=argv):
                    extra = ["--quiet"] if argv[0] in ("run", "fixedpoints") else []
                    r = testlib.slipsweep(*argv, *extra, timeout=120)
                    self.assert_exit(r, 2)
                    with open(sweep) as f:
                        self.assertEqual(f.read(), original)
        # Relative names from another directory: the same file.
        r = testlib.slipsweep("run", "s.json", "-o", "./sub/../s.json", "--force", "--quiet", cwd=self.work)
        self.assert_input_error(r, "is the input file")
        # merge: the merged file may not be one of the shards.
        out = os.path.join(self.work, "m.h5")
        for i in range(2):
            self.assert_ok(testlib.slipsweep("run", sweep, "--shard", f"{i}/2", "-o", out, "--quiet"))
        shard0 = os.path.join(self.work, "m.shard-0-of-2.h5")
        shard1 = os.path.join(self.work, "m.shard-1-of-2.h5")
        with open(shard0, "rb") as f:
            shard_bytes = f.read()
        r = testlib.slipsweep("merge", shard0, shard0, shard1, "--force")
        self.assert_input_error(r, "is the input file")
        with open(shard0, "rb") as f:
            self.assertEqual(f.read(), shard_bytes)
        r = testlib.slipsweep("merge", "--sweep", sweep, "--shards", 2, "-o", sweep, "--force")
        self.assert_input_error(r, "is the input file")
        with open(sweep) as f:
            self.assertEqual(f.read(), original)

    # --- 6. trace and returnmap replace only with --force --------------------------------------

    def test_trace_and_returnmap_ask_before_replacing(self):
        sweep = self.write("s.json", small_doc())
        at = "k=20000,gamma_td_deg=22"
        for argv in (["trace", sweep, "--at", at], ["trace", sweep, "--at", at, "--apexes"],
                     ["returnmap", sweep, "--at", at, "--samples", 20],
                     ["boundaries", self.write("row.json", ROW_DOC), "--quiet"]):
            for ext in (".h5", ".csv"):
                out = self.precious(f"{argv[0]}{len(argv)}{ext}")
                self.assert_input_error(testlib.slipsweep(*argv, "-o", out), out, "exists", "--force")
                self.assert_precious(out)
                self.assert_ok(testlib.slipsweep(*argv, "-o", out, "--force"))
                with open(out, "rb") as f:
                    self.assertNotEqual(f.read(), PRECIOUS.encode())

    # --- 4, 12, 15. numeric options -----------------------------------------------------------

    def test_numeric_options_are_bounded(self):
        sweep = self.write("s.json", small_doc())
        out = os.path.join(self.work, "o.h5")
        at = "k=20000,gamma_td_deg=22"
        cases = [
            (["run", sweep, "-o", out], "--checkpoint-seconds", ["nan", "inf", "-inf", "0", "-1", "1e400", "abc", ""]),
            (["fixedpoints", sweep, "-o", out], "--checkpoint-seconds", ["nan", "-5", "1e99"]),
            (["run", sweep, "-o", out], "--grace-seconds", ["nan", "-1", "1.5", "1e12", "4294967297"]),
            (["run", sweep, "-o", out], "--threads", ["0", "-1", "nan", "2.5", "1000000", "18446744073709551617"]),
            (["validate", sweep], "--threads", ["0", "1e9"]),
            (["merge", "--sweep", sweep, "-o", out], "--shards", ["0", "-1", "nan", "1e30", "18446744073709551615"]),
            (["returnmap", sweep, "--at", at, "-o", out], "--samples",
             ["-1", "0", "1", "1000000000", "18446744073709551615", "nan", "2.5"]),
            (["trace", sweep, "--at", at, "-o", out], "--flight-dt", ["nan", "-1", "0", "inf"]),
            (["trace", sweep, "--at", at, "-o", out], "--strides", ["-1", "nan", "1e20", "0.5"]),
        ]
        for argv, option, values in cases:
            for v in values:
                with self.subTest(option=option, value=v, command=argv[0]):
                    t0 = time.monotonic()
                    r = testlib.slipsweep(*argv, option, v, timeout=30)
                    line = self.assert_input_error(r, option)
                    self.assertLess(len(line), 160, line)  # no 300-digit range
                    self.assertLess(time.monotonic() - t0, 10)
                    self.assertFalse(os.path.lexists(out))
        # Threads the system cannot start (an address-space limit below 128 thread stacks): one
        # line of slipsweep's, exit 1, not libgomp's message.
        import resource

        def limit():
            resource.setrlimit(resource.RLIMIT_AS, (400 << 20, 400 << 20))
        n = min(128, 64 * (os.cpu_count() or 1))
        r = testlib.slipsweep("run", sweep, "-o", out, "--quiet", "--threads", n, timeout=60, preexec_fn=limit)
        line = self.assert_one_line_error(r, 1, f"cannot start {n} threads", "--threads")
        self.assertNotIn("libgomp", r.stderr, line)
        # --shard of a run: the count is bounded too.
        r = testlib.slipsweep("run", sweep, "-o", out, "--shard", "0/18446744073709551615", timeout=30)
        self.assert_input_error(r, "--shard")


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY")
