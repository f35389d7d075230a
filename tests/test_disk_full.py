#!/usr/bin/env python3
"""A disk that fills up during a sweep: slipsweep stops at a checkpoint with a one-line
error and exit code 1, the finished chunks stay in OUT.partial, and --resume (after space is
freed) completes the file with the datasets of an uninterrupted run.

Needs a small tmpfs (mount, as root); exits 77 (reported as skipped by ctest) where it
cannot mount one. Usage: test_disk_full.py SLIPSWEEP_BINARY SWEEP.json"""
import os
import test_resume

import testlib

h5py = testlib.require("h5py")


def field_names(f):
    return [n for n, d in f.items()
            if isinstance(d, h5py.Dataset) and d.ndim > 0 and len(d.dims[0]) > 0]


class DiskFull(testlib.TempDirCase):
    def test_fills_up_then_resumes(self):
        sweep = testlib.ARGS["SWEEP"]
        ref = self.path("ref.h5")
        self.assert_ok(testlib.slipsweep("run", sweep, "-o", ref, "--quiet"))
        with self.small_disk() as fs:
            out = os.path.join(fs, "out.h5")
            p = testlib.slipsweep_popen("run", sweep, "-o", out, "--quiet",
                                        "--checkpoint-seconds", "0.02")
            test_resume.Resume.wait_until_open(p, out + ".partial")
            self.fill_disk(fs)
            _, err = p.communicate(timeout=300)
            if p.returncode == 0:
                self.skipTest("the sweep finished before the disk filled; nothing was checked")
            self.assertEqual(p.returncode, 1, err)
            self.assertEqual(len(err.strip().splitlines()), 1, err)
            self.assertIn("nearly full", err)
            self.assertIn("--resume", err)
            self.assertFalse(os.path.exists(out), "the final file exists after the failure")
            # the finished chunks are readable in OUT.partial: every stored cell as in the
            # uninterrupted run, the rest missing (fill value)
            with h5py.File(out + ".partial", "r") as fp, h5py.File(ref, "r") as fr:
                self.assertEqual(sorted(field_names(fp)), sorted(field_names(fr)))
                outcome, expected = fp["outcome"][()], fr["outcome"][()]
                fill = int(fp["outcome"].attrs["_FillValue"])
                stored = outcome != fill
                self.assertTrue(((outcome == expected) | ~stored).all())
                self.assertLess(int(stored.sum()), stored.size)
            st = testlib.slipsweep("status", out)
            self.assert_ok(st)
            self.assertIn("incomplete", st.stdout)
            self.free_disk(fs)
            self.assert_ok(testlib.slipsweep("run", sweep, "-o", out, "--quiet", "--resume"))
            with open(ref, "rb") as a, open(out, "rb") as b:
                self.assertTrue(a.read() == b.read(),
                                "the resumed file differs from the uninterrupted run")

    def test_a_disk_full_to_the_last_byte_gives_one_line(self):
        """No reserve left at all: the chunk writes of the worker threads fail (ENOSPC). The
        failure is slipsweep's one line with HDF5's reason in it, never HDF5's own error stack
        (a thread-safe HDF5 keeps its error printing per thread)."""
        sweep = testlib.ARGS["SWEEP"]
        with self.small_disk("fs_full") as fs:
            out = os.path.join(fs, "out.h5")
            p = testlib.slipsweep_popen("run", sweep, "-o", out, "--quiet", "--threads", 2,
                                        "--checkpoint-seconds", "0.02")
            test_resume.Resume.wait_until_open(p, out + ".partial")
            try:  # every byte of the disk
                with open(os.path.join(fs, "filler2"), "wb") as f:
                    while True:
                        f.write(b"\0" * (1 << 20))
            except OSError:
                pass
            _, err = p.communicate(timeout=300)
            if p.returncode == 0:
                self.skipTest("the sweep finished before the disk filled; nothing was checked")
            self.assertEqual(p.returncode, 1, err)
            self.assertNotIn("HDF5-DIAG", err)
            self.assertEqual(len(err.strip().splitlines()), 1, err)
            self.assertTrue("No space left on device" in err or "nearly full" in err, err)
            # A series file on the full disk: the same, and nothing left behind.
            r = testlib.slipsweep("trace", sweep, "--at", "k=20000,gamma_td_deg=22", "-o",
                                  os.path.join(fs, "t.h5"))
            self.assertEqual(r.returncode, 1, r.stderr)
            self.assertNotIn("HDF5-DIAG", r.stderr)
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
            self.assertEqual(sorted(f for f in os.listdir(fs) if f.startswith("t.h5")), [])


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY", "SWEEP")
