"""The shared preamble of the Python tests: the interpreter, temporary directories, running
the slipsweep binary, and failing loudly.

A test file starts with

    import testlib
    h5py, np = testlib.require("h5py", "numpy")

and ends with `testlib.main("SLIPSWEEP_BINARY")` (the positional arguments it takes; the
binary is then `testlib.slipsweep`). The rules:

- Interpreter: require() imports the packages; when one is missing the test re-executes
  itself with /usr/bin/python3 (analysis/slipsweep_env.py, the one place that does this), and
  when that is not possible it prints "SKIPPED: ..." and exits 77, which ctest reports as
  skipped (SKIP_RETURN_CODE 77). Child scripts run with `testlib.PYTHON`.
- Temporary files: TempDirCase gives each test class a fresh directory (self.dir,
  self.path(name)), removed afterwards unless SLIPSWEEP_TEST_KEEP=1 (then its path is printed).
- The binary: `testlib.slipsweep(*args)` runs it and returns the CompletedProcess; a run that
  does not end within its timeout fails the test with the command line, never hangs ctest.
- Exit code of main(): 0 when every test that ran passed, 1 on a failure or an error, 77 when
  every test was skipped (a run that checked nothing is not a pass). Skipped tests are listed.
"""

import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
ANALYSIS = os.path.join(ROOT, "analysis")
SKIP = 77
KEEP_ENV = "SLIPSWEEP_TEST_KEEP"

sys.path.insert(0, ANALYSIS)
import slipsweep_env  # noqa: E402  (standard library only)

PYTHON = sys.executable  # after require(): an interpreter with the packages
FALLBACK_PYTHON = slipsweep_env.FALLBACK_PYTHON
ARGS = {}  # the positional arguments given to main(), by name
_slipsweep_path = None


STORED = {"u8": "uint8", "u32": "uint32", "u64": "uint64", "f64": "float64"}


def test_extra_fields():
    """The row of the test build option SLIPSWEEP_TEST_EXTRA_FIELD (set in the environment of
    the tests of such a build), as (name, stored type, units), read from its declaration in
    include/slipsweep/fields.hpp; [] in every other build."""
    if os.environ.get("SLIPSWEEP_TEST_EXTRA_FIELD") != "1":
        return []
    import re
    with open(os.path.join(ROOT, "include", "slipsweep", "fields.hpp"), encoding="utf-8") as f:
        m = re.search(r'#define SLIPSWEEP_TEST_EXTRA_RESULT_FIELD\(X\)\s*\\\s*X\((\w+), [^,]+, [^,]+, (\w+), "([^"]*)"',
                      f.read())
    return [(m.group(1), STORED[m.group(2)], m.group(3))]


def result_fields():
    """The basin result fields as [(name, stored type, units)] in table order, read from the
    field table of docs/file-format.md (tests/test_fields_doc.cpp checks it against
    include/slipsweep/fields.hpp), so that no test lists the fields by hand; in the test build
    of SLIPSWEEP_TEST_EXTRA_FIELD its undocumented row follows (test_extra_fields)."""
    rows, inside = [], False
    with open(os.path.join(ROOT, "docs", "file-format.md"), encoding="utf-8") as doc:
        for line in doc.read().splitlines():
            if line == "<!-- fields-table -->":
                inside = True
            elif line == "<!-- /fields-table -->":
                inside = False
            elif inside and line.startswith("| `"):
                cells = [c.strip() for c in line.strip("|").split("|")]
                rows.append((cells[0].strip("`"), cells[1], cells[2]))
    return rows + test_extra_fields()


def require(*packages):
    """Import the named packages and return the module (one name) or the modules (several);
    re-execute with /usr/bin/python3 or skip (exit 77) when one is missing."""
    modules = slipsweep_env.require(packages, exit_code=SKIP, prefix="SKIPPED: ")
    return modules[0] if len(modules) == 1 else tuple(modules)


def python_without(package):
    """Another interpreter on PATH (python3, python) that cannot import `package`, or None."""
    for cand in (shutil.which("python3"), shutil.which("python")):
        if not cand:
            continue
        try:
            if os.path.samefile(cand, sys.executable):
                continue
        except OSError:
            continue
        try:
            r = subprocess.run([cand, "-c", f"import {package}"], capture_output=True, timeout=60)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if r.returncode != 0:
            return cand
    return None


def command_line(cmd):
    return " ".join(str(c) for c in cmd)


def run(cmd, timeout=600, **kw):
    """subprocess.run with captured text output; a timeout fails the test with the command."""
    cmd = [str(c) for c in cmd]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)
    except subprocess.TimeoutExpired as exc:
        tail = (exc.stderr or b"")[-2000:]
        tail = tail.decode("utf-8", "replace") if isinstance(tail, bytes) else tail
        raise AssertionError(f"no exit after {timeout} s: {command_line(cmd)}\n{tail}") from None


def slipsweep_binary():
    if _slipsweep_path is None:
        raise AssertionError("no slipsweep binary: main() was not given SLIPSWEEP_BINARY")
    return _slipsweep_path


def slipsweep(*args, timeout=600, **kw):
    """Run the slipsweep binary given to main() with `args`."""
    return run([slipsweep_binary(), *args], timeout=timeout, **kw)


def slipsweep_popen(*args, **kw):
    """Start the slipsweep binary (text pipes for stdout and stderr)."""
    return subprocess.Popen([slipsweep_binary(), *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def describe(r):
    """The command, exit code and stderr of a CompletedProcess, for failure messages."""
    args = r.args if isinstance(r.args, (list, tuple)) else [r.args]
    return f"{command_line(args)}: exit code {r.returncode}\nstderr:\n{r.stderr}"


class TempDirCase(unittest.TestCase):
    """A TestCase with a temporary directory per class and the usual exit-code checks."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.dir = tempfile.mkdtemp(prefix=f"slipsweep_{cls.__name__}_")

    @classmethod
    def tearDownClass(cls):
        if os.environ.get(KEEP_ENV):
            print(f"\n{cls.__name__}: files kept in {cls.dir}", file=sys.stderr)
        else:
            shutil.rmtree(cls.dir, ignore_errors=True)
        super().tearDownClass()

    def path(self, name):
        return os.path.join(self.dir, name)

    def assert_exit(self, r, code):
        self.assertEqual(r.returncode, code, describe(r))

    def assert_ok(self, r):
        self.assert_exit(r, 0)

    def assert_one_line_error(self, r, code, *needles):
        """Exit `code`, exactly one line on stderr, no traceback, every needle in it."""
        self.assert_exit(r, code)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        self.assertEqual(len(lines), 1, f"expected one line on stderr\n{describe(r)}")
        self.assertNotIn("Traceback", r.stderr)
        for n in needles:
            self.assertIn(n, lines[0], describe(r))
        return lines[0]

    def assert_input_error(self, r, *needles):
        return self.assert_one_line_error(r, 2, *needles)

    @contextlib.contextmanager
    def small_disk(self, name="fs"):
        """A 64 MiB tmpfs under the class directory with 30 MiB taken (about 34 MiB free,
        above the 16 MiB reserve of a run), unmounted whatever happens. Yields its path;
        `fill_disk(fs)` then takes 20 MiB more (about 14 MiB left: below the reserve) and
        `free_disk(fs)` gives them back. Skips the test where no tmpfs can be mounted (not root)."""
        fs = self.path(name)
        os.mkdir(fs)
        mount = run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", fs], timeout=60)
        if mount.returncode:
            self.skipTest(f"cannot mount a tmpfs here (needs root): {mount.stderr.strip()}")
        try:
            with open(os.path.join(fs, "filler"), "wb") as f:
                f.write(os.urandom(30 << 20))
            yield fs
        finally:
            run(["umount", fs], timeout=60)

    @staticmethod
    def fill_disk(fs):
        with open(os.path.join(fs, "filler2"), "wb") as f:
            f.write(os.urandom(20 << 20))

    @staticmethod
    def free_disk(fs):
        os.remove(os.path.join(fs, "filler2"))


def main(*names, verbosity=1, argv=None):
    """Take the positional arguments `names` from the command line (into ARGS; the one named
    SLIPSWEEP_BINARY is the binary of slipsweep()), run the tests of __main__ with the rest
    of the arguments and exit 0, 1 or 77 (see the module doc)."""
    global _slipsweep_path
    argv = list(sys.argv if argv is None else argv)
    prog = os.path.basename(argv[0])
    if len(argv) < 1 + len(names):
        sys.stderr.write(f"usage: {prog} {' '.join(names)} [unittest options]\n")
        sys.exit(2)
    ARGS.update(zip(names, argv[1:1 + len(names)]))
    rest = argv[1 + len(names):]
    if "SLIPSWEEP_BINARY" in ARGS:
        path = os.path.abspath(ARGS["SLIPSWEEP_BINARY"])
        if not (os.path.isfile(path) and os.access(path, os.X_OK)):
            sys.stderr.write(f"{prog}: FAIL: {path} is not an executable slipsweep binary\n")
            sys.exit(1)
        _slipsweep_path = ARGS["SLIPSWEEP_BINARY"] = path
    prog_main = unittest.main(argv=[argv[0]] + rest, exit=False, verbosity=verbosity)
    result = prog_main.result
    for test, reason in result.skipped:
        sys.stderr.write(f"{prog}: SKIPPED {test.id()}: {reason}\n")
    if not result.wasSuccessful():
        sys.exit(1)
    if result.testsRun and len(result.skipped) == result.testsRun:
        sys.stderr.write(f"{prog}: every test was skipped: nothing was checked\n")
        sys.exit(SKIP)
    sys.exit(0)
