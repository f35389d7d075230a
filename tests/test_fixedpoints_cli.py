#!/usr/bin/env python3
"""`slipsweep fixedpoints` end to end: the file read back with xarray (named dimensions, the
Seyfarth cell's fixed points), bit-identical across thread counts, the apex_height axis
dropped with a note, bad input (exit 2, one line, no output), plot_stability.py on it; and the
result-file protocol it shares with `slipsweep run`: SIGINT/SIGTERM stop at a chunk boundary
(exit 130/143, a resumable OUT.partial that `status` reads), --resume gives the file of an
uninterrupted run byte for byte, shards merged (both merge forms) equal the single atlas byte
for byte, and the refusals (resume without a partial file, a basin partial file, missing,
mixed or incomplete shards) are one line, exit 2, and write nothing.

Usage: test_fixedpoints_cli.py SLIPSWEEP_BINARY
"""

import filecmp
import json
import os
import signal
import subprocess
import time

import testlib
import test_resume  # Resume.wait_until_open: signal only once the run holds its file

np, xr, h5py = testlib.require("numpy", "xarray", "h5py")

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

    def test_gait_per_fixed_point(self):
        """The gait fields per fixed point: NaN exactly where no fixed point is kept, and at the
        stable fixed point of the Seyfarth cell the basin run's gait of the cell that settles
        on it (its last stride starts within periodic_tol of the fixed point)."""
        gait = ["peak_grf", "stance_time", "flight_time", "duty_factor", "stride_length",
                "max_leg_compression", "liftoff_angle", "average_speed"]
        basin = self.path("basin.h5")
        self.assert_ok(testlib.slipsweep("run", self.sweep, "-o", basin, "--quiet"))
        ds = xr.open_dataset(self.default, mask_and_scale=False)
        found = ~np.isnan(ds.fixed_point_apex_height.values)
        for name in gait:
            values = ds["fixed_point_" + name].values
            self.assertEqual(ds["fixed_point_" + name].dims, ("k", "gamma_td_deg", "fixed_point"))
            np.testing.assert_array_equal(np.isnan(values), ~found, err_msg=name)
        atlas = ds.sel(k=20000.0, gamma_td_deg=22.0)
        with xr.open_dataset(basin, mask_and_scale=False) as b:
            run = b.sel(k=20000.0, gamma_td_deg=22.0, start_apex_height=1.0)
            self.assertEqual(int(run.outcome), 0)  # periodic, at the stable fixed point
            self.assertAlmostEqual(float(run.apex_height), float(atlas.fixed_point_apex_height[0]), delta=1e-8)
            for name in gait:
                self.assertAlmostEqual(float(run[name]), float(atlas["fixed_point_" + name][0]), delta=1e-6, msg=name)
        # a passive period-1 gait lifts off at the touchdown angle (docs/model.md)
        self.assertAlmostEqual(float(atlas.fixed_point_liftoff_angle[0]), 22.0, delta=1e-6)
        ds.close()

    def test_existing_output_needs_force(self):
        r = testlib.slipsweep("fixedpoints", self.sweep, "-o", self.path("t2.h5"), "--quiet")
        self.assert_input_error(r, "exists", "--force")

    def test_resume_without_partial_is_refused(self):
        r = testlib.slipsweep("fixedpoints", self.sweep, "-o", self.path("new.h5"), "--resume")
        self.assert_input_error(r, "new.h5.partial", "nothing to resume")
        self.assertFalse(os.path.exists(self.path("new.h5")))

    def test_bad_option_block(self):
        bad = self.path("bad.json")
        with open(bad, "w") as f:
            json.dump(dict(SWEEP, fixed_points={"samples": 1}), f)
        r = testlib.slipsweep("fixedpoints", bad, "-o", self.path("bad.h5"))
        self.assert_input_error(r, "fixed_points.samples", "samples = 1: must be in 2..1000000")
        self.assertFalse(os.path.exists(self.path("bad.h5")))
        with open(bad, "w") as f:
            json.dump(dict(SWEEP, fixed_points={"sample": 100}), f)
        r = testlib.slipsweep("fixedpoints", bad, "-o", self.path("bad.h5"))
        self.assert_input_error(r, "fixed_points", "unknown key 'sample'")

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

    def test_plot_stability_facets(self):
        """Panels titled with their value and units; a 17-value facet axis shows every 2nd value."""
        sweep = self.path("facets.json")
        k = [15000 + 1000 * i for i in range(17)]
        with open(sweep, "w") as f:
            json.dump(dict(SWEEP, name="facets", model=dict(SWEEP["model"], apex_height=1.0), axes=[{"param": "k", "values": k},
                                                       {"param": "gamma_td_deg", "values": [21, 22, 23]}]), f)
        atlas = self.path("facets.h5")
        self.assert_ok(testlib.slipsweep("fixedpoints", sweep, "-o", atlas, "--quiet"))
        out, stats = self.path("facets.png"), self.path("facets.json.stats")
        r = testlib.run([testlib.PYTHON, os.path.join(ANALYSIS, "plot_stability.py"), atlas, "-o", out,
                         "--facet", "k", "--stats-json", stats])
        self.assert_ok(r)
        with open(stats) as f:
            st = json.load(f)
        self.assertEqual(st["facet_step"], 2)
        self.assertEqual(st["panel_titles"], [f"k = {v} N m-1" for v in k[0::2]])


# 400 cells (7 chunks of 60, 40) at dt 1e-4: about a second at one thread with the batched strides,
# several chunks to interrupt between (signals wait a quarter of the one-thread run).
QUICK = {
    "name": "fp_quick",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "c": 0, "tau": 0, "energy": 1860, "apex_height": 1.0},
    "axes": [{"param": "k", "linspace": [10000, 30000, 20]},
             {"param": "gamma_td_deg", "linspace": [18, 28, 20]}],
    "integrator": {"dt": 1e-4},
    "fixed_points": {"max_fixed_points": 3},
}
UNITS = 7


def same_bytes(a, b):
    return filecmp.cmp(a, b, shallow=False)


class AtlasProtocol(testlib.TempDirCase):
    """The partial-file protocol of `run`, on the atlas: interrupt, resume, status, shards, merge."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.sweep = os.path.join(cls.dir, "quick.json")
        with open(cls.sweep, "w") as f:
            json.dump(dict(QUICK, output=os.path.join(cls.dir, "quick.h5")), f)
        cls.single = os.path.join(cls.dir, "single.h5")
        t0 = time.monotonic()
        cls.r1 = testlib.slipsweep("fixedpoints", cls.sweep, "-o", cls.single, "--threads", 1, "--quiet")
        cls.seconds_1 = time.monotonic() - t0  # the whole atlas at one thread, start-up included
        cls.two = os.path.join(cls.dir, "two.h5")
        cls.r2 = testlib.slipsweep("fixedpoints", cls.sweep, "-o", cls.two, "--threads", 2, "--quiet")

    def interrupt(self, out, sig, threads, delay=None):
        """Start the atlas, signal it `delay` s (default: a quarter of the one-thread atlas)
        after it holds its partial file open."""
        if delay is None:
            delay = 0.25 * self.seconds_1
        p = testlib.slipsweep_popen("fixedpoints", self.sweep, "-o", out, "--quiet", "--threads", threads,
                                    "--checkpoint-seconds", "0.05")
        test_resume.Resume.wait_until_open(p, out + ".partial")
        time.sleep(delay)
        p.send_signal(sig)
        _, err = p.communicate(timeout=600)
        return p.returncode, err

    def test_single_run_and_threads(self):
        self.assert_ok(self.r1)
        self.assert_ok(self.r2)
        self.assertTrue(same_bytes(self.single, self.two), "1 and 2 threads give different files")
        self.assertFalse(os.path.exists(self.single + ".partial"))
        st = testlib.slipsweep("status", self.single)
        self.assert_ok(st)
        self.assertIn("stability atlas of sweep 'fp_quick', 400 of 400 cells done (100.0%), "
                      f"{UNITS} of {UNITS} chunks, complete", st.stdout)
        with h5py.File(self.single, "r") as f:
            self.assertEqual(list(f["progress/done"][()]), [1] * UNITS)
            self.assertEqual(int(f.attrs["complete"]), 1)
            summary = json.loads(f.attrs["summary"])
            count, stable = f["fixed_point_count"][()], f["fixed_point_stable"][()]
            # The summary counts what the datasets hold.
            self.assertEqual(summary["cells"], 400)
            self.assertEqual(summary["with_stable_fixed_point"], int(np.sum(np.any(stable == 1, axis=-1))))
            self.assertEqual(summary["without_fixed_point"], int(np.sum(count == 0)))
            self.assertEqual(summary["rk4_steps"], int(f["steps"][()].sum()))
            self.assertGreater(summary["with_stable_fixed_point"], 0)

    def test_interrupt_and_resume(self):
        """SIGINT at one thread, then SIGTERM of the resumed run at two, then a last resume:
        the file equals the uninterrupted run byte for byte."""
        out = self.path("resumed.h5")
        code, err = self.interrupt(out, signal.SIGINT, 1)
        self.assertEqual(code, 130, err)
        self.assertIn(f"resume with: slipsweep fixedpoints {self.sweep} -o {out} --resume", err)
        self.assertFalse(os.path.exists(out))
        partial = out + ".partial"
        st = testlib.slipsweep("status", out)
        self.assert_ok(st)
        self.assertIn("stability atlas of sweep 'fp_quick'", st.stdout)
        self.assertIn("incomplete (resume with slipsweep fixedpoints SWEEP --resume)", st.stdout)
        with h5py.File(partial, "r") as f:
            done = f["progress/done"][()]
            count = f["fixed_point_count"][()].reshape(-1)
            height = f["fixed_point_apex_height"][()].reshape(400, 3)
        self.assertLess(int(done.sum()), UNITS)
        with h5py.File(self.single, "r") as f:
            ref_count = f["fixed_point_count"][()].reshape(-1)
            ref_height = f["fixed_point_apex_height"][()].reshape(400, 3)
        # Chunks of 60 cells (3 rows of 20): done chunks hold the reference, the others the fill value.
        for u in range(UNITS):
            cells = slice(60 * u, min(400, 60 * (u + 1)))
            if done[u]:
                self.assertTrue(np.array_equal(count[cells], ref_count[cells]))
                self.assertTrue(np.array_equal(height[cells], ref_height[cells], equal_nan=True))
            else:
                self.assertTrue(np.all(count[cells] == 255))
        # The resumed run, stopped again (SIGTERM), then finished.
        p = testlib.slipsweep_popen("fixedpoints", self.sweep, "-o", out, "--quiet", "--threads", 2, "--resume",
                                    "--checkpoint-seconds", "0.05")
        test_resume.Resume.wait_until_open(p, partial)
        time.sleep(0.1)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=600)
        self.assertIn(p.returncode, (0, 143), err)  # a fast machine may finish the rest first
        if p.returncode == 143:
            r = testlib.slipsweep("fixedpoints", self.sweep, "-o", out, "--quiet", "--resume")
            self.assert_ok(r)
            self.assertIn("from earlier ones", r.stdout)
        self.assertFalse(os.path.exists(partial))
        self.assertTrue(same_bytes(out, self.single), "the resumed atlas differs from the uninterrupted one")

    def test_resume_refusals(self):
        # A basin run's file is not an atlas to continue (a complete basin file as the partial file).
        basin = self.path("basin.h5")
        self.assert_ok(testlib.slipsweep("run", self.sweep, "-o", self.path("basin_run.h5"), "--quiet"))
        os.rename(self.path("basin_run.h5"), basin + ".partial")
        r = testlib.slipsweep("fixedpoints", self.sweep, "-o", basin, "--resume")
        self.assert_input_error(r, basin + ".partial", "holds basin results, not a stability atlas")
        self.assertFalse(os.path.exists(basin))
        # Another sweep's partial atlas.
        out = self.path("other.h5")
        code, err = self.interrupt(out, signal.SIGINT, 1)
        self.assertEqual(code, 130, err)
        other = self.path("other.json")
        doc = json.loads(json.dumps(QUICK))
        doc["axes"][0]["linspace"][1] = 31000
        with open(other, "w") as f:
            json.dump(doc, f)
        r = testlib.slipsweep("fixedpoints", other, "-o", out, "--resume")
        self.assert_input_error(r, "written for a different sweep", "31000")
        # Nor is a partial atlas continued by a basin run.
        r = testlib.slipsweep("run", self.sweep, "-o", out, "--resume")
        self.assert_input_error(r, "holds a stability atlas, not basin results", "slipsweep fixedpoints")
        # Starting over needs --force.
        r = testlib.slipsweep("fixedpoints", self.sweep, "-o", out)
        self.assert_input_error(r, "an interrupted run exists", "--resume", "--force")
        self.assertFalse(os.path.exists(out))

    def test_disk_full_stops_then_resumes(self):
        """A disk that fills up (a 64 MiB tmpfs, as root; skipped where it cannot be mounted)
        stops the atlas at a checkpoint with exit 1 and one line; --resume once space is free
        gives the uninterrupted atlas byte for byte."""
        with self.small_disk() as fs:
            out = os.path.join(fs, "atlas.h5")
            p = testlib.slipsweep_popen("fixedpoints", self.sweep, "-o", out, "--quiet", "--threads", 1,
                                        "--checkpoint-seconds", "0.02")
            test_resume.Resume.wait_until_open(p, out + ".partial")
            self.fill_disk(fs)
            _, err = p.communicate(timeout=300)
            self.assertEqual(p.returncode, 1, err)
            self.assertEqual(len(err.strip().splitlines()), 1, err)
            self.assertIn("nearly full", err)
            self.assertIn(f"resume with: slipsweep fixedpoints {self.sweep} -o {out} --resume", err)
            self.assertFalse(os.path.exists(out))
            st = testlib.slipsweep("status", out)
            self.assertIn("incomplete", st.stdout)
            self.free_disk(fs)
            self.assert_ok(testlib.slipsweep("fixedpoints", self.sweep, "-o", out, "--quiet", "--resume"))
            self.assertTrue(same_bytes(out, self.single), "the resumed atlas differs from the uninterrupted one")

    def shards(self, out, n, threads=1):
        paths = []
        for i in range(n):
            r = testlib.slipsweep("fixedpoints", self.sweep, "--shard", f"{i}/{n}", "-o", out, "--quiet",
                                  "--threads", threads)
            self.assert_ok(r)
            paths.append(f"{out[:-3]}.shard-{i}-of-{n}.h5")
            self.assertTrue(os.path.exists(paths[-1]), r.stdout)
        return paths

    def test_shards_merge(self):
        out = self.path("sharded.h5")
        paths = self.shards(out, 3, threads=2)
        st = testlib.slipsweep("status", paths[1])
        self.assertIn("stability atlas of sweep 'fp_quick', shard 1/3: 2 of its 2 chunks done", st.stdout)
        self.assertIn("complete", st.stdout)
        r = testlib.slipsweep("merge", out, *reversed(paths))
        self.assert_ok(r)
        self.assertTrue(same_bytes(out, self.single), "merged atlas differs from the single run")
        # The --sweep form: the default output is the atlas's (the sweep's output + _fixedpoints).
        default = self.path("quick_fixedpoints.h5")
        dpaths = self.shards(default, 2)
        r = testlib.slipsweep("merge", "--sweep", self.sweep, "--shards", 2, "--fixedpoints")
        self.assert_ok(r)
        self.assertTrue(same_bytes(default, self.single))

    def test_merge_refusals(self):
        out = self.path("refused.h5")
        paths = self.shards(out, 3)
        self.assert_input_error(testlib.slipsweep("merge", out, paths[0], paths[2]), "shard 1 of 3 is missing")
        self.assert_input_error(testlib.slipsweep("merge", "--sweep", self.sweep, "--shards", 4, "--fixedpoints",
                                                  "-o", out),
                                "shard 0 of 4 is missing", f"slipsweep fixedpoints {self.sweep} --shard 0/4 -o {out}")
        # Basin shards of the same sweep do not mix with atlas shards.
        basin = self.path("basin_shards.h5")
        bpaths = []
        for i in range(3):
            r = testlib.slipsweep("run", self.sweep, "--shard", f"{i}/3", "-o", basin, "--quiet")
            self.assert_ok(r)
            bpaths.append(f"{basin[:-3]}.shard-{i}-of-3.h5")
        self.assert_input_error(testlib.slipsweep("merge", out, paths[0], paths[1], bpaths[2]),
                                "a shard of a stability atlas", "a shard of basin results",
                                "different computations")
        self.assert_input_error(testlib.slipsweep("merge", "--fixedpoints", out, *bpaths),
                                "not a shard of slipsweep fixedpoints")
        # An incomplete shard: stopped early, its .partial named with the resume command.
        code, err = self.interrupt_shard(out, 1, 3)
        self.assertEqual(code, 143, err)
        self.assert_input_error(testlib.slipsweep("merge", "--sweep", self.sweep, "--shards", 3, "--fixedpoints",
                                                      "-o", out),
                                "shard 1/3 is incomplete",
                                f"slipsweep fixedpoints {self.sweep} --shard 1/3 -o {out} --resume")
        self.assertFalse(os.path.exists(out))
        self.assertFalse(os.path.exists(out + ".tmp"))

    def interrupt_shard(self, out, i, n):
        shard = f"{out[:-3]}.shard-{i}-of-{n}.h5"
        os.remove(shard)
        p = testlib.slipsweep_popen("fixedpoints", self.sweep, "--shard", f"{i}/{n}", "-o", out, "--quiet",
                                    "--threads", 1, "--checkpoint-seconds", "0.05")
        test_resume.Resume.wait_until_open(p, shard + ".partial")
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=600)
        return p.returncode, err


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY")
