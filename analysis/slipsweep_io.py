"""Shared code of the slipsweep analysis scripts: reading result, trace and return-map
files, error handling (one-line messages, exit code 2 on bad input) and figure output.

Import this only after the guarded import of numpy/h5py/matplotlib (see slipsweep_env).
File layouts: the issue #5 description and ../shared/MODEL.md; field and parameter names
follow include/slipsweep/fields.hpp and model.hpp.
"""

import argparse
import io
import json
import math
import os
import sys
import tempfile
import warnings

import numpy as np
import h5py
import matplotlib

matplotlib.use("Agg")  # headless; pyplot itself is imported only when a figure is made

# --- names shared with the C++ side (fields.hpp, outcome.hpp, model.hpp) -----------------

OUTCOME_NAMES = ["periodic", "fall", "diverging", "invalid"]
REASON_NAMES = ["periodic", "flight_ground", "stance_ground", "backward",
                "budget", "unbounded", "stance_timeout", "no_start"]
FIELD_ORDER = ["outcome", "reason", "period", "strides", "apex_height", "apex_speed", "steps"]
CATEGORICAL_FIELDS = {"outcome": OUTCOME_NAMES, "reason": REASON_NAMES}

# name -> (units, long_name); the fallback when a coordinate has no attributes
PARAMS = {
    "m": ("kg", "body mass"),
    "l0": ("m", "leg rest length"),
    "g": ("m s-2", "gravitational acceleration"),
    "k": ("N m-1", "leg stiffness"),
    "c": ("N s m-1", "leg damping coefficient"),
    "tau": ("N m", "hip torque during stance"),
    "gamma_td": ("rad", "touchdown leg angle from vertical"),
    "gamma_td_deg": ("degree", "touchdown leg angle from vertical"),
    "energy": ("J", "system energy"),
    "apex_height": ("m", "start apex height"),
}
MODEL_PARAM_ORDER = ["m", "l0", "g", "k", "c", "tau", "gamma_td", "gamma_td_deg", "energy",
                     "apex_height"]

KIND_RESULT = "slipsweep result"
KIND_TRACE = "slipsweep trace"
KIND_RETURNMAP = "slipsweep returnmap"
SCRIPT_FOR_KIND = {KIND_RESULT: "plot_basin.py", KIND_TRACE: "plot_trajectory.py",
                   KIND_RETURNMAP: "plot_return_map.py"}

OUTPUT_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


class InputError(Exception):
    """Bad input or arguments: reported as one line, exit code 2."""


def one_line(text):
    return " ".join(str(text).split())


# --- command line ---------------------------------------------------------------------

class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line error messages (exit code 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


def add_output_arguments(parser, figsize, what="figure"):
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help=f"output {what}: .png, .pdf or .svg (format from the extension)")
    parser.add_argument("--figsize", nargs=2, type=float, metavar=("W", "H"), default=None,
                        help=f"figure size in inches (default {figsize[0]:g} {figsize[1]:g}); "
                             "a PNG is W*dpi x H*dpi pixels")
    parser.add_argument("--dpi", type=float, default=100.0,
                        help="resolution of a PNG in dots per inch (default 100)")
    parser.add_argument("--title", default=None, help="replace the figure title")
    parser.add_argument("--stats-json", metavar="PATH", default=None,
                        help="also write a machine-readable summary of what was plotted (JSON)")


def check_output_arguments(args):
    """Validate -o, --stats-json, --figsize and --dpi before any work; returns the format."""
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


# --- output files -----------------------------------------------------------------------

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


# --- HDF5 input -----------------------------------------------------------------------------

def check_input_file(path):
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory, not a file")
    if not os.access(path, os.R_OK):
        raise InputError(f"{path}: permission denied")


def is_hdf5(path):
    try:
        return bool(h5py.is_hdf5(path))
    except (OSError, ValueError):
        return False


def open_hdf5(path, expected):
    check_input_file(path)
    if not is_hdf5(path):
        raise InputError(f"{path}: not an HDF5 file (expected a {expected} file)")
    try:
        try:
            # no file lock: a ".partial" file may be open for writing by a running sweep
            return h5py.File(path, "r", locking=False)
        except (TypeError, ValueError):
            return h5py.File(path, "r")
    except OSError as exc:
        raise InputError(f"{path}: cannot open HDF5 file: {one_line(exc)}") from None


_MISSING = object()


def _attr_scalar(obj, name):
    """The value of a scalar (or 1-element) attribute, bytes decoded; _MISSING if absent."""
    try:
        if name not in obj.attrs:
            return _MISSING
        v = obj.attrs[name]
    except (OSError, KeyError, TypeError):
        return _MISSING
    if isinstance(v, np.ndarray):
        if v.size != 1:
            return _MISSING
        v = v.reshape(-1)[0]
    if isinstance(v, (bytes, np.bytes_)):
        v = bytes(v).decode("utf-8", "replace").rstrip("\0")
    return v


def attr_str(obj, name, default=None):
    """A string attribute (variable- or fixed-length, scalar or 1-element), or default."""
    v = _attr_scalar(obj, name)
    return default if v is _MISSING else str(v)


def attr_float(obj, name, default=None):
    """A numeric attribute (or a string holding a number), or default."""
    v = _attr_scalar(obj, name)
    if v is _MISSING:
        return default
    try:
        return float(v)
    except (TypeError, ValueError):
        return default


def file_kind(f):
    """The kind of a slipsweep HDF5 file: KIND_RESULT/TRACE/RETURNMAP, another string, or None."""
    kind = attr_str(f, "kind")
    if kind:
        return kind
    if "sweep" in f.attrs:
        return KIND_RESULT
    return None


def require_kind(f, path, kind):
    found = file_kind(f)
    if found == kind:
        return
    if found is None:
        what = "'sweep'" if kind == KIND_RESULT else f"'kind' = \"{kind}\""
        raise InputError(f"{path}: not a {kind} file (no {what} root attribute)")
    hint = SCRIPT_FOR_KIND.get(found)
    hint = f"; plot it with {hint}" if hint else ""
    raise InputError(f"{path}: is a {found} file, not a {kind} file{hint}")


def label(long_name, name, units):
    """Axis label: 'leg stiffness k [N m-1]'."""
    text = long_name or name
    if name and long_name and name not in long_name.split():
        text = f"{long_name} {name}"
    return f"{text} [{units}]" if units else text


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


# --- sweep result files ------------------------------------------------------------------------

class Axis:
    def __init__(self, name, values, units, long_name):
        self.name = name
        self.values = np.asarray(values, dtype=np.float64).reshape(-1)
        self.units = units
        self.long_name = long_name

    def __len__(self):
        return len(self.values)

    def label(self):
        return label(self.long_name, self.name, self.units)


def default_fill(dtype):
    if dtype.kind == "f":
        return float("nan")
    if dtype.kind in "ui":
        return int(np.iinfo(dtype).max)
    return None


class Field:
    """One field dataset of a result file."""

    def __init__(self, dset):
        self.dset = dset
        self.name = dset.name.rsplit("/", 1)[-1]
        self.dtype = dset.dtype
        self.units = attr_str(dset, "units", "")
        self.long_name = attr_str(dset, "long_name", self.name)
        fill = None
        if "_FillValue" in dset.attrs:
            try:
                fv = np.asarray(dset.attrs["_FillValue"]).reshape(-1)
                if fv.size:
                    fill = fv[0].item()
            except (OSError, TypeError, ValueError):
                fill = None
        self.fill = default_fill(self.dtype) if fill is None else fill
        meanings = attr_str(dset, "flag_meanings")
        if meanings:
            self.categories = meanings.split()
        elif self.name in CATEGORICAL_FIELDS:
            self.categories = list(CATEGORICAL_FIELDS[self.name])
        else:
            self.categories = None
        self.flag_values = list(range(len(self.categories))) if self.categories else None
        if self.categories and "flag_values" in dset.attrs:
            try:
                fv = [int(v) for v in np.asarray(dset.attrs["flag_values"]).reshape(-1)]
                if len(fv) == len(self.categories):
                    self.flag_values = fv
            except (OSError, TypeError, ValueError):
                pass

    @property
    def categorical(self):
        return self.categories is not None

    def missing(self, data):
        """Mask of the cells holding the fill value (not computed)."""
        data = np.asarray(data)
        if self.dtype.kind == "f":
            m = np.isnan(data)
            if self.fill is not None and not (isinstance(self.fill, float) and math.isnan(self.fill)):
                m |= data == self.fill
            return m
        if self.fill is None:
            return np.zeros(data.shape, dtype=bool)
        return data == self.fill

    def label(self):
        return label(self.long_name, None, self.units)


def _is_scale(dset):
    try:
        return bool(h5py.h5ds.is_scale(dset.id))
    except Exception:  # noqa: BLE001
        return attr_str(dset, "CLASS") == "DIMENSION_SCALE"


class Result:
    """A slipsweep result file (complete or .partial)."""

    def __init__(self, path):
        self.path = path
        self.file = open_hdf5(path, KIND_RESULT)
        try:
            self._load()
        except Exception:
            self.file.close()
            raise

    def _load(self):
        f, path = self.file, self.path
        require_kind(f, path, KIND_RESULT)
        text = attr_str(f, "sweep", "")
        try:
            self.sweep = json.loads(text)
            if not isinstance(self.sweep, dict):
                raise ValueError("not an object")
        except ValueError:
            raise InputError(f"{path}: not a slipsweep result file "
                             "(its 'sweep' attribute is not a JSON object)") from None
        model = self.sweep.get("model", {})
        self.model = model if isinstance(model, dict) else {}
        self.title = attr_str(f, "title") or self.sweep.get("name") or os.path.basename(path)
        complete = attr_float(f, "complete")
        self.complete = None if complete is None else bool(complete)
        datasets = []
        for name, obj in f.items():
            if isinstance(obj, h5py.Dataset) and not _is_scale(obj):
                datasets.append(obj)
        if not datasets:
            raise InputError(f"{path}: not a slipsweep result file (no field datasets)")
        rank = {n: i for i, n in enumerate(FIELD_ORDER)}
        datasets.sort(key=lambda d: (rank.get(d.name[1:], len(rank)), d.name))
        ref = next((d for d in datasets if d.name == "/outcome"), datasets[0])
        self.shape = tuple(ref.shape)
        self.fields = {}
        for d in datasets:
            if tuple(d.shape) == self.shape and d.dtype.kind in "uif":
                fld = Field(d)
                self.fields[fld.name] = fld
        self.axes = []
        for i, n in enumerate(self.shape):
            scale = None
            try:
                if len(ref.dims[i]) > 0:
                    scale = ref.dims[i][0]
            except Exception:  # noqa: BLE001
                scale = None
            if scale is None:
                self.axes.append(Axis(f"dim{i}", np.arange(n), "1", f"index along dimension {i}"))
                continue
            name = scale.name.rsplit("/", 1)[-1]
            values = np.asarray(scale[()], dtype=np.float64).reshape(-1)
            if len(values) != n:
                raise InputError(f"{path}: coordinate '{name}' has {len(values)} values "
                                 f"but dimension {i} has {n}")
            units0, long0 = PARAMS.get(name, ("", name))
            self.axes.append(Axis(name, values, attr_str(scale, "units", units0),
                                  attr_str(scale, "long_name", long0)))

    def close(self):
        self.file.close()

    def axis_index(self, name):
        for i, a in enumerate(self.axes):
            if a.name == name:
                return i
        return None

    def axis_names(self):
        return ", ".join(a.name for a in self.axes) or "(none)"

    def model_summary(self, exclude=()):
        """'m = 80 kg, l0 = 1 m, ...' for the fixed model parameters of the sweep JSON."""
        parts = []
        for name in MODEL_PARAM_ORDER:
            if name in exclude or name not in self.model:
                continue
            if name == "gamma_td" and "gamma_td_deg" in exclude:
                continue
            v = self.model[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            units = PARAMS[name][0]
            if name == "gamma_td":
                parts.append(f"gamma_td = {format_value(math.degrees(v), 'degree')}")
            else:
                parts.append(f"{name} = {format_value(float(v), units)}")
        return ", ".join(parts)


def open_result(path):
    return Result(path)


# --- trace and return-map files ---------------------------------------------------------------

TRACE_COLUMNS = ["t", "x", "y", "vx", "vy", "phase", "leg_length", "grf_x", "grf_y", "foot_x"]
TRACE_REQUIRED = ["t", "x", "y", "phase"]
MODEL_ATTRS = ["m", "l0", "g", "k", "c", "tau", "gamma_td", "energy", "apex_height"]


def _convert_attr(text):
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "\"'":
        return text[1:-1]
    try:
        return float(text)
    except ValueError:
        return text


def read_attrs(f, text_keys=()):
    """All root attributes: numbers as float, `text_keys` and non-numbers as str."""
    attrs = {}
    for key in f.attrs:
        v = None if key in text_keys else attr_float(f, key)
        attrs[key] = v if v is not None else attr_str(f, key)
    return attrs


def load_trace(path):
    """A trace (HDF5 or CSV) as (columns: dict name -> float array, attrs: dict)."""
    check_input_file(path)
    if is_hdf5(path):
        return _load_trace_h5(path)
    return _load_trace_csv(path)


def _load_trace_h5(path):
    with open_hdf5(path, KIND_TRACE) as f:
        require_kind(f, path, KIND_TRACE)
        attrs = read_attrs(f, text_keys=("kind", "outcome", "reason"))
        cols = {}
        for name in TRACE_COLUMNS:
            if name in f and isinstance(f[name], h5py.Dataset):
                cols[name] = np.asarray(f[name][()], dtype=np.float64).reshape(-1)
    return _check_trace(path, cols, attrs)


def _load_trace_csv(path):
    try:
        with open(path, "r", encoding="utf-8") as fh:
            text = fh.read()
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a slipsweep trace file (neither HDF5 nor a text CSV)") \
            from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None
    attrs = {}
    lines = text.splitlines()
    header_at = None
    for i, line in enumerate(lines):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:].strip()
            if "=" in body:
                key, value = body.split("=", 1)
                attrs[key.strip()] = _convert_attr(value)
            continue
        header_at = i
        break
    kind = attrs.get("kind")
    header = [h.strip() for h in lines[header_at].split(",")] if header_at is not None else []
    if kind is not None and kind != KIND_TRACE:
        hint = SCRIPT_FOR_KIND.get(kind)
        hint = f"; plot it with {hint}" if hint else ""
        raise InputError(f"{path}: is a {kind} file, not a {KIND_TRACE} file{hint}")
    if not all(c in header for c in TRACE_REQUIRED):
        raise InputError(f"{path}: not a slipsweep trace file (no '# kind = {KIND_TRACE}' line "
                         f"and no header line {','.join(TRACE_COLUMNS)})")
    body = "\n".join(lines[header_at + 1:])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            table = np.genfromtxt(io.StringIO(body), delimiter=",", dtype=np.float64,
                                  comments="#", invalid_raise=True, ndmin=2) \
                if body.strip() else np.zeros((0, len(header)))
    except ValueError as exc:
        raise InputError(f"{path}: malformed trace CSV: {one_line(exc)}") from None
    if table.size and table.shape[1] != len(header):
        raise InputError(f"{path}: malformed trace CSV: {table.shape[1]} columns, "
                         f"header has {len(header)}")
    cols = {name: table[:, j].copy() for j, name in enumerate(header) if name in TRACE_COLUMNS}
    return _check_trace(path, cols, attrs)


def _check_trace(path, cols, attrs):
    missing = [c for c in TRACE_REQUIRED if c not in cols]
    if missing:
        raise InputError(f"{path}: slipsweep trace without column(s) {', '.join(missing)}")
    n = len(cols["t"])
    for name, v in cols.items():
        if len(v) != n:
            raise InputError(f"{path}: trace column '{name}' has {len(v)} samples, t has {n}")
    if n < 2:
        raise InputError(f"{path}: trace has {n} sample(s); nothing to plot")
    for name in ("vx", "vy", "leg_length", "grf_x", "grf_y", "foot_x"):
        cols.setdefault(name, np.full(n, np.nan))
    return cols, attrs


def load_returnmap(path):
    """A return map as (columns: dict, attrs: dict)."""
    with open_hdf5(path, KIND_RETURNMAP) as f:
        require_kind(f, path, KIND_RETURNMAP)
        attrs = read_attrs(f, text_keys=("kind",))
        cols = {}
        for name in ("apex_height_in", "apex_height_out", "apex_speed_out"):
            if name in f and isinstance(f[name], h5py.Dataset):
                cols[name] = np.asarray(f[name][()], dtype=np.float64).reshape(-1)
    for name in ("apex_height_in", "apex_height_out"):
        if name not in cols:
            raise InputError(f"{path}: slipsweep returnmap without dataset '{name}'")
    n = len(cols["apex_height_in"])
    for name, v in cols.items():
        if len(v) != n:
            raise InputError(f"{path}: returnmap dataset '{name}' has {len(v)} values, "
                             f"apex_height_in has {n}")
    if n == 0:
        raise InputError(f"{path}: returnmap has no samples")
    cols.setdefault("apex_speed_out", np.full(n, np.nan))
    return cols, attrs


def model_title(attrs):
    """'k = 20000 N m-1, gamma_td = 22° (alpha0 = 68°), E = 1860 J, y0 = 1 m' from file attributes."""
    parts = []
    k = attrs.get("k")
    if isinstance(k, float):
        parts.append(f"k = {format_value(k, 'N m-1')}")
    gtd = attrs.get("gamma_td")
    if isinstance(gtd, float):
        deg = math.degrees(gtd)
        parts.append(f"$\\gamma_{{td}}$ = {format_value(deg, 'degree')} "
                     f"($\\alpha_0$ = {format_value(90.0 - deg, 'degree')})")
    for key, sym, units in (("energy", "E", "J"), ("apex_height", "$y_0$", "m"),
                            ("m", "m", "kg"), ("l0", "$l_0$", "m")):
        v = attrs.get(key)
        if isinstance(v, float):
            parts.append(f"{sym} = {format_value(v, units)}")
    for key, sym, units in (("c", "c", "N s m-1"), ("tau", "$\\tau$", "N m")):
        v = attrs.get(key)
        if isinstance(v, float) and v != 0.0:
            parts.append(f"{sym} = {format_value(v, units)}")
    return ", ".join(parts)
