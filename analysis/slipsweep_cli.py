"""Command-line plumbing of the analysis scripts: the argument parser with one-line errors,
the output options every script shares, and run(), which turns errors into one line on
stderr and an exit code (2 bad input, 1 anything else, never a traceback).

Standard library only.
"""

import argparse
import math
import os
import sys
import warnings

OUTPUT_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


class InputError(Exception):
    """Bad input or arguments: reported as one line, exit code 2."""


def one_line(text):
    return " ".join(str(text).split())


def note(text):
    """A one-line note on stderr (the run goes on)."""
    sys.stderr.write(f"{os.path.basename(sys.argv[0])}: {one_line(text)}\n")


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line error messages (exit code 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


def add_output_arguments(parser, figsize, what="figure", required=True):
    parser.add_argument("-o", "--output", required=required, metavar="OUT",
                        help=f"output {what}: .png, .pdf or .svg (format from the extension)")
    parser.add_argument("--figsize", nargs=2, type=float, metavar=("W", "H"), default=None,
                        help=f"figure size in inches (default {figsize[0]:g} {figsize[1]:g}); "
                             "a PNG is W*dpi x H*dpi pixels")
    parser.add_argument("--dpi", type=float, default=100.0,
                        help="resolution of a PNG in dots per inch (default 100)")
    parser.add_argument("--title", default=None, help="replace the figure title")
    parser.add_argument("--stats-json", metavar="PATH", default=None,
                        help="also write a machine-readable summary of what was plotted (JSON)")


def at_items(groups):
    """The NAME=VALUE items of --at options (each a comma-separated list) as (item, name,
    value) triples; InputError naming the item for a missing '=', a value that is not a
    number, or a value that is not finite."""
    out = []
    for group in groups:
        for item in group.split(","):
            item = item.strip()
            if not item:
                continue
            if "=" not in item:
                raise InputError(f"--at {item}: expected P=VALUE")
            name, text = (s.strip() for s in item.split("=", 1))
            try:
                value = float(text)
            except ValueError:
                raise InputError(f"--at {item}: '{text}' is not a number") from None
            if not math.isfinite(value):
                raise InputError(f"--at {item}: value must be finite")
            out.append((item, name, value))
    return out


def check_output_arguments(args):
    """Validate -o, --stats-json, --figsize and --dpi before any work; returns the format."""
    if args.output is None:
        raise InputError("the following arguments are required: -o/--output")
    ext = os.path.splitext(args.output)[1].lower()
    fmt = OUTPUT_FORMATS.get(ext)
    if fmt is None:
        raise InputError(f"-o {args.output}: unsupported extension '{ext or '(none)'}' "
                         "(use .png, .pdf or .svg)")
    for path, opt in ((args.output, "-o"), (args.stats_json, "--stats-json")):
        if path is None:
            continue
        if os.path.isdir(path):
            raise InputError(f"{opt} {path}: is a directory")
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise InputError(f"{opt} {path}: directory {parent} does not exist")
        if not os.access(parent, os.W_OK):
            raise InputError(f"{opt} {path}: directory {parent} is not writable")
    if args.figsize is not None:
        w, h = args.figsize
        if not (0.5 <= w <= 100 and 0.5 <= h <= 100):
            raise InputError(f"--figsize {w:g} {h:g}: must be between 0.5 and 100 inches")
    if not (10 <= args.dpi <= 1200):
        raise InputError(f"--dpi {args.dpi:g}: must be between 10 and 1200")
    return fmt


def run(main):
    """Run main(), turning InputError into one line + exit 2, and anything else into one
    line + exit 1 (never a traceback)."""
    prog = os.path.basename(sys.argv[0])
    warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices and the like
    try:
        rc = main()
    except InputError as exc:
        sys.stderr.write(f"{prog}: {one_line(exc)}\n")
        sys.exit(2)
    except KeyboardInterrupt:
        sys.stderr.write(f"{prog}: interrupted\n")
        sys.exit(130)
    except Exception as exc:  # noqa: BLE001 - the promise is: never a traceback
        sys.stderr.write(f"{prog}: internal error: {type(exc).__name__}: {one_line(exc)}\n")
        sys.exit(1)
    sys.exit(rc or 0)
