#!/usr/bin/env python3
"""Open a slipsweep result file with xarray (netCDF4 engine) and check the layout.

Usage: xarray_open.py FILE

FILE is written by the C++ test case "[xarray-fixture]" of tests/test_h5_output.cpp: the sweep
k = 15000, 20000, 25000 N/m x gamma_td_deg = 18, 20, 22, 24, 26 degree in chunks of 4 cells
(work units [0,4) [4,5) [5,9) [9,10) [10,14) [14,15)), every unit written except [9,10), so
cell (k index 1, gamma index 4) was never computed. Written cells hold a known function of the
flat C-order index f (the same table as the C++ test):
    reason = f % 9, outcome = class of that reason, period = f % 5, strides = 1000 + 3 f,
    apex_height = 0.5 + 0.001 f, apex_speed = -2 + 0.25 f, steps = 2^40 + 7 f,
    every further field i of the table: i + 0.001 f (float64), 1000 i + f (integers).
The fields, their types and units are read from the field table of docs/file-format.md (which
tests/test_fields_doc.cpp checks against include/slipsweep/fields.hpp).

Exit codes: 0 pass, 1 a check failed, 77 xarray or netCDF4 missing (ctest reports "skipped").
"""

import json
import sys

import testlib

np, xr, _ = testlib.require("numpy", "xarray", "netCDF4")  # netCDF4: the engine

OUTCOME_OF_REASON = [0, 1, 1, 1, 2, 2, 2, 3, 0]  # periodic | 3 falls | 3 diverging | invalid | converging
K = [15000.0, 20000.0, 25000.0]
GAMMA = [18.0, 20.0, 22.0, 24.0, 26.0]
MISSING_FLAT = 9  # (1, 4)

RAW = {  # stored type: (raw dtype, raw missing value; None: NaN)
    "uint8": (np.uint8, 255),
    "uint32": (np.uint32, 2**32 - 1),
    "uint64": (np.uint64, 2**64 - 1),
    "float64": (np.float64, None),
}


FIELDS = {name: (units,) + RAW[stored] for name, stored, units in testlib.result_fields()}
NAMED = ["outcome", "reason", "period", "strides", "apex_height", "apex_speed", "steps"]

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def expected(name, f):
    if name not in NAMED:  # the synthetic value of every later field (tests/support/synthetic.hpp)
        i = list(FIELDS).index(name)
        return i + 0.001 * f if FIELDS[name][1] == np.float64 else 1000 * i + f
    return {
        "outcome": OUTCOME_OF_REASON[f % 9],
        "reason": f % 9,
        "period": f % 5,
        "strides": 1000 + 3 * f,
        "apex_height": 0.5 + 0.001 * f,
        "apex_speed": -2.0 + 0.25 * f,
        "steps": 2**40 + 7 * f,
    }[name]


def main(path):
    ds = xr.open_dataset(path, engine="netcdf4")
    check(dict(ds.sizes) == {"k": 3, "gamma_td_deg": 5}, f"dims {dict(ds.sizes)}")
    check(set(ds.coords) == {"k", "gamma_td_deg"},
          f"coords {list(ds.coords)}")
    check(ds["k"].values.tolist() == K, f"k values {ds['k'].values}")
    check(ds["gamma_td_deg"].values.tolist() == GAMMA, f"gamma values {ds['gamma_td_deg'].values}")
    check(ds["k"].dtype == np.float64 and ds["gamma_td_deg"].dtype == np.float64, "coordinate dtypes")
    check(ds["k"].attrs.get("units") == "N m-1", f"k units {ds['k'].attrs}")
    check(ds["k"].attrs.get("long_name") == "leg stiffness", f"k long_name {ds['k'].attrs}")
    check(ds["gamma_td_deg"].attrs.get("units") == "degree", f"gamma units {ds['gamma_td_deg'].attrs}")
    check(ds["gamma_td_deg"].attrs.get("long_name") == "touchdown leg angle from vertical (degrees)",
          f"gamma long_name {ds['gamma_td_deg'].attrs}")
    check(ds.attrs.get("Conventions") == "CF-1.8", f"Conventions {ds.attrs.get('Conventions')}")
    check(ds.attrs.get("title") == "h5_plane", f"title {ds.attrs.get('title')}")
    check(int(ds.attrs.get("complete", -1)) == 1, f"complete {ds.attrs.get('complete')}")
    # The summary is computed by the writer from the stored cells (all but the missing one).
    summary = json.loads(ds.attrs.get("summary", "{}"))
    cells = [f for f in range(15) if f != MISSING_FLAT]
    counts = {n: sum(1 for f in cells if expected("outcome", f) == i)
              for i, n in enumerate(["periodic", "fall", "diverging", "invalid"])}
    check(summary == {"cells": 14, "outcome_counts": counts, "rk4_steps": sum(expected("steps", f) for f in cells)},
          f"summary {summary}")

    check(list(FIELDS)[:len(NAMED)] == NAMED, f"the first fields {list(FIELDS)[:len(NAMED)]}")
    check(set(ds.data_vars) == set(FIELDS), f"data variables {sorted(ds.data_vars)}")
    check(ds["outcome"].attrs.get("flag_meanings") == "periodic fall diverging invalid",
          f"outcome flag_meanings {ds['outcome'].attrs}")
    check(list(ds["outcome"].attrs.get("flag_values", [])) == [0, 1, 2, 3], "outcome flag_values")
    check(ds["reason"].attrs.get("flag_meanings") ==
          "periodic flight_ground stance_ground backward budget unbounded stance_timeout no_start converging",
          f"reason flag_meanings {ds['reason'].attrs}")
    check(list(ds["reason"].attrs.get("flag_values", [])) == list(range(9)), "reason flag_values")

    for name, (units, raw_dtype, raw_missing) in FIELDS.items():
        var = ds[name]
        check(var.dims == ("k", "gamma_td_deg"), f"{name} dims {var.dims}")
        check(var.attrs.get("units") == units, f"{name} units {var.attrs.get('units')}")
        check(bool(var.attrs.get("long_name")), f"{name} long_name")
        check(np.dtype(var.encoding.get("dtype")) == np.dtype(raw_dtype),
              f"{name} stored dtype {var.encoding.get('dtype')}")
        values = var.values.reshape(-1)  # decoded: missing cells are NaN
        for f in range(15):
            if f == MISSING_FLAT:
                check(np.isnan(values[f]), f"{name}[{f}] = {values[f]}, expected missing (NaN)")
            else:
                check(values[f] == expected(name, f), f"{name}[{f}] = {values[f]}, expected {expected(name, f)}")
    # The raw fill value is what the README documents as "missing".
    raw = xr.open_dataset(path, engine="netcdf4", mask_and_scale=False)
    for name, (_, raw_dtype, raw_missing) in FIELDS.items():
        v = raw[name].values.reshape(-1)
        check(v.dtype == np.dtype(raw_dtype), f"raw {name} dtype {v.dtype}")
        if raw_missing is None:
            check(np.isnan(v[MISSING_FLAT]) and np.isnan(raw[name].attrs.get("_FillValue")),
                  f"raw {name} missing value")
        else:
            check(int(v[MISSING_FLAT]) == raw_missing and int(raw[name].attrs.get("_FillValue")) == raw_missing,
                  f"raw {name}[{MISSING_FLAT}] = {v[MISSING_FLAT]}, _FillValue {raw[name].attrs.get('_FillValue')}")
    raw.close()
    ds.close()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1])
    if failures:
        print(f"{len(failures)} check(s) failed")
        sys.exit(1)
    print("xarray_open: all checks passed")
