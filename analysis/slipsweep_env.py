"""Interpreter bootstrap for the analysis scripts (standard library only).

The scripts need numpy, h5py and matplotlib. On the build machines these come from
Debian's packages, installed for /usr/bin/python3, while the `python3` first on PATH
may be another interpreter (e.g. a pyenv shim) without them. Every script starts with

    sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
    import slipsweep_env
    slipsweep_env.require_packages()

require_packages() imports them; when one is missing, missing_package() re-executes the
script with /usr/bin/python3 when that is another interpreter, and otherwise prints one
line naming the package and exits with code 2.

Environment:
  SLIPSWEEP_ANALYSIS_NO_REEXEC=1  never re-execute (set for the re-executed child, so a
                                  fallback interpreter that lacks a package cannot loop).
"""

import os
import sys

FALLBACK_PYTHON = "/usr/bin/python3"
NO_REEXEC_ENV = "SLIPSWEEP_ANALYSIS_NO_REEXEC"


def _same_file(a, b):
    if not a or not b:
        return False
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _package_name(exc):
    name = getattr(exc, "name", None)
    if not name:
        # "No module named 'x.y'" -> x
        text = str(exc)
        if "'" in text:
            name = text.split("'")[1]
    return (name or "unknown").split(".")[0]


def missing_package(exc):
    """Handle an ImportError of a required package: re-exec or exit 2. Never returns."""
    script = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "slipsweep analysis"
    package = _package_name(exc)
    if (not os.environ.get(NO_REEXEC_ENV)
            and os.path.isfile(FALLBACK_PYTHON) and os.access(FALLBACK_PYTHON, os.X_OK)
            and not _same_file(FALLBACK_PYTHON, sys.executable)
            and sys.argv and sys.argv[0] and os.path.isfile(sys.argv[0])):
        os.environ[NO_REEXEC_ENV] = "1"
        args = [FALLBACK_PYTHON, os.path.abspath(sys.argv[0])] + sys.argv[1:]
        try:
            sys.stdout.flush()
            sys.stderr.flush()
            os.execv(FALLBACK_PYTHON, args)
        except OSError:
            pass  # fall through to the message
    debian = {"numpy": "numpy", "h5py": "h5py", "matplotlib": "matplotlib"}.get(package, package)
    sys.stderr.write(f"{script}: missing Python package '{package}' "
                     f"(Debian: apt-get install python3-{debian})\n")
    sys.exit(2)


def require_packages():
    """Import numpy, h5py and matplotlib, or handle the first missing one (missing_package)."""
    try:
        import numpy  # noqa: F401
        import h5py  # noqa: F401
        import matplotlib  # noqa: F401
    except ImportError as exc:
        missing_package(exc)
