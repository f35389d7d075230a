#!/usr/bin/env python3
"""`slipsweep fixedpoints` end to end: the file read back with xarray (named dimensions, the
Seyfarth cell's fixed points), bit-identical across thread counts, the apex_height axis
dropped with a note, bad input (exit 2, one line, no output), SIGINT (exit 130, no file) and
plot_stability.py on it.

Usage: test_fixedpoints_cli.py SLIPSWEEP_BINARY
"""

import json
import os
import subprocess

import testlib

np, xr = testlib.require("numpy", "xarray")

ANALYSIS = os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "analysis")

SWEEP = {
    "name": "fp_small",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "c": 0, "tau": 0, "energy": 1860},
    "axes": [{"param": "k", "values": [15000, 20000]},
             {"param": "gamma_td_deg", "values": [22, 30]},
             {"param": "apex_height", "values": [1.0, 1.1]}],
    "fixed_points": {"max_fixed_points": 3},
}


class FixedPointsCommand(testlib.TempDirCase):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.sweep = os.path.join(cls.dir, "fp.json")
        s = dict(SWEEP, output=os.path.join(cls.dir, "fp.h5"))
        with open(cls.sweep, "w") as f:
            json.dump(s, f)
        cls.r1 = testlib.slipsweep("fixedpoints", cls.sweep, "--threads", 1, "--quiet")
        cls.default = os.path.join(cls.dir, "fp_fixedpoints.h5")
        cls.r2 = testlib.slipsweep("fixedpoints", cls.sweep, "--threads", 2, "--quiet", "-o", os.path.join(cls.dir, "t2.h5"))

    def test_default_output_and_note(self):
        self.assert_ok(self.r1)
        self.assertTrue(os.path.isfile(self.default), self.r1.stdout)
        self.assertIn("apex_height axis is dropped", self.r1.stderr)

    def test_thread_count_does_not_change_the_file(self):
        self.assert_ok(self.r2)
        with open(self.default, "rb") as a, open(self.path("t2.h5"), "rb") as b:
            self.assertEqual(a.read(), b.read())

    def test_xarray_layout_and_values(self):
        ds = xr.open_dataset(self.default, mask_and_scale=False)
        self.assertEqual(dict(ds.sizes), {"k": 2, "gamma_td_deg": 2, "fixed_point": 3, "multiplier": 2})
        self.assertNotIn("start_apex_height", ds.variables)
        self.assertEqual(ds["fixed_point_multiplier_real"].dims, ("k", "gamma_td_deg", "fixed_point", "multiplier"))
        self.assertEqual(ds["fixed_point_count"].dtype, np.uint8)
        self.assertEqual(ds["steps"].dtype, np.uint64)
        cell = ds.sel(k=20000.0, gamma_td_deg=22.0)
        # docs/model.md: stable near 0.937 m, unstable near 1.43 m (1e-8 agreement with an
        # independent integrator is tests/test_fixedpoints.cpp's job)
        self.assertEqual(int(cell.fixed_point_count), 2)
        y = cell.fixed_point_apex_height.values
        self.assertAlmostEqual(y[0], 0.937, delta=1e-3)
        self.assertAlmostEqual(y[1], 1.43, delta=5e-3)
        self.assertTrue(np.isnan(y[2]))
        self.assertEqual(list(cell.fixed_point_stable.values), [1, 0, 255])
        mre, mim = cell.fixed_point_multiplier_real.values, cell.fixed_point_multiplier_imag.values
        self.assertTrue(np.all(np.isnan(mre[:, 1])))  # 1-D map: one multiplier
        self.assertEqual(list(mim[:2, 0]), [0.0, 0.0])
        np.testing.assert_allclose(cell.fixed_point_spectral_radius.values[:2], np.abs(mre[:2, 0]))
        # speed from the energy at the fixed point
        v = cell.fixed_point_apex_speed.values[:2]
        np.testing.assert_allclose(v, np.sqrt(2 * (1860 / 80 - 9.81 * y[:2])), rtol=1e-12)
        self.assertTrue(np.all(ds.steps.values > 0))
        self.assertTrue(np.all(ds.fixed_point_map_dimension.values == 1))
        summary = json.loads(ds.attrs["summary"])
        self.assertEqual(summary["cells"], 4)
        self.assertEqual(summary["rk4_steps"], int(ds.steps.values.sum()))
        self.assertEqual(json.loads(ds.attrs["sweep"])["name"], "fp_small")
        self.assertEqual(ds.attrs["dropped_axes"], "apex_height")
        ds.close()

    def test_existing_output_needs_force(self):
        r = testlib.slipsweep("fixedpoints", self.sweep, "-o", self.path("t2.h5"), "--quiet")
        self.assert_input_error(r, "exists", "--force")

    def test_resume_is_refused(self):
        r = testlib.slipsweep("fixedpoints", self.sweep, "-o", self.path("new.h5"), "--resume")
        self.assert_input_error(r, "--resume")
        self.assertFalse(os.path.exists(self.path("new.h5")))

    def test_bad_option_block(self):
        bad = self.path("bad.json")
        with open(bad, "w") as f:
            json.dump(dict(SWEEP, fixed_points={"samples": 1}), f)
        r = testlib.slipsweep("fixedpoints", bad, "-o", self.path("bad.h5"))
        self.assert_input_error(r, "fixed_points.samples", "samples = 1: must be >= 2")
        self.assertFalse(os.path.exists(self.path("bad.h5")))
        with open(bad, "w") as f:
            json.dump(dict(SWEEP, fixed_points={"sample": 100}), f)
        r = testlib.slipsweep("fixedpoints", bad, "-o", self.path("bad.h5"))
        self.assert_input_error(r, "fixed_points", "unknown key 'sample'")

    def test_interrupt_writes_nothing(self):
        import signal
        import time
        big = self.path("big.json")
        with open(big, "w") as f:
            json.dump(dict(SWEEP, model=dict(SWEEP["model"], apex_height=1.0),
                           axes=[{"param": "k", "linspace": [10000, 30000, 40]},
                                 {"param": "gamma_td_deg", "linspace": [18, 28, 40]}]), f)
        out = self.path("big.h5")
        p = testlib.slipsweep_popen("fixedpoints", big, "-o", out, "--threads", 1)
        time.sleep(1.0)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=300)
        self.assertEqual(p.returncode, 130, err)
        self.assertIn("no atlas written", err)
        self.assertFalse(os.path.exists(out))
        self.assertFalse(os.path.exists(out + ".tmp"))

    def test_plot_stability(self):
        out, stats = self.path("atlas.png"), self.path("atlas.json")
        r = testlib.run([testlib.PYTHON, os.path.join(ANALYSIS, "plot_stability.py"), self.default, "-o", out,
                         "--angle-of-attack", "--stats-json", stats])
        self.assert_ok(r)
        self.assertTrue(os.path.getsize(out) > 0)
        with open(stats) as f:
            counts = json.load(f)
        ds = xr.open_dataset(self.default, mask_and_scale=False)
        summary = json.loads(ds.attrs["summary"])
        ds.close()
        self.assertEqual(counts["cells_with_stable_fixed_point"], summary["with_stable_fixed_point"])
        self.assertEqual(counts["cells_with_only_unstable_fixed_points"], summary["only_unstable_fixed_points"])
        self.assertEqual(counts["cells_without_fixed_point"], summary["without_fixed_point"])
        r = testlib.run([testlib.PYTHON, os.path.join(ANALYSIS, "plot_stability.py"), self.sweep, "-o", out])
        self.assert_input_error(r, "not an HDF5 file")


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY")
