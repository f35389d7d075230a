#!/usr/bin/env python3
"""The Python interpreter of the analysis scripts (standard library only).

The scripts need numpy, h5py and matplotlib; the xarray examples need xarray and netCDF4.
On the build machines these come from Debian's packages, installed for /usr/bin/python3,
while the `python3` first on PATH may be another interpreter (e.g. a pyenv shim) without
them. This module is the one place that switches to /usr/bin/python3.

In a script (every analysis script starts like this):

    sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
    import slipsweep_env
    slipsweep_env.require_packages()

require_packages() imports the packages; when one is missing, missing_package() re-executes
the script with /usr/bin/python3 when that is another interpreter, and otherwise prints one
line naming the package and exits with code 2.

As a command, it is a `python3` that has the packages: it runs its arguments with the
interpreter running it when that one can import numpy, h5py, matplotlib and xarray, and
with /usr/bin/python3 otherwise:

    analysis/slipsweep_env.py -c 'import xarray; print(xarray.open_dataset("r.h5", engine="netcdf4"))'
    analysis/slipsweep_env.py              # an interactive session
    analysis/slipsweep_env.py --which      # print the interpreter it would use

Environment:
  SLIPSWEEP_ANALYSIS_NO_REEXEC=1  never re-execute (set for the re-executed child, so a
                                  fallback interpreter that lacks a package cannot loop).
"""

import importlib.util
import os
import sys

FALLBACK_PYTHON = "/usr/bin/python3"
NO_REEXEC_ENV = "SLIPSWEEP_ANALYSIS_NO_REEXEC"
SCRIPT_PACKAGES = ("numpy", "h5py", "matplotlib")
LAUNCHER_PACKAGES = SCRIPT_PACKAGES + ("xarray",)


def _same_file(a, b):
    if not a or not b:
        return False
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _fallback_usable():
    """True when /usr/bin/python3 exists, is executable and is not this interpreter."""
    return (not os.environ.get(NO_REEXEC_ENV)
            and os.path.isfile(FALLBACK_PYTHON) and os.access(FALLBACK_PYTHON, os.X_OK)
            and not _same_file(FALLBACK_PYTHON, sys.executable))


def _exec_fallback(args):
    """Replace this process by /usr/bin/python3 ARGS; returns only if the exec failed."""
    os.environ[NO_REEXEC_ENV] = "1"
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execv(FALLBACK_PYTHON, [FALLBACK_PYTHON] + list(args))
    except OSError:
        pass


def _package_name(exc):
    name = getattr(exc, "name", None)
    if not name:
        # "No module named 'x.y'" -> x
        text = str(exc)
        if "'" in text:
            name = text.split("'")[1]
    return (name or "unknown").split(".")[0]


def missing_package(exc, exit_code=2, prefix=""):
    """Handle an ImportError of a required package: re-execute the script with
    /usr/bin/python3 when that is another interpreter, else print one line naming the
    package (after `prefix`) and exit with `exit_code`. Never returns."""
    script = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "slipsweep analysis"
    package = _package_name(exc)
    if _fallback_usable() and sys.argv and sys.argv[0] and os.path.isfile(sys.argv[0]):
        _exec_fallback([os.path.abspath(sys.argv[0])] + sys.argv[1:])
    sys.stderr.write(f"{prefix}{script}: missing Python package '{package}' "
                     f"(Debian: apt-get install python3-{package.lower()})\n")
    sys.exit(exit_code)


def require(packages, exit_code=2, prefix=""):
    """Import the packages (names) and return the modules; on the first missing one,
    missing_package(). The tests use exit_code 77 (ctest: skipped)."""
    import importlib
    modules = []
    for name in packages:
        try:
            modules.append(importlib.import_module(name))
        except ImportError as exc:
            missing_package(exc, exit_code, prefix)
    return modules


def require_packages():
    """Import numpy, h5py and matplotlib, or handle the first missing one (missing_package)."""
    require(SCRIPT_PACKAGES)


def has_packages(packages):
    """True when this interpreter can import every package (checked without importing)."""
    return all(importlib.util.find_spec(p) is not None for p in packages)


def launch(argv):
    """`slipsweep_env.py [--which] [PYTHON ARGS...]`: run python with the packages."""
    here_ok = has_packages(LAUNCHER_PACKAGES)
    use_fallback = not here_ok and _fallback_usable()
    if argv[:1] == ["--which"]:
        print(FALLBACK_PYTHON if use_fallback else sys.executable)
        return 0
    if use_fallback:
        _exec_fallback(argv)
    os.execv(sys.executable, [sys.executable] + argv)  # no fallback: this interpreter
    return 1


if __name__ == "__main__":
    sys.exit(launch(sys.argv[1:]))
