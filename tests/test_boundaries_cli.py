#!/usr/bin/env python3
"""`slipsweep boundaries` end to end: the CSV's exact columns and the report line, the HDF5
result file (one cell per row, the records in slots along `boundary` with a count, the branches
along `branch_point`, the sweep and version as attributes) with the same records, the same
file at 1 and 2 threads, shards merged to the single run's bytes, status, an existing output
refused without --force, and bad input (exit 2, one line, no output).

Usage: test_boundaries_cli.py SLIPSWEEP_BINARY
"""

import csv
import json
import os

import testlib

np, h5py = testlib.require("numpy", "h5py")

SWEEP = {
    "name": "bnd_small",
    "model": {"m": 80, "l0": 1.0, "g": 9.81, "c": 0, "tau": 0, "energy": 1784.8, "apex_height": 1.0},
    "axes": [{"param": "k", "values": [20000, 30000]},
             {"param": "gamma_td_deg", "linspace": [10, 40, 31]}],
}
COLUMNS = ["k", "param", "value", "kind", "apex_height", "apex_speed", "multiplier_real", "multiplier_imag",
           "stable_side"]


class BoundariesCommand(testlib.TempDirCase):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.sweep = os.path.join(cls.dir, "bnd.json")
        with open(cls.sweep, "w") as f:
            json.dump(dict(SWEEP, output=os.path.join(cls.dir, "bnd.h5")), f)
        cls.csv = testlib.slipsweep("boundaries", cls.sweep, "-o", os.path.join(cls.dir, "b.csv"), "--quiet",
                                    "--threads", 1)
        cls.h5 = testlib.slipsweep("boundaries", cls.sweep, "--quiet", "--threads", 2)

    def test_csv_columns_and_report(self):
        self.assert_ok(self.csv)
        self.assertIn("k = 20000: stable for gamma_td_deg in [21.1464, 23.6945] (flip .. fold)", self.csv.stdout)
        self.assertIn("k = 30000: stable for gamma_td_deg in [17.1223, 19.4662] (flip .. fold)", self.csv.stdout)
        with open(self.path("b.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(rows[0], COLUMNS)
        self.assertEqual([(r[0], r[1], r[3], r[8]) for r in rows[1:]],
                         [("20000", "gamma_td_deg", "flip", "above"), ("20000", "gamma_td_deg", "fold", "below"),
                          ("30000", "gamma_td_deg", "flip", "above"), ("30000", "gamma_td_deg", "fold", "below")])
        # a flip has multiplier -1, a fold +1
        self.assertAlmostEqual(float(rows[1][6]), -1.0, places=6)
        self.assertAlmostEqual(float(rows[2][6]), 1.0, places=5)

    def test_h5_same_records_and_attributes(self):
        self.assert_ok(self.h5)
        path = self.path("bnd_boundaries.h5")
        with open(self.path("b.csv")) as f:
            rows = list(csv.reader(f))[1:]
        with h5py.File(path, "r") as f:
            text = lambda v: v.decode() if isinstance(v, bytes) else v
            self.assertEqual(text(f.attrs["kind"]), "slipsweep boundaries")
            self.assertEqual(text(f.attrs["param"]), "gamma_td_deg")
            self.assertEqual(json.loads(text(f.attrs["sweep"]))["axes"][1]["param"], "gamma_td_deg")
            self.assertTrue(text(f.attrs["slipsweep_version"]))
            self.assertEqual(list(f["k"][()]), [20000, 30000])
            counts = f["boundary_count"][()]
            self.assertEqual(list(counts), [2, 2])
            kinds = text(f["kind"].attrs["flag_meanings"]).split()
            for name in ("value", "kind", "apex_height", "apex_speed", "multiplier_real", "multiplier_imag",
                         "stable_side"):
                self.assertEqual(f[name].shape[0], 2, name)
            # the same bits at 1 and 2 threads (CSV %.17g round-trips), the unused slots NaN / 255
            value = f["value"][()]
            np.testing.assert_array_equal(value[:, :2].reshape(-1), [float(r[2]) for r in rows])
            self.assertTrue(np.isnan(value[:, 2:]).all())
            self.assertEqual([kinds[k] for k in f["kind"][()][:, :2].reshape(-1)], [r[3] for r in rows])
            self.assertTrue((f["kind"][()][:, 2:] == 255).all())
            sides = text(f["stable_side"].attrs["flag_meanings"]).split()
            self.assertEqual([sides[k] for k in f["stable_side"][()][:, :2].reshape(-1)], [r[8] for r in rows])
            self.assertEqual(list(f["interval_count"][()]), [1, 1])
            np.testing.assert_array_equal(f["stable_lo"][()][:, 0], value[:, 0])
            branch = f["branch"][()]
            self.assertGreater(int((branch[0] != 255).sum()), 10)
            self.assertEqual(int((branch[0] != 255).sum()), int(f["branch_point_count"][0]))
            stable = f["branch_stable"][()][0] == 1
            p = f["branch_param"][()][0][stable]
            self.assertGreaterEqual(p.min(), float(rows[0][2]) - 1e-9)
            self.assertLessEqual(p.max(), float(rows[1][2]) + 1e-9)
            self.assertEqual(json.loads(text(f.attrs["summary"]))["boundaries"], 4)

    def test_shards_merge_to_the_single_run(self):
        self.assert_ok(self.h5)
        single = self.path("bnd_boundaries.h5")
        out = self.path("sharded.h5")
        for i in range(2):
            r = testlib.slipsweep("boundaries", self.sweep, "-o", out, "--shard", f"{i}/2", "--quiet",
                                  "--threads", 1 + i)
            self.assert_ok(r)
        st = testlib.slipsweep("status", self.path("sharded.shard-0-of-2.h5"))
        self.assert_ok(st)
        self.assertIn("stability boundaries of sweep 'bnd_small', shard 0/2: 1 of its 1 chunks done", st.stdout)
        self.assert_ok(testlib.slipsweep("merge", "--sweep", self.sweep, "--shards", 2, "--boundaries", "-o", out))
        with open(single, "rb") as a, open(out, "rb") as b:
            self.assertEqual(a.read(), b.read())
        st = testlib.slipsweep("status", out)
        self.assert_ok(st)
        self.assertIn("stability boundaries of sweep 'bnd_small', 2 of 2 cells done", st.stdout)
        # shards of boundaries are not an atlas's
        self.assert_input_error(testlib.slipsweep("merge", "--sweep", self.sweep, "--shards", 2, "--fixedpoints",
                                                  "-o", out, "--force"), "not a shard of slipsweep fixedpoints")
        self.assert_input_error(testlib.slipsweep("boundaries", self.sweep, "-o", self.path("s.csv"), "--shard",
                                                  "0/2"), "--shard")

    def test_plots(self):
        self.assert_ok(self.h5)
        plot = os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "analysis", "plot_boundaries.py")
        path = self.path("bnd_boundaries.h5")
        atlas = self.path("atlas.h5")
        self.assert_ok(testlib.slipsweep("fixedpoints", self.sweep, "-o", atlas, "--quiet"))
        r = testlib.run([testlib.sys.executable, plot, path, "-o", self.path("row.png"), "--row", "1",
                         "--stats-json", self.path("row.json")])
        self.assert_ok(r)
        with open(self.path("row.json")) as f:
            self.assertEqual(json.load(f), {"row": 1, "boundaries": 2})
        r = testlib.run([testlib.sys.executable, plot, path, "-o", self.path("plane.png"), "--atlas", atlas,
                         "--stats-json", self.path("plane.json")])
        self.assert_ok(r)
        with open(self.path("plane.json")) as f:
            stats = json.load(f)
        self.assertEqual((stats["flip"], stats["fold"], stats["graze"]), (2, 2, 0))
        self.assertGreater(os.path.getsize(self.path("plane.png")), 1000)
        self.assert_input_error(testlib.run([testlib.sys.executable, plot, path, "-o", self.path("x.png"),
                                             "--row", "7"]), "--row 7")

    def test_existence_limits_in_csv_and_h5(self):
        # At 5 m/s the band leaves gamma_td_deg [36, 40] between k = 6300 and 6600 (tests/
        # test_boundaries.cpp checks the limit against the reference flip).
        sweep = self.path("exist.json")
        with open(sweep, "w") as f:
            json.dump(dict(SWEEP, axes=[{"param": "k", "values": [6000, 6300, 6600, 7000]},
                                        {"param": "gamma_td_deg", "linspace": [36, 40, 17]}]), f)
        out_csv, out_h5 = self.path("exist.csv"), self.path("exist.h5")
        self.assert_ok(testlib.slipsweep("boundaries", sweep, "-o", out_csv, "--quiet"))
        with open(out_csv) as f:
            rows = list(csv.reader(f))
        self.assertEqual(rows[0], COLUMNS)
        limits = [r for r in rows[1:] if r[3] == "existence"]
        self.assertEqual(len(limits), 1)
        k, param, value, kind, y, vx, mr, mi, side = limits[0]
        self.assertEqual((param, side), ("k", "above"))
        self.assertEqual(k, value)
        self.assertTrue(6300 < float(value) < 6600)
        self.assertTrue(all(v == "nan" for v in (y, vx, mr, mi)))
        self.assertEqual(rows[-1], limits[0])  # after the boundary records
        # the HDF5 result file holds the rows, and its summary the limit: the CSV's bits, the report's
        r = testlib.slipsweep("boundaries", sweep, "-o", out_h5, "--quiet", "--force")
        self.assert_ok(r)
        self.assertIn(f"k: a stable interval of gamma_td_deg exists above k = {float(value):.9g}", r.stdout)
        with h5py.File(out_h5, "r") as f:
            self.assertEqual(list(f["interval_count"][()] > 0), [False, False, True, True])
            summary = json.loads(f.attrs["summary"])
        self.assertEqual(summary["existence_limits"],
                         [{"value": float(value), "row_lo": 6300.0, "row_hi": 6600.0, "stable_above": True}])
        # shards (neither has the limit: each lacks rows) merge to the same bytes, the limit included
        shards = self.path("exist_sharded.h5")
        for i in range(2):
            self.assert_ok(testlib.slipsweep("boundaries", sweep, "-o", shards, "--shard", f"{i}/2", "--quiet"))
            with h5py.File(self.path(f"exist_sharded.shard-{i}-of-2.h5"), "r") as f:
                self.assertNotIn("existence_limits", json.loads(f.attrs.get("summary", "{}")))
        self.assert_ok(testlib.slipsweep("merge", "--sweep", sweep, "--shards", 2, "--boundaries", "-o", shards))
        with open(out_h5, "rb") as a, open(shards, "rb") as b:
            self.assertEqual(a.read(), b.read())
        # the plane's plot reads the limit back
        plot = os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "analysis", "plot_boundaries.py")
        r = testlib.run([testlib.sys.executable, plot, out_h5, "-o", self.path("exist.png"), "--stats-json",
                         self.path("exist.json.stats")])
        self.assert_ok(r)
        with open(self.path("exist.json.stats")) as f:
            self.assertEqual(json.load(f)["existence"], [float(value)])

    def test_existing_output_refused_without_force(self):
        out = self.path("exists.csv")
        with open(out, "w") as f:
            f.write("keep\n")
        self.assert_input_error(testlib.slipsweep("boundaries", self.sweep, "-o", out, "--quiet"), "exists", "--force")
        with open(out) as f:
            self.assertEqual(f.read(), "keep\n")

    def test_bad_input(self):
        bad = self.path("damped.json")
        with open(bad, "w") as f:
            model = {key: v for key, v in SWEEP["model"].items() if key != "c"}
            json.dump(dict(SWEEP, model=dict(model, k=20000, gamma_td_deg=22), axes=[{"param": "c", "values": [0, 5]}]), f)
        out = self.path("damped.csv")
        self.assert_input_error(testlib.slipsweep("boundaries", bad, "-o", out, "--quiet"), "mixes cells with c = tau = 0")
        self.assertFalse(os.path.exists(out))
        self.assertFalse(os.path.exists(out + ".partial"))
        self.assert_input_error(testlib.slipsweep("boundaries", self.sweep, "-o", self.path("x.txt"), "--quiet"),
                                "unknown extension")
        self.assertFalse(os.path.exists(self.path("x.txt")))


if __name__ == "__main__":
    testlib.main("SLIPSWEEP_BINARY")
