"""A real single-node Slurm cluster on localhost, for tests.

SlurmCluster starts munged, slurmctld and slurmd (Debian 12 packages munge, slurmctld, slurmd,
slurm-client) in the foreground as child processes, with the configuration, munge key and socket,
state, spool, logs and pid files all in one temporary directory, and stops them by PID whatever
happens: stop() is called from the context manager's exit, from atexit and from SIGINT / SIGTERM /
SIGHUP handlers. Jobs run as the calling user (root here: SlurmUser=root).

    with SlurmCluster() as c:
        jobid = c.sbatch("--array=0-3", "--wrap", "hostname")
        c.wait([jobid], timeout=60)
        c.tasks(jobid)    # {task id: (state, exit code)}

Authentication is munge (the real set-up) when munged starts, else auth/none + cred/none (Slurm
22.05), reported in `auth`. A missing Slurm is an error (SlurmMissing), never a skip.
"""
import atexit
import ctypes
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time

REQUIRED = ["slurmctld", "slurmd", "sbatch", "squeue", "scontrol", "sinfo", "scancel"]
# Debian 12 packages that provide REQUIRED (and munged).
PACKAGES = "slurmctld slurmd slurm-client munge"
ACTIVE_STATES = {"PENDING", "CONFIGURING", "RUNNING", "COMPLETING", "SUSPENDED", "RESIZING",
                 "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "SIGNALING", "STAGE_OUT", "RESV_DEL_HOLD"}


class SlurmMissing(RuntimeError):
    pass


class ClusterError(RuntimeError):
    pass


def _which(name):
    return shutil.which(name) or shutil.which(name, path="/usr/sbin:/usr/bin:/sbin:/bin")


def _die_with_parent():
    """preexec_fn: the daemon gets SIGTERM if this process dies, even by SIGKILL (Linux)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class SlurmCluster:
    """One slurmctld + one slurmd on 127.0.0.1 with all files under a temporary directory."""

    def __init__(self, auth="auto", cpus=None, keep=False, log=print):
        if auth not in ("auto", "munge", "none"):
            raise ValueError(f"auth must be auto, munge or none, not {auth!r}")
        self.want_auth = auth
        self.cpus = cpus or len(os.sched_getaffinity(0))   # as nproc: never more than slurmd finds
        self.keep = keep
        self.log = log
        self.host = socket.gethostname().split(".")[0]
        self.procs = {}          # name -> Popen, in start order
        self.timings = {}        # phase -> seconds
        self.auth = None
        self.dir = None
        self._old_handlers = {}
        self._stopped = False

    # -- start --------------------------------------------------------------------------------
    def start(self):
        missing = [n for n in REQUIRED if not _which(n)]
        if missing:
            raise SlurmMissing(f"Slurm is not installed: {', '.join(missing)} not found "
                               f"(Debian: apt-get install -y {PACKAGES}, or scripts/setup.sh)")
        self.bin = {n: _which(n) for n in REQUIRED + ["munged"]}
        self.dir = tempfile.mkdtemp(prefix="slipsweep-slurm-")
        os.chmod(self.dir, 0o711)
        for sub in ("state", "spool", "log", "run", "munge"):
            os.makedirs(os.path.join(self.dir, sub), mode=0o711)
        self.conf = os.path.join(self.dir, "slurm.conf")
        # Every process started here, and every job (sbatch exports the environment), carries
        # this marker, so that stop() can find stray job processes it started and nothing else.
        self.env = dict(os.environ, SLURM_CONF=self.conf, SLIPSWEEP_SLURM_HARNESS=self.dir)
        for k in [k for k in self.env if k.startswith("SLURM_") and k != "SLURM_CONF"]:
            del self.env[k]   # a test run from inside a Slurm job must not inherit its job's ids
        atexit.register(self.stop)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            try:
                self._old_handlers[sig] = signal.signal(sig, self._on_signal)
            except ValueError:   # not the main thread: atexit and the context manager remain
                pass
        t0 = time.monotonic()
        try:
            self.auth = self._start_munge() if self.want_auth in ("auto", "munge") else None
            if self.auth is None:
                if self.want_auth == "munge":
                    raise ClusterError("munged did not start: " + self._tail("log/munged.log"))
                self.auth = "none"
            self._write_conf()
            self._spawn("slurmctld", [self.bin["slurmctld"], "-D", "-i", "-f", self.conf])
            self._spawn("slurmd", [self.bin["slurmd"], "-D", "-f", self.conf, "-N", self.host])
            self._wait_idle(timeout=30)
        except BaseException:
            self.stop()
            raise
        self.timings["start"] = time.monotonic() - t0
        return self

    def _start_munge(self):
        if not self.bin["munged"]:
            self.log("slurm_cluster: munged not found, using auth/none")
            return None
        mdir = os.path.join(self.dir, "munge")
        key = os.path.join(mdir, "munge.key")
        with open(os.open(key, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o400), "wb") as f:
            f.write(os.urandom(1024))
        self.munge_socket = os.path.join(mdir, "munge.socket")
        self._spawn("munged", [self.bin["munged"], "--foreground", "--force",
                               f"--key-file={key}", f"--socket={self.munge_socket}",
                               f"--pid-file={mdir}/munged.pid", f"--seed-file={mdir}/munged.seed",
                               f"--log-file={self.dir}/log/munged.log"])
        deadline = time.monotonic() + 10
        while not os.path.exists(self.munge_socket):
            if self.procs["munged"].poll() is not None or time.monotonic() > deadline:
                self.log("slurm_cluster: munged did not start (" + self._tail("log/munged.log")
                         + "), using auth/none")
                self._kill("munged", self.procs.pop("munged"))
                return None
            time.sleep(0.02)
        return "munge"

    def _write_conf(self):
        d = self.dir
        if self.auth == "munge":
            auth = f"AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket={self.munge_socket}\n"
        else:
            auth = "AuthType=auth/none\nCredType=cred/none\n"
        # Fixed ports are the defaults 6817/6818; free ones let a test run beside another Slurm.
        self.ports = (_free_port(), _free_port())
        conf = f"""# written by tests/slurm_cluster.py
ClusterName=slipsweep-test
SlurmctldHost={self.host}(127.0.0.1)
SlurmctldPort={self.ports[0]}
SlurmdPort={self.ports[1]}
SlurmUser=root
SlurmdUser=root
{auth}StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/run/slurmctld.pid
SlurmdPidFile={d}/run/slurmd.pid
SlurmctldLogFile={d}/log/slurmctld.log
SlurmdLogFile={d}/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1,bf_interval=1
MailProg=/bin/true
ReturnToService=2
MinJobAge=3600
KillWait=5
SlurmctldTimeout=30
SlurmdTimeout=30
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName={self.host} NodeAddr=127.0.0.1 CPUs={self.cpus} State=UNKNOWN
PartitionName=debug Nodes={self.host} Default=YES MaxTime=INFINITE State=UP
"""
        with open(self.conf, "w") as f:
            f.write(conf)

    def _spawn(self, name, argv):
        out = open(os.path.join(self.dir, "log", f"{name}.stdout"), "wb")
        # Own process group: a Ctrl-C at the terminal reaches this script, which stops the
        # daemons in order, rather than every daemon at once.
        self.procs[name] = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT,
                                            stdin=subprocess.DEVNULL, env=self.env,
                                            start_new_session=True, preexec_fn=_die_with_parent)
        out.close()

    def _wait_idle(self, timeout):
        deadline = time.monotonic() + timeout
        state = ""
        while time.monotonic() < deadline:
            for name, p in self.procs.items():
                if p.poll() is not None:
                    raise ClusterError(f"{name} exited with {p.returncode} while starting: "
                                       + self._tail(f"log/{name}.log", f"log/{name}.stdout"))
            r = self.run("sinfo", "-h", "-n", self.host, "-o", "%T", check=False)
            state = r.stdout.strip()
            if state == "idle":
                return
            time.sleep(0.05)
        raise ClusterError(f"node {self.host} not idle after {timeout} s (sinfo: {state!r}; "
                           + r.stderr.strip() + "): " + self._tail("log/slurmctld.log", "log/slurmd.log"))

    def _tail(self, *files, lines=3):
        out = []
        for rel in files:
            try:
                with open(os.path.join(self.dir, rel), errors="replace") as f:
                    out += [f"{rel}: " + l.rstrip() for l in f.readlines()[-lines:]]
            except OSError:
                pass
        return " | ".join(out) or "(no log)"

    # -- use ----------------------------------------------------------------------------------
    def run(self, cmd, *args, check=True, timeout=60):
        """A Slurm client command (or any command) with SLURM_CONF set."""
        argv = [self.bin.get(cmd) or cmd, *map(str, args)]
        r = subprocess.run(argv, env=self.env, capture_output=True, text=True, timeout=timeout)
        if check and r.returncode != 0:
            raise ClusterError(f"{' '.join(argv)} exited with {r.returncode}: {r.stderr.strip()}")
        return r

    def sbatch(self, *args):
        """Submit; returns the job id (sbatch --parsable)."""
        return self.run("sbatch", "--parsable", *args).stdout.strip().split(";")[0]

    def active(self, jobids):
        """Job (or array task) ids among jobids that are still pending or running."""
        r = self.run("squeue", "-h", "-j", ",".join(jobids), "-o", "%i %T", check=False)
        return [l.split()[0] for l in r.stdout.splitlines() if l.split()[1] in ACTIVE_STATES]

    def wait(self, jobids, timeout, until=None):
        """Polls squeue until no job of jobids is pending or running (or until() is true);
        returns the seconds waited."""
        t0 = time.monotonic()
        while self.active(jobids) and not (until and until()):
            if time.monotonic() - t0 > timeout:
                raise ClusterError(f"jobs {','.join(jobids)} still active after {timeout} s: "
                                   + self.run("squeue", "-h", "-o", "%i %T %r").stdout.replace("\n", "; "))
            for name, p in self.procs.items():
                if p.poll() is not None:
                    raise ClusterError(f"{name} died (exit {p.returncode}): "
                                       + self._tail(f"log/{name}.log"))
            time.sleep(0.2)
        return time.monotonic() - t0

    def tasks(self, jobid):
        """{array task id or None: (JobState, ExitCode)} of a job from slurmctld's records
        (kept for MinJobAge seconds after the end; no accounting database needed)."""
        r = self.run("scontrol", "-o", "show", "job", jobid)
        out = {}
        for line in r.stdout.splitlines():
            f = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
            task = f.get("ArrayTaskId")
            out[int(task) if task and task.isdigit() else task] = (f.get("JobState"), f.get("ExitCode"))
        return out

    # -- stop ---------------------------------------------------------------------------------
    def _on_signal(self, sig, frame):
        if self._stopped:     # a signal while stop() runs: let it finish
            return
        self.stop()
        old = self._old_handlers.get(sig)
        if callable(old):
            old(sig, frame)
        raise SystemExit(128 + sig)

    def _kill(self, name, p, grace=5.0):
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(grace)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)

    def _stray_pids(self):
        """PIDs of processes carrying this cluster's marker (job steps and their children)."""
        marker = f"SLIPSWEEP_SLURM_HARNESS={self.dir}".encode()
        me = {os.getpid(), os.getppid()}
        pids = []
        for entry in os.listdir("/proc"):
            if not entry.isdigit() or int(entry) in me:
                continue
            try:
                with open(f"/proc/{entry}/environ", "rb") as f:
                    if marker in f.read().split(b"\0"):
                        pids.append(int(entry))
            except OSError:
                pass
        return pids

    def stop(self):
        """Cancels every job, then stops slurmd, slurmctld and munged by PID (all PIDs were
        known at start; the daemons remove their pid files as they exit). Idempotent."""
        if self._stopped or self.dir is None:
            return
        self._stopped = True
        t0 = time.monotonic()
        try:
            if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
                self.run("scancel", "--full", "-u", str(os.getuid()), check=False, timeout=10)
                deadline = time.monotonic() + 10
                while time.monotonic() < deadline:
                    r = self.run("squeue", "-h", "-o", "%i", check=False, timeout=10)
                    if r.returncode != 0 or not r.stdout.strip():
                        break
                    time.sleep(0.2)
        except Exception:
            pass
        for name in ("slurmd", "slurmctld", "munged"):
            if name in self.procs:
                self._kill(name, self.procs[name])
        for pid in self._stray_pids():     # slurmstepd and job processes left by a kill
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for sig, old in self._old_handlers.items():
            try:
                signal.signal(sig, old)
            except (ValueError, TypeError):
                pass
        atexit.unregister(self.stop)
        self.timings["stop"] = time.monotonic() - t0
        if not self.keep:
            shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        return False
