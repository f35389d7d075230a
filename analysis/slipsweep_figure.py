"""Figure and summary output of the analysis scripts: headless figures, titles that fit,
axis labels and values with units, and files written atomically (a failed run leaves no
output).

Import only after slipsweep_env.require_packages().
"""

import json
import math
import os
import tempfile

import numpy as np
import matplotlib

from slipsweep_cli import InputError

matplotlib.use("Agg")  # headless; pyplot itself is imported only when a figure is made


def _atomic_write(path, write):
    """Write via a temporary file in the same directory, so that a failure leaves no output."""
    path = os.path.abspath(path)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp",
                               dir=os.path.dirname(path))
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def new_figure(args, default_figsize):
    import matplotlib.pyplot as plt  # slow to import: not before the input has been checked
    w, h = args.figsize if args.figsize is not None else default_figsize
    return plt.figure(figsize=(w, h), dpi=args.dpi, layout="constrained")


def wrap_title(text, width_inches, fontsize=10):
    """Wrap each line of a title at ", " so that it fits the figure width."""
    limit = max(30, int(width_inches * 72.0 / (0.56 * fontsize)))
    out = []
    for line in text.split("\n"):
        cur = ""
        for part in line.split(", "):
            cand = part if not cur else cur + ", " + part
            if cur and len(cand) > limit:
                out.append(cur + ",")
                cur = part
            else:
                cur = cand
        out.append(cur)
    return "\n".join(out)


def suptitle(fig, text, fontsize=10):
    fig.suptitle(wrap_title(text, fig.get_size_inches()[0], fontsize), fontsize=fontsize)


def save_figure(fig, args, fmt):
    def write(tmp):
        meta = {"Software": "slipsweep analysis"} if fmt == "png" else None
        fig.savefig(tmp, format=fmt, dpi=args.dpi, metadata=meta)
    try:
        _atomic_write(args.output, write)
    except OSError as exc:
        raise InputError(f"-o {args.output}: cannot write: {exc.strerror or exc}") from None
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)


def write_json(path, obj):
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(obj, fh, indent=2, allow_nan=False, default=_json_default)
            fh.write("\n")
    try:
        _atomic_write(path, write)
    except OSError as exc:
        raise InputError(f"--stats-json {path}: cannot write: {exc.strerror or exc}") from None


def _json_default(obj):
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return json_float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return [_json_default(v) if isinstance(v, np.generic) else v for v in obj.tolist()]
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def json_float(v):
    """A float for JSON, None when not finite."""
    v = float(v)
    return v if math.isfinite(v) else None


UNIT_WORDS = {"degree": ("(degrees)", "(degree)"), "rad": ("(radians)", "(radian)")}


def label(long_name, name, units):
    """Axis label: 'leg stiffness k [N m-1]'; no brackets for dimensionless ('1') units. A
    long name that ends in its unit in words ('... (degrees)') drops it: the brackets say it."""
    text = long_name or name or ""
    for word in UNIT_WORDS.get(units, ()):
        if text.endswith(" " + word):
            text = text[: -len(word) - 1]
    if name and long_name and name not in long_name.split():
        text = f"{text} {name}"
    return f"{text} [{units}]" if units and units != "1" else text


def format_value(v, units=""):
    """A coordinate value for titles: 20000 N m-1, 22 degree -> 22°."""
    if v is None or not math.isfinite(v):
        s = "nan"
    elif v != 0 and (abs(v) >= 1e6 or abs(v) < 1e-3):
        s = f"{v:.4g}"
    else:
        s = f"{v:.6g}"
    if units == "degree":
        return s + "°"
    return f"{s} {units}" if units and units != "1" else s
