"""Reading the single-run files: traces of `slipsweep trace` (HDF5 or CSV) and apex return
maps of `slipsweep returnmap` (HDF5). Every 1-D dataset (CSV column) is read with its
`units` and `long_name`; the root attributes (model parameters, outcome, ...) as numbers or
strings. The scripts need a few columns by name and say so when one is missing.

Import only after slipsweep_env.require_packages().
"""

import io
import math
import warnings

import numpy as np

import slipsweep_hdf5 as h5
from slipsweep_cli import InputError, one_line
from slipsweep_figure import format_value
from slipsweep_result import MODEL_UNITS

TRACE_REQUIRED = ["t", "x", "y", "phase"]
TRACE_OPTIONAL = ["vx", "vy", "leg_length", "grf_x", "grf_y", "foot_x"]  # NaN when absent
RETURNMAP_REQUIRED = ["apex_height_in", "apex_height_out"]
RETURNMAP_OPTIONAL = ["apex_speed_out"]


class Series:
    """Equal-length columns (name -> float array), their (units, long_name), root attributes."""

    def __init__(self, cols, meta, attrs):
        self.cols, self.meta, self.attrs = cols, meta, attrs

    def __getitem__(self, name):
        return self.cols[name]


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
        v = None if key in text_keys else h5.attr_float(f, key)
        attrs[key] = v if v is not None else h5.attr_str(f, key)
    return attrs


def _read_columns(f):
    """Every 1-D numeric dataset of the root group, as float, with (units, long_name)."""
    cols, meta = {}, {}
    for d in h5.datasets_in_order(f):
        if d.ndim == 1 and d.dtype.kind in "uif":
            name = h5.dataset_name(d)
            cols[name] = np.asarray(d[()], dtype=np.float64)
            meta[name] = h5.describe(d)
    return cols, meta


def _check_lengths(path, cols, first, what):
    n = len(cols[first])
    for name, v in cols.items():
        if len(v) != n:
            raise InputError(f"{path}: {what} '{name}' has {len(v)} values, {first} has {n}")
    return n


def load_trace(path):
    """A trace (HDF5 or CSV) as a Series."""
    h5.check_input_file(path)
    if h5.is_hdf5(path):
        with h5.open_hdf5(path, h5.KIND_TRACE) as f:
            h5.require_kind(f, path, h5.KIND_TRACE)
            attrs = read_attrs(f, text_keys=("kind", "outcome", "reason", "cell"))
            cols, meta = _read_columns(f)
    else:
        cols, meta, attrs = _load_trace_csv(path)
    missing = [c for c in TRACE_REQUIRED if c not in cols]
    if missing:
        raise InputError(f"{path}: slipsweep trace without column(s) {', '.join(missing)}")
    n = _check_lengths(path, cols, "t", "trace column")
    if n < 2:
        raise InputError(f"{path}: trace has {n} sample(s); nothing to plot")
    for name in TRACE_OPTIONAL:
        cols.setdefault(name, np.full(n, np.nan))
    return Series(cols, meta, attrs)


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
    if kind is not None and kind != h5.KIND_TRACE:
        raise h5.wrong_kind(path, kind, h5.KIND_TRACE)
    if not all(c in header for c in TRACE_REQUIRED):
        raise InputError(f"{path}: not a slipsweep trace file (no '# kind = {h5.KIND_TRACE}' "
                         f"line and no header line with {','.join(TRACE_REQUIRED)})")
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
    cols = {name: table[:, j].copy() for j, name in enumerate(header) if name}
    return cols, {}, attrs


def load_returnmap(path):
    """A return map as a Series."""
    with h5.open_hdf5(path, h5.KIND_RETURNMAP) as f:
        h5.require_kind(f, path, h5.KIND_RETURNMAP)
        attrs = read_attrs(f, text_keys=("kind", "cell"))
        cols, meta = _read_columns(f)
    for name in RETURNMAP_REQUIRED:
        if name not in cols:
            raise InputError(f"{path}: slipsweep returnmap without dataset '{name}'")
    n = _check_lengths(path, cols, "apex_height_in", "returnmap dataset")
    if n == 0:
        raise InputError(f"{path}: returnmap has no samples")
    for name in RETURNMAP_OPTIONAL:
        cols.setdefault(name, np.full(n, np.nan))
    return Series(cols, meta, attrs)


def model_title(attrs):
    """'k = 20000 N m-1, gamma_td = 22° (alpha0 = 68°), E = 1860 J, y0 = 1 m' from file attributes."""
    parts = []
    k = attrs.get("k")
    if isinstance(k, float):
        parts.append(f"k = {format_value(k, MODEL_UNITS['k'])}")
    gtd = attrs.get("gamma_td")
    if isinstance(gtd, float):
        deg = math.degrees(gtd)
        parts.append(f"$\\gamma_{{td}}$ = {format_value(deg, 'degree')} "
                     f"($\\alpha_0$ = {format_value(90.0 - deg, 'degree')})")
    for key, sym in (("energy", "E"), ("apex_height", "$y_0$"), ("m", "m"), ("l0", "$l_0$")):
        v = attrs.get(key)
        if isinstance(v, float):
            parts.append(f"{sym} = {format_value(v, MODEL_UNITS[key])}")
    for key, sym in (("c", "c"), ("tau", "$\\tau$")):
        v = attrs.get(key)
        if isinstance(v, float) and v != 0.0:
            parts.append(f"{sym} = {format_value(v, MODEL_UNITS[key])}")
    return ", ".join(parts)
