"""Opening slipsweep HDF5 files and reading their self-description: the `kind` of a file,
string and number attributes (variable- or fixed-length strings), and the units and
long_name of a dataset.

Import only after slipsweep_env.require_packages().
"""

import os

import numpy as np
import h5py

from slipsweep_cli import InputError, one_line

KIND_RESULT = "slipsweep result"
KIND_TRACE = "slipsweep trace"
KIND_RETURNMAP = "slipsweep returnmap"
KIND_ATLAS = "slipsweep fixedpoints"  # the stability atlas (docs/file-format.md)
SCRIPT_FOR_KIND = {KIND_RESULT: "plot_basin.py", KIND_TRACE: "plot_trajectory.py",
                   KIND_RETURNMAP: "plot_return_map.py", KIND_ATLAS: "plot_stability.py"}
PARTIAL_SUFFIX = ".partial"  # `slipsweep run -o OUT` writes OUT.partial until the sweep is done


def check_input_file(path):
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory, not a file")
    if not os.access(path, os.R_OK):
        raise InputError(f"{path}: permission denied")


def partial_instead(path):
    """PATH.partial when PATH does not exist but PATH.partial does (an interrupted or running
    sweep), else None."""
    if os.path.exists(path) or path.endswith(PARTIAL_SUFFIX):
        return None
    partial = path + PARTIAL_SUFFIX
    return partial if os.path.isfile(partial) else None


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


def attr_array(obj, name):
    """A numeric attribute as a 1-D array, or None."""
    try:
        if name not in obj.attrs:
            return None
        return np.asarray(obj.attrs[name]).reshape(-1)
    except (OSError, KeyError, TypeError, ValueError):
        return None


def dataset_name(dset):
    return dset.name.rsplit("/", 1)[-1]


def describe(dset):
    """(units, long_name) of a dataset from its attributes ('' and the name when absent)."""
    return attr_str(dset, "units", ""), attr_str(dset, "long_name", dataset_name(dset))


def datasets_in_order(group):
    """The datasets of a group: in link creation order when the group tracks it, else the
    flag datasets (CF flag_meanings) first, then the others, each by name."""
    items = [(n, o) for n, o in group.items() if isinstance(o, h5py.Dataset)]
    try:
        if group.id.get_create_plist().get_link_creation_order():
            return [o for _, o in items]  # h5py iterates in creation order then
    except Exception:  # noqa: BLE001
        pass
    return [o for _, o in sorted(items, key=lambda it: ("flag_meanings" not in it[1].attrs,
                                                        it[0]))]


def is_scale(dset):
    try:
        return bool(h5py.h5ds.is_scale(dset.id))
    except Exception:  # noqa: BLE001
        return attr_str(dset, "CLASS") == "DIMENSION_SCALE"


def file_kind(f):
    """The kind of a slipsweep HDF5 file: KIND_RESULT/TRACE/RETURNMAP/ATLAS, another string, or None."""
    kind = attr_str(f, "kind")
    if kind:
        return kind
    if "sweep" in f.attrs:
        return KIND_RESULT
    return None


def wrong_kind(path, found, kind):
    hint = SCRIPT_FOR_KIND.get(found)
    hint = f"; plot it with {hint}" if hint else ""
    return InputError(f"{path}: is a {found} file, not a {kind} file{hint}")


def require_kind(f, path, kind):
    found = file_kind(f)
    if found == kind:
        return
    if found is None:
        what = "'sweep'" if kind == KIND_RESULT else f"'kind' = \"{kind}\""
        raise InputError(f"{path}: not a {kind} file (no {what} root attribute)")
    raise wrong_kind(path, found, kind)
