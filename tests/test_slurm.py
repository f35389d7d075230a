#!/usr/bin/env python3
"""The Slurm path end to end on a real single-node Slurm cluster (tests/slurm_cluster.py):
scripts/slurm/submit.sh runs a sweep as a job array of shards plus an afterok merge job, and the
merged file must equal a single-machine `slipsweep run` byte for byte, also after a task that
failed and after a task cancelled mid-run, each resubmitted with `submit.sh --only I`; and
`submit.sh --fixedpoints` does the same for the stability atlas (`slipsweep fixedpoints`).

Usage: test_slurm.py SLIPSWEEP [--sweep SWEEP.json] [--keep] [--auth auto|munge|none]
       test_slurm.py --selftest     (the cluster alone: a 4-task array of hostname)

Slurm must be installed (Debian 12: slurmctld slurmd slurm-client munge; scripts/setup.sh
installs them); without it the test fails, it is not skipped. The cluster keeps all its files in
a temporary directory and listens on free ports, but run one such test at a time (RUN_SERIAL):
the scheduler's timing is part of what it waits for.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SUBMIT = os.path.join(ROOT, "scripts", "slurm", "submit.sh")
STATUS = os.path.join(ROOT, "scripts", "slurm", "status.sh")
sys.path.insert(0, HERE)
from slurm_cluster import SlurmCluster, SlurmMissing  # noqa: E402

TIMINGS = []        # (phase, seconds)
FAILURES = []       # failed checks, then any unexpected error
CHECKS = 0          # checks made


def phase(name, t0):
    TIMINGS.append((name, time.monotonic() - t0))
    print(f"  [{TIMINGS[-1][1]:6.2f} s] {name}", flush=True)


def check(cond, what):
    global CHECKS
    CHECKS += 1
    if not cond:
        FAILURES.append(what)
        print(f"FAIL: {what}", flush=True)
    return cond


def same_bytes(a, b):
    try:
        with open(a, "rb") as fa, open(b, "rb") as fb:
            return fa.read() == fb.read()
    except OSError:
        return False


def selftest(cluster, workdir):
    """A 4-task array of hostname: every task runs, on this node, and completes with 0."""
    t0 = time.monotonic()
    out = os.path.join(workdir, "selftest")
    os.makedirs(out)
    job = cluster.sbatch("--array=0-3", f"--output={out}/hostname-%a.out", "--wrap", "hostname")
    cluster.wait([job], timeout=120)
    tasks = cluster.tasks(job)
    check(tasks == {i: ("COMPLETED", "0:0") for i in range(4)}, f"selftest tasks: {tasks}")
    for i in range(4):
        try:
            with open(f"{out}/hostname-{i}.out") as f:
                text = f.read().strip()
        except OSError as e:
            text = f"(no output: {e})"
        check(text == cluster.host, f"selftest task {i} printed {text!r}, not {cluster.host!r}")
    phase("selftest: 4-task array of hostname submitted, run and checked", t0)


def submit(cluster, *args):
    """scripts/slurm/submit.sh; returns (array job id, merge job id, stdout)."""
    r = cluster.run(SUBMIT, *args, check=False)
    if r.returncode != 0:
        raise AssertionError(f"submit.sh {' '.join(args)} exited with {r.returncode}: {r.stderr.strip()}")
    a = re.search(r"^array job: (\d+)", r.stdout, re.M)
    m = re.search(r"^merge job: (\d+)", r.stdout, re.M)
    if not (a and m):
        raise AssertionError(f"submit.sh printed no job ids: {r.stdout!r}")
    return a.group(1), m.group(1), r.stdout


def log_of(logs, pattern):
    names = sorted(n for n in os.listdir(logs) if re.fullmatch(pattern, n)) if os.path.isdir(logs) else []
    text = ""
    for n in names:
        with open(os.path.join(logs, n), errors="replace") as f:
            text += f.read()
    return text


def shard(out, i, n):
    return f"{out[:-3]}.shard-{i}-of-{n}.h5"


def has_shard_commands(binary):
    """The binary offers `run --shard` and `merge` (the commands the scripts call)."""
    run = subprocess.run([binary, "run", "--help"], capture_output=True, text=True)
    merge = subprocess.run([binary, "merge", "--help"], capture_output=True, text=True)
    return check("--shard" in run.stdout and merge.returncode == 0 and "--shards" in merge.stdout,
                 f"{binary} lacks the commands the Slurm scripts run: `slipsweep run SWEEP --shard I/N` "
                 f"and `slipsweep merge --sweep SWEEP --shards N -o OUT`")


def require_ok(cluster, what, jobid, logs):
    """All tasks of jobid COMPLETED with exit 0; otherwise the failure, with the task logs."""
    tasks = cluster.tasks(jobid)
    bad = {t: s for t, s in tasks.items() if s != ("COMPLETED", "0:0")}
    if bad:
        text = "".join(log_of(logs, rf"slipsweep-.*-{jobid}(_{t})?\.out") for t in bad) if logs else ""
        check(False, f"{what}: job {jobid} tasks {bad}; their logs:\n{text.strip()}")
    return not bad


def bad_arguments(cluster, workdir, binary, sweep_path):
    """submit.sh with a bad argument: exit 2, one line naming the bad value, nothing queued."""
    t0 = time.monotonic()
    bad_sweep = os.path.join(workdir, "bad.json")
    with open(bad_sweep, "w") as f:
        f.write('{"name": "bad", "model": {"m": -80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, '
                '"energy": 1860, "apex_height": 1}}')  # one error: m
    out = ["--output", os.path.join(workdir, "bad", "x.h5"), "--slipsweep", binary]
    cases = [([sweep_path, "--shards", "0", *out], "'0'"),
             ([sweep_path, "--shards", "4", "--only", "4", *out], "task 4"),
             ([sweep_path, "--shards", "4", "--cpus-per-task", "two", *out], "'two'"),
             ([sweep_path, "--shards", "4", "--nodes", "2", *out], "--nodes"),
             ([os.path.join(workdir, "nope.json"), "--shards", "4", *out], "nope.json"),
             ([bad_sweep, "--shards", "4", *out], "model.m"),
             ([sweep_path, "--shards", "4", "--slipsweep", os.path.join(workdir, "nobin")], "nobin")]
    for argv, needle in cases:
        r = cluster.run(SUBMIT, *argv, check=False)
        lines = r.stderr.strip().splitlines()
        check(r.returncode == 2 and len(lines) == 1 and needle in lines[0] and not r.stdout,
              f"submit.sh {' '.join(argv)}: exit {r.returncode}, stderr {r.stderr!r} (expected 2, one line with {needle!r})")
    queued = cluster.run("squeue", "-h", "-o", "%i").stdout.split()
    check(not queued and not os.path.exists(os.path.join(workdir, "bad")),
          f"submit.sh with bad arguments queued jobs {queued} or made directories")
    phase(f"submit.sh: {len(cases)} bad command lines refused with exit 2, nothing queued", t0)


def real_test(cluster, workdir, binary, sweep_path, shards=4):
    bad_arguments(cluster, workdir, binary, sweep_path)
    if not has_shard_commands(binary):
        return
    t0 = time.monotonic()
    single = os.path.join(workdir, "single.h5")
    r = subprocess.run([binary, "run", sweep_path, "-o", single, "--quiet"], capture_output=True, text=True)
    if not check(r.returncode == 0, f"single-machine run exited {r.returncode}: {r.stderr.strip()}"):
        return
    phase("single-machine run (the reference)", t0)

    # A: the whole array with 2 cores per task (= --threads 2), then the afterok merge.
    t0 = time.monotonic()
    out = os.path.join(workdir, "a", "quickstart.h5")
    array, merge, _ = submit(cluster, sweep_path, "--shards", shards, "--output", out,
                                "--slipsweep", binary, "--cpus-per-task", 2)
    cluster.wait([array, merge], timeout=300)
    logs = os.path.join(workdir, "a", "slurm-logs")
    tasks = cluster.tasks(array)
    check(sorted(tasks) == list(range(shards)), f"A: array tasks {sorted(tasks)}")
    if not (require_ok(cluster, "A: array", array, logs) and require_ok(cluster, "A: merge", merge, logs)):
        return
    for i in range(shards):
        check(os.path.isfile(shard(out, i, shards)), f"A: no shard file {shard(out, i, shards)}")
    check(log_of(logs, r"slipsweep-quickstart-\d+_\d+\.out").count(", 2 threads") == shards,
          "A: --cpus-per-task 2 did not give --threads 2 in every task log")
    check(same_bytes(out, single), "A: merged file differs from the single-machine run")
    r = cluster.run(SUBMIT, sweep_path, "--shards", shards, "--output", out, "--slipsweep", binary, check=False)
    check(r.returncode == 2 and "already exists" in r.stderr and not cluster.active([array, merge]) and
          not cluster.run("squeue", "-h", "-o", "%i").stdout.strip(),
          f"A: submit.sh over an existing result: exit {r.returncode}, {r.stderr.strip()!r}")
    phase(f"A: submit.sh --shards {shards} --cpus-per-task 2, array + merge, merged == single", t0)

    # A2: the array script submitted directly without N: `slipsweep run --shard slurm` takes I
    # and N from the variables Slurm sets; then `slipsweep merge OUT SHARD...` by hand.
    t0 = time.monotonic()
    out = os.path.join(workdir, "a2", "quickstart.h5")
    os.makedirs(os.path.dirname(out))
    array = cluster.sbatch(f"--array=0-{shards - 1}", f"--output={workdir}/a2/slipsweep-a2-%A_%a.out",
                           os.path.join(ROOT, "scripts", "slurm", "slipsweep-array.sbatch"),
                           binary, sweep_path, out)
    cluster.wait([array], timeout=300)
    if require_ok(cluster, "A2: array with --shard slurm", array, os.path.join(workdir, "a2")):
        files = [shard(out, i, shards) for i in range(shards)]
        check(all(map(os.path.isfile, files)), "A2: --shard slurm did not write the 4 shard files")
        r = subprocess.run([binary, "merge", out, *files], capture_output=True, text=True)
        check(r.returncode == 0 and same_bytes(out, single),
              f"A2: slipsweep merge OUT SHARD... (exit {r.returncode}, {r.stderr.strip()!r}) != single run")
    phase("A2: sbatch the array script without N (--shard slurm), merge by hand, merged == single", t0)

    # B: a real failure of one task: shard 2's output path is taken by a directory, so its
    # slipsweep fails; the afterok merge must not run (cancelled: --kill-on-invalid-dep).
    t0 = time.monotonic()
    out = os.path.join(workdir, "b", "quickstart.h5")
    os.makedirs(shard(out, 2, shards))
    array, merge, _ = submit(cluster, sweep_path, "--shards", shards, "--output", out, "--slipsweep", binary)
    cluster.wait([array, merge], timeout=300)
    tasks = cluster.tasks(array)
    check(tasks[2][0] == "FAILED" and tasks[2][1] != "0:0", f"B: task 2 did not fail: {tasks[2]}")
    check(all(tasks[i] == ("COMPLETED", "0:0") for i in (0, 1, 3)), f"B: other tasks {tasks}")
    mstate = cluster.tasks(merge)[None]
    check(mstate[0] == "CANCELLED", f"B: merge job after a failed task is {mstate}, not CANCELLED")
    check(not os.path.exists(out), "B: merged file exists although a shard failed")
    check(not os.path.exists(os.path.join(workdir, "b", "slurm-logs")) or
          not log_of(os.path.join(workdir, "b", "slurm-logs"), r"slipsweep-quickstart-merge-\d+\.out"),
          "B: the merge job wrote a log: it ran")
    # By hand: the merge script (as the merge job would run it) and slipsweep merge refuse.
    r = cluster.run("bash", os.path.join(ROOT, "scripts", "slurm", "slipsweep-merge.sbatch"),
                    binary, sweep_path, out, shards, check=False)
    check(r.returncode != 0 and f"shard(s) 2 of {shards} not complete" in r.stderr and not os.path.exists(out),
          f"B: merge script with shard 2 missing: exit {r.returncode}, {r.stderr.strip()!r}")
    r = subprocess.run([binary, "merge", "--sweep", sweep_path, "--shards", str(shards), "-o", out],
                       capture_output=True, text=True)
    check(r.returncode != 0 and not os.path.exists(out),
          f"B: slipsweep merge with shard 2 missing exited {r.returncode} ({r.stderr.strip()!r})")
    r = cluster.run(STATUS, sweep_path, "--shards", shards, "--output", out, "--slipsweep", binary, check=False)
    check(r.returncode == 1 and "--only 2" in r.stdout, f"B: status.sh: exit {r.returncode}, {r.stdout!r}")
    phase("B: task 2 fails -> merge cancelled, manual merges refuse, status.sh names it", t0)

    t0 = time.monotonic()
    os.rmdir(shard(out, 2, shards))
    array, merge, _ = submit(cluster, sweep_path, "--shards", shards, "--output", out,
                             "--slipsweep", binary, "--only", 2)
    cluster.wait([array, merge], timeout=300)
    check(cluster.tasks(array) == {2: ("COMPLETED", "0:0")}, f"B: resubmitted task {cluster.tasks(array)}")
    check(cluster.tasks(merge) == {None: ("COMPLETED", "0:0")}, f"B: second merge {cluster.tasks(merge)}")
    check(same_bytes(out, single), "B: merged file after the resubmission differs from the single run")
    phase("B: submit.sh --only 2, merge, merged == single", t0)

    # C: a task cancelled while it runs (as a time limit or preemption would): slipsweep gets
    # SIGTERM and keeps its .partial; the resubmitted task resumes it.
    t0 = time.monotonic()
    with open(sweep_path) as f:
        big = json.load(f)
    for ax in big["axes"]:   # 4x per linspace axis (16x the cells of quickstart) and 4x the
        if "linspace" in ax:  # RK4 steps (dt / 4): seconds per shard, time to cancel one mid-run
            ax["linspace"][2] *= 4
    big.setdefault("integrator", {})["dt"] = 2.5e-5
    big["output"] = "big.h5"
    big_path = os.path.join(workdir, "big.json")
    with open(big_path, "w") as f:
        json.dump(big, f)
    big_single = os.path.join(workdir, "big-single.h5")
    r = subprocess.run([binary, "run", big_path, "-o", big_single, "--quiet"], capture_output=True, text=True)
    if not check(r.returncode == 0, f"C: single run of the larger sweep exited {r.returncode}: {r.stderr}"):
        return
    phase("C: single-machine run of the larger sweep", t0)
    t0 = time.monotonic()
    out = os.path.join(workdir, "c", "big.h5")
    partial = shard(out, 1, shards) + ".partial"
    array, merge, _ = submit(cluster, big_path, "--shards", shards, "--output", out, "--slipsweep", binary)
    cluster.wait([f"{array}_1"], timeout=120, until=lambda: os.path.exists(partial))
    running = cluster.tasks(array).get(1, ("?",))[0]
    check(os.path.exists(partial) and running == "RUNNING",
          f"C: task 1 did not run long enough to be interrupted ({running}, partial {os.path.exists(partial)})")
    time.sleep(0.3)
    cluster.run("scancel", f"{array}_1")
    cluster.wait([array, merge], timeout=300)
    tasks = cluster.tasks(array)
    check(tasks[1][0] == "CANCELLED", f"C: task 1 after scancel: {tasks[1]}")
    check(os.path.exists(partial) and not os.path.exists(shard(out, 1, shards)),
          "C: the cancelled task left no .partial (or a complete shard)")
    check(cluster.tasks(merge)[None][0] == "CANCELLED", f"C: merge job {cluster.tasks(merge)}")
    check(not os.path.exists(out), "C: merged file exists although task 1 was cancelled")
    st = cluster.run(STATUS, big_path, "--shards", shards, "--output", out, "--slipsweep", binary, check=False)
    print("    status.sh after the cancel:\n      " + st.stdout.strip().replace("\n", "\n      "))
    phase("C: task 1 cancelled mid-run -> .partial kept, merge cancelled", t0)
    t0 = time.monotonic()
    array, merge, _ = submit(cluster, big_path, "--shards", shards, "--output", out,
                             "--slipsweep", binary, "--only", 1)
    cluster.wait([array, merge], timeout=300)
    check(cluster.tasks(array) == {1: ("COMPLETED", "0:0")}, f"C: resubmitted task {cluster.tasks(array)}")
    check("resuming" in log_of(os.path.join(workdir, "c", "slurm-logs"), rf"slipsweep-big-{array}_1\.out"),
          "C: the resubmitted task did not resume the .partial")
    check(cluster.tasks(merge) == {None: ("COMPLETED", "0:0")}, f"C: merge {cluster.tasks(merge)}")
    check(same_bytes(out, big_single), "C: merged file after the resume differs from the single run")
    phase("C: submit.sh --only 1 resumes the .partial, merge, merged == single", t0)
    atlas_test(cluster, workdir, binary)


# A small stability atlas (100 cells, 2 chunks of 64 and 36: about a second of compute).
ATLAS_SWEEP = {
    "name": "slurm_atlas",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "c": 0, "tau": 0, "energy": 1860, "apex_height": 1.0},
    "axes": [{"param": "k", "linspace": [12000, 28000, 10]}, {"param": "gamma_td_deg", "linspace": [18, 28, 10]}],
    "integrator": {"dt": 5e-4},
    "fixed_points": {"max_fixed_points": 3},
}


def atlas_test(cluster, workdir, binary, shards=2):
    """D: submit.sh --fixedpoints: the array runs `slipsweep fixedpoints --shard`, the merge job
    `merge --fixedpoints`; the default output is the sweep's with _fixedpoints before .h5."""
    t0 = time.monotonic()
    d = os.path.join(workdir, "d")
    os.makedirs(d)
    sweep_path = os.path.join(d, "atlas.json")
    with open(sweep_path, "w") as f:
        json.dump(dict(ATLAS_SWEEP, output=os.path.join(d, "atlas.h5")), f)
    single = os.path.join(d, "single_atlas.h5")
    r = subprocess.run([binary, "fixedpoints", sweep_path, "-o", single, "--quiet"], capture_output=True, text=True)
    if not check(r.returncode == 0, f"D: single-machine fixedpoints exited {r.returncode}: {r.stderr.strip()}"):
        return
    out = os.path.join(d, "atlas_fixedpoints.h5")
    array, merge, text = submit(cluster, sweep_path, "--shards", shards, "--fixedpoints", "--slipsweep", binary)
    check(f"-> {out}" in text, f"D: submit.sh --fixedpoints did not default to {out}: {text!r}")
    cluster.wait([array, merge], timeout=300)
    logs = os.path.join(d, "slurm-logs")
    if not (require_ok(cluster, "D: atlas array", array, logs) and require_ok(cluster, "D: atlas merge", merge, logs)):
        return
    check(log_of(logs, r"slipsweep-atlas_fixedpoints-\d+_\d+\.out").count("slipsweep fixedpoints shard") == shards,
          "D: the array tasks did not run slipsweep fixedpoints")
    for i in range(shards):
        check(os.path.isfile(shard(out, i, shards)), f"D: no atlas shard file {shard(out, i, shards)}")
    check(same_bytes(out, single), "D: merged atlas differs from the single-machine fixedpoints")
    phase(f"D: submit.sh --fixedpoints --shards {shards}, array + merge, merged atlas == single", t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("slipsweep", nargs="?", help="the slipsweep binary")
    ap.add_argument("--sweep", default=os.path.join(ROOT, "sweeps", "quickstart.json"))
    ap.add_argument("--selftest", action="store_true", help="only the cluster: a 4-task array of hostname")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directories")
    ap.add_argument("--auth", choices=["auto", "munge", "none"], default="auto",
                    help="munge (auto: munge if munged starts, else auth/none)")
    args = ap.parse_args()
    if not args.selftest and not args.slipsweep:
        ap.error("give the slipsweep binary, or --selftest")
    binary = os.path.abspath(args.slipsweep) if args.slipsweep else None
    if binary and not os.access(binary, os.X_OK):
        print(f"test_slurm: {binary}: not an executable", file=sys.stderr)
        return 2
    workdir = tempfile.mkdtemp(prefix="slipsweep-slurm-test-")
    os.chmod(workdir, 0o755)
    t_all = time.monotonic()
    try:
        t0 = time.monotonic()
        with SlurmCluster(auth=args.auth, keep=args.keep) as cluster:
            phase(f"cluster up: {', '.join(cluster.procs)}; node {cluster.host} idle "
                  f"(auth {cluster.auth}, {cluster.cpus} CPUs, {cluster.dir})", t0)
            selftest(cluster, workdir)
            if not args.selftest and not FAILURES:
                real_test(cluster, workdir, binary, os.path.abspath(args.sweep))
            t0 = time.monotonic()
        phase("cluster stopped (jobs cancelled, daemons ended by PID)", t0)
    except SlurmMissing as e:
        print(f"FAIL: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # an unexpected error is a failure with its message, not a traceback alone
        import traceback
        traceback.print_exc()
        FAILURES.append(f"error: {type(e).__name__}: {e}")
    finally:
        if not args.keep:
            shutil.rmtree(workdir, ignore_errors=True)
    print(f"total {time.monotonic() - t_all:.2f} s")
    failed_checks = sum(1 for f in FAILURES if not f.startswith("error: "))
    failed = len(FAILURES) + (CHECKS == 0)
    print(f"{CHECKS - failed_checks} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
