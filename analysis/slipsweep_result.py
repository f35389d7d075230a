"""Reading a result file of `slipsweep run` (complete or `.partial`) from its own
description: the fields are the datasets that carry dimension scales, each with its
`units`, `long_name` and `_FillValue`; the flag fields (outcome, reason, ...) name their
values with CF `flag_values` / `flag_meanings`; the axes are the dimension scales attached
to the fields, with their `units` and `long_name`. Nothing here lists the fields, the
outcome or reason names, or their units: a file with another field or another reason reads
the same way.

Import only after slipsweep_env.require_packages().
"""

import json
import math
import os

import numpy as np

import slipsweep_hdf5 as h5
from slipsweep_cli import InputError
from slipsweep_figure import format_value, label

# Units of the sweep-JSON model parameters, in the order titles show them. The file stores
# the fixed parameters as bare numbers inside the `sweep` attribute; a swept parameter's
# units come from its coordinate. A parameter not listed here is shown without units.
MODEL_UNITS = {"m": "kg", "l0": "m", "g": "m s-2", "k": "N m-1", "c": "N s m-1", "tau": "N m",
               "gamma_td": "rad", "gamma_td_deg": "degree", "energy": "J", "apex_height": "m"}
# Coordinates stored under another name than their model parameter (the field apex_height
# has the plain name).
COORDINATE_OF_PARAM = {"apex_height": "start_apex_height"}


class Axis:
    """A coordinate of the sweep: a dimension scale with its units and long_name."""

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
    """One field dataset of a result file, described by its attributes."""

    def __init__(self, dset, path=None):
        self.dset = dset
        self.name = h5.dataset_name(dset)
        self.dtype = dset.dtype
        self.units, self.long_name = h5.describe(dset)
        fv = h5.attr_array(dset, "_FillValue")
        self.fill = fv[0].item() if fv is not None and fv.size else default_fill(self.dtype)
        meanings = h5.attr_str(dset, "flag_meanings")
        self.categories = meanings.split() if meanings and meanings.split() else None
        self.flag_values = None
        if self.categories:
            values = h5.attr_array(dset, "flag_values")
            try:
                values = [int(v) for v in values] if values is not None else None
            except (TypeError, ValueError):
                values = None
            # CF: flag_values[i] is the value of flag_meanings[i]; without them, 0..n-1. Names
            # and values that do not pair up would put a wrong name on some cells: refused.
            if values is not None and len(values) != len(self.categories):
                raise InputError(f"{path or 'the file'}: '{self.name}' has {len(self.categories)} names in "
                                 f"flag_meanings but {len(values)} flag_values; they must pair up")
            self.flag_values = values if values is not None else list(range(len(self.categories)))

    @property
    def categorical(self):
        return self.categories is not None

    def flag_value(self, meaning):
        """The stored value of a flag meaning, or None."""
        if not self.categorical or meaning not in self.categories:
            return None
        return self.flag_values[self.categories.index(meaning)]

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


def attached_scales(dset):
    """The dimension scale attached to each dimension of a dataset (None where there is none)."""
    out = []
    for i in range(dset.ndim):
        try:
            out.append(dset.dims[i][0] if len(dset.dims[i]) > 0 else None)
        except Exception:  # noqa: BLE001
            out.append(None)
    return out


class Result:
    """A slipsweep result file (complete or .partial)."""

    def __init__(self, path):
        self.path = path
        self.file = h5.open_hdf5(path, h5.KIND_RESULT)
        try:
            self._load()
        except Exception:
            self.file.close()
            raise

    def _load(self):
        f, path = self.file, self.path
        h5.require_kind(f, path, h5.KIND_RESULT)
        text = h5.attr_str(f, "sweep", "")
        try:
            self.sweep = json.loads(text)
            if not isinstance(self.sweep, dict):
                raise ValueError("not an object")
        except (ValueError, RecursionError):  # RecursionError: nested too deep
            raise InputError(f"{path}: not a slipsweep result file "
                             "(its 'sweep' attribute is not a JSON object)") from None
        model = self.sweep.get("model", {})
        self.model = model if isinstance(model, dict) else {}
        self.title = h5.attr_str(f, "title") or self.sweep.get("name") or os.path.basename(path)
        complete = h5.attr_float(f, "complete")
        self.complete = None if complete is None else bool(complete)

        # The fields: numeric datasets over the same attached scales. When datasets differ,
        # the set of scales most of them share wins (the first in order on a tie).
        groups, order = {}, []
        for d in h5.datasets_in_order(f):
            if h5.is_scale(d) or d.dtype.kind not in "uif":
                continue
            scales = attached_scales(d)
            key = (tuple(d.shape), tuple(s.name if s is not None else None for s in scales))
            if key not in groups:
                groups[key] = (scales, [])
                order.append(key)
            groups[key][1].append(d)
        if not groups:
            raise InputError(f"{path}: not a slipsweep result file (no field datasets)")
        key = max(order, key=lambda k: (len(groups[k][1]), -order.index(k)))
        scales, datasets = groups[key]
        self.shape = key[0]
        self.fields = {}
        for d in datasets:
            fld = Field(d, path)
            self.fields[fld.name] = fld
        self.axes = []
        for i, (n, scale) in enumerate(zip(self.shape, scales)):
            if scale is None:
                self.axes.append(Axis(f"dim{i}", np.arange(n), "1", f"index along dimension {i}"))
                continue
            name = h5.dataset_name(scale)
            values = np.asarray(scale[()], dtype=np.float64).reshape(-1)
            if len(values) != n:
                raise InputError(f"{path}: coordinate '{name}' has {len(values)} values "
                                 f"but dimension {i} has {n}")
            units, long_name = h5.describe(scale)
            self.axes.append(Axis(name, values, units, long_name))

    def close(self):
        self.file.close()

    def axis_index(self, name):
        for i, a in enumerate(self.axes):
            if a.name == name:
                return i
        return None

    def axis_names(self):
        return ", ".join(a.name for a in self.axes) or "(none)"

    def field_names(self):
        return ", ".join(self.fields) or "(none)"

    def periodic_flag(self):
        """(field, value) of the flag that marks periodic cells: the 'periodic' meaning of
        the outcome field (or of another flag field), or None."""
        candidates = ([self.fields["outcome"]] if "outcome" in self.fields else []) + \
            [f for n, f in self.fields.items() if n != "outcome"]
        for fld in candidates:
            v = fld.flag_value("periodic")
            if v is not None:
                return fld, v
        return None

    def model_summary(self, exclude=()):
        """'m = 80 kg, l0 = 1 m, ...' for the fixed model parameters of the sweep JSON."""
        exclude = set(exclude)
        exclude |= {p for p, c in COORDINATE_OF_PARAM.items() if c in exclude}
        if "gamma_td_deg" in exclude or "gamma_td" in exclude:
            exclude |= {"gamma_td", "gamma_td_deg"}
        names = [n for n in MODEL_UNITS if n in self.model] + \
            [n for n in self.model if n not in MODEL_UNITS]
        parts = []
        for name in names:
            v = self.model[name]
            if name in exclude or isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if name == "gamma_td":
                parts.append(f"gamma_td = {format_value(math.degrees(v), 'degree')}")
            else:
                parts.append(f"{name} = {format_value(float(v), MODEL_UNITS.get(name, ''))}")
        return ", ".join(parts)

    def describe(self):
        """Lines listing the axes and fields as the file describes them (--list-fields)."""
        lines = [f"{self.path}: {self.title}, "
                 f"{'complete' if self.complete else 'incomplete'}, shape "
                 f"{' x '.join(map(str, self.shape)) or '(single run)'}"]
        for a in self.axes:
            lo, hi = (a.values.min(), a.values.max()) if len(a) else (math.nan, math.nan)
            lines.append(f"  axis  {a.name}: {len(a)} values in [{format_value(lo, a.units)}, "
                         f"{format_value(hi, a.units)}] ({a.long_name})")
        for fld in self.fields.values():
            what = (f"flags {' '.join(f'{v}={c}' for v, c in zip(fld.flag_values, fld.categories))}"
                    if fld.categorical else f"units {fld.units or '(none)'}")
            lines.append(f"  field {fld.name} ({fld.dtype}): {fld.long_name}; {what}")
        return lines


def open_result(path):
    return Result(path)
