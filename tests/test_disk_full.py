#!/usr/bin/env python3
"""A disk that fills up during a sweep: slipsweep stops at a checkpoint with a one-line
error and exit code 1, the finished chunks stay in OUT.partial, and --resume (after space is
freed) completes the file with the datasets of an uninterrupted run.

Needs a small tmpfs (mount, as root); exits 77 (reported as skipped by ctest) where it
cannot mount one. Usage: test_disk_full.py SLIPSWEEP_BINARY SWEEP.json"""
import os
import subprocess
import sys
import tempfile
import time

try:
    import h5py
except ImportError as e:
    print(f"SKIPPED: {e.name} missing (Debian: apt-get install python3-{e.name})")
    sys.exit(77)

FIELDS = ["outcome", "reason", "period", "strides", "apex_height", "apex_speed", "steps"]


def main(binary, sweep):
    with tempfile.TemporaryDirectory() as tmp:
        ref = os.path.join(tmp, "ref.h5")
        r = subprocess.run([binary, "run", sweep, "-o", ref, "--quiet"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        fs = os.path.join(tmp, "fs")
        os.mkdir(fs)
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", fs], capture_output=True).returncode:
            print("SKIPPED: cannot mount a tmpfs here (needs root)")
            return 77
        try:
            out = os.path.join(fs, "out.h5")
            with open(os.path.join(fs, "filler"), "wb") as f:
                f.write(os.urandom(30 << 20))  # leaves ~34 MiB: above the 16 MiB reserve
            p = subprocess.Popen([binary, "run", sweep, "-o", out, "--quiet", "--checkpoint-seconds", "0.02"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            time.sleep(0.5)
            with open(os.path.join(fs, "filler2"), "wb") as f:  # the disk fills up
                f.write(os.urandom(20 << 20))
            _, err = p.communicate(timeout=300)
            if p.returncode == 0:
                print("SKIPPED: the sweep finished before the disk filled; nothing was checked")
                return 77
            assert p.returncode == 1, (p.returncode, err)
            assert len(err.strip().splitlines()) == 1, err
            assert "nearly full" in err and "--resume" in err, err
            st = subprocess.run([binary, "status", out], capture_output=True, text=True)
            assert st.returncode == 0 and "incomplete" in st.stdout, st
            os.remove(os.path.join(fs, "filler2"))
            r = subprocess.run([binary, "run", sweep, "-o", out, "--quiet", "--resume"], capture_output=True,
                               text=True)
            assert r.returncode == 0, r.stderr
            with open(ref, "rb") as a, open(out, "rb") as b:
                assert a.read() == b.read(), "the resumed file differs from the uninterrupted run"
            print("disk full: stopped at a checkpoint; resumed to the uninterrupted result")
            return 0
        finally:
            subprocess.run(["umount", fs])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
