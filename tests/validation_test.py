#!/usr/bin/python3
"""Tests of tools/validation.py (docs/validation.md).

  Arithmetic: the confidence intervals, the core-annulus ratio, the verdicts, Eq. (3), the
    probe set (with and without the case's probe window), and the table's null-model columns
    (counting noise or physics from the probe-runs' noise_dominated flags, "not significant"
    where no peak or band passed its test, absent dominant_hz / cluster_frequency_hz read as not
    significant) and the prose they give, on numbers written here; no server.
  TinyValidationThroughLocalService: `run --local-service` with the small e2e riser at two gas
    velocities x 2 seeds on a real riser-server and two riser-workers, then `doc` into a scratch
    folder: every table row, figure and convergence row is there, and `riser analyze` on the
    stored probe signals reproduces each run's /clusters. Needs RISER_CLI_BIN, RISER_SERVER_BIN,
    RISER_WORKER_BIN (ctest sets them) or a build in RISER_BIN_DIR (default <source>/build).

Run: /usr/bin/python3 tests/validation_test.py [Arithmetic|TinyValidationThroughLocalService]
"""

import json
import math
import os
import shutil
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.environ.get("RISER_SOURCE_DIR", os.path.dirname(HERE))
TOOL = os.path.join(SOURCE_DIR, "tools", "validation.py")
PYTHON = "/usr/bin/python3"
sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))
import validation as val  # noqa: E402
from speed_accuracy_test import ToolThroughServiceCase, kill_listed  # noqa: E402

# The small riser of tests/e2e_test.cpp, 0.6 s so that the probe signals hold ~66 samples.
SMALL = ["grid.nx=10", "grid.ny=30", "geometry.height_m=0.3", "time.end_s=0.6",
         "time.averaging_start_s=0.1", "output.snapshot_interval_s=0.1"]


def synthetic_point(flags, dominant, wavelet_hz=None):
    """A sweep point of runs over the probes "p0", "p1", ...: flags[r][k] is run r's
    noise_dominated for probe k, dominant[r][k] its Welch dominant frequency (None: not
    significant), wavelet_hz the same for the wavelet band (default: none)."""
    runs = []
    for r, fl in enumerate(flags):
        run = {"clusters": {}, "spectra": {}, "wavelet": {}, "probes": {}}
        for k, f in enumerate(fl):
            n = f"p{k}"
            run["clusters"][n] = {"count": 3.0, "noise_dominated": float(f),
                                  "frequency_hz": 4.0 + k, "null_frequency_hz": 4.5 + k}
            run["spectra"][n] = {"dominant_hz": dominant[r][k], "pg_dominant_hz": None}
            hz = wavelet_hz[r][k] if wavelet_hz else None
            run["wavelet"][n] = {"hz": hz, "has_band": hz is not None, "level": 2 if hz else 0,
                                 "band": [16.64, 33.28] if hz else [math.nan] * 2}
        runs.append(run)
    return {"ug": 4.9, "runs": runs}


class Arithmetic(unittest.TestCase):

    def test_confidence_interval_is_student_t_of_the_seed_mean(self):
        # Values 1, 2, 3: mean 2, sample std 1, t(0.975, 2) = 4.303 -> half-width 4.303 / sqrt(3)
        # = 2.4843.
        n, m, h, sd = val.ci([1.0, 2.0, 3.0])
        self.assertEqual((n, m, sd), (3, 2.0, 1.0))
        self.assertAlmostEqual(h, 4.303 / math.sqrt(3), places=12)
        # One value has no interval; NaNs are left out.
        n, m, h, _ = val.ci([5.0, float("nan")])
        self.assertEqual((n, m), (1, 5.0))
        self.assertTrue(math.isnan(h))

    def test_core_annulus_ratio_of_a_known_field(self):
        import numpy as np
        # A 0.08 m wide riser, 12 rows: eps_s 0.02 within 4 mm of each wall (the outer 5%),
        # 0.03 in a ring from 10.5 to 13.5 mm off each wall, 0.01 elsewhere. Over the upper two
        # thirds the wall / centre ratio is 2 exactly, on 40 columns (dx = 2 mm: two wall
        # columns) and on 60 (dx = 4/3 mm: three), since the regions are in metres; the densest
        # place is the ring, 3 times the centre, at its first cell centre (11 mm on 40 columns,
        # 11.33 mm on 60). The bottom third is made denser at the centre, which must not count.
        for nx, ring_x in ((40, 0.011), (60, 0.011333)):
            ny = 12
            x = (np.arange(nx) + 0.5) * 0.08 / nx
            y = (np.arange(ny) + 0.5) / ny
            off = np.minimum(x, 0.08 - x)
            row = np.where(off < 0.004, 0.02, np.where((off > 0.0105) & (off < 0.0135), 0.03, 0.01))
            m = np.tile(row, (ny, 1))
            m[np.ix_(y <= y[-1] / 3, np.abs(x - 0.04) < 0.008)] = 0.5
            run = {"mean": {"eps_s": m}, "y": y, "x": x}
            self.assertAlmostEqual(val.region_ratio(run, "eps_s"), 2.0, places=14)
            ratio, where = val.densest_off_centre(run)
            self.assertAlmostEqual(ratio, 3.0, places=14)
            self.assertAlmostEqual(where, ring_x, places=4)

    def test_verdicts_read_the_interval_against_the_range(self):
        self.assertEqual(val.verdict((3, 0.09, 0.005, 0), 7, 11, 100), "inside")
        self.assertEqual(val.verdict((3, 0.05, 0.01, 0), 7, 11, 100), "below")
        self.assertEqual(val.verdict((3, 0.06, 0.02, 0), 7, 11, 100), "overlaps")
        self.assertEqual(val.verdict((3, 0.2, 0.01, 0), 7, 11, 100), "above")

    def test_radial_distribution_is_eq3(self):
        # Eq. (3) at eps_s = 0.63 / 8: (1 - (1/8)^(1/3))^-1 = (1 - 0.5)^-1 = 2.
        self.assertAlmostEqual(val.g0_eq3(0.63 / 8), 2.0, places=12)

    def test_probe_set_lies_inside_the_riser_with_unique_names(self):
        ps = val.probe_set(0.08, 1.0, 40)
        names = [p[0] for p in ps]
        self.assertEqual(len(names), len(set(names)))
        self.assertEqual(len(ps), 18 + 11)
        for n, x, y in ps:
            self.assertTrue(0 < x < 0.08 and 0 < y < 1.0, (n, x, y))
        d = dict((n, (x, y)) for n, x, y in ps)
        self.assertEqual(d["wall_y30"], (0.001, 0.3))   # centre of the first of 40 cells
        self.assertEqual(d["width_x79_y50"], (0.079, 0.5))  # centre of the last cell

    def test_a_case_with_its_own_probes_gives_their_window_to_the_validation_set(self):
        d = tempfile.mkdtemp(prefix="val_case_")
        try:
            src = os.path.join(d, "c.textproto")
            with open(src, "w") as f:
                f.write('geometry { width_m: 0.08 height_m: 1 }\ngrid { nx: 40 ny: 150 }\n'
                        'probes { name: "a" x_m: 0.04 y_m: 0.5 width_m: 0.01 height_m: 0.02 }\n'
                        'probes { name: "b" x_m: 0.005 y_m: 0.5 width_m: 0.01 height_m: 0.02 }\n')
            dst = os.path.join(d, "out.textproto")
            win = val.write_case(src, dst, [])
            self.assertEqual(win, {"width_m": 0.01, "height_m": 0.02, "radius_m": 0.0,
                                   "averaging": ""})
            with open(dst) as f:
                text = f.read()
            self.assertNotIn('name: "a"', text)  # the case's own probes are replaced
            self.assertIn('probes { name: "wall_y50" x_m: 0.005 y_m: 0.5 width_m: 0.01 '
                          'height_m: 0.02 }', text)
            # Probes of different windows are refused: the set has one window.
            with open(src, "a") as f:
                f.write('probes { name: "c" x_m: 0.04 y_m: 0.3 radius_m: 0.004 }\n')
            with self.assertRaises(val.ValidationError) as e:
                val.write_case(src, dst, [])
            self.assertIn("different windows", str(e.exception))
        finally:
            shutil.rmtree(d)

    def test_probe_windows_lie_inside_the_riser_without_duplicates(self):
        # A 10 mm x 20 mm window in the 80 mm x 1 m riser: the wall window is flush with the wall
        # (x = 5 mm), lateral positions closer to a wall than 5 mm move in, and those that then
        # coincide with another probe (3 mm -> the wall probe; 77 and 79 mm -> 75 mm) go.
        win = {"width_m": 0.01, "height_m": 0.02, "radius_m": 0.0, "averaging": ""}
        ps = val.probe_set(0.08, 1.0, 40, win, 150)
        names = [n for n, _, _ in ps]
        self.assertEqual(len(names), len(set(names)))
        self.assertEqual(len({(x, y) for _, x, y in ps}), len(ps))
        for n, x, y in ps:
            self.assertTrue(0.005 - 1e-12 <= x <= 0.075 + 1e-12 and 0.01 <= y <= 0.99, (n, x, y))
        d = dict((n, (x, y)) for n, x, y in ps)
        self.assertEqual(d["wall_y50"], (0.005, 0.5))
        self.assertEqual(d["width_x75_y50"], (0.075, 0.5))
        self.assertNotIn("width_x03_y50", d)
        self.assertNotIn("width_x79_y50", d)
        self.assertEqual(len(ps), 18 + 9)


    # The table's null-model columns from synthetic numbers.

    def test_most_probe_runs_noise_dominated_reads_counting_noise(self):
        self.assertEqual(val.physics_or_noise([1, 1, 0]),
                         "counting noise (null reproduces it: 2 of 3 probe-runs noise-dominated)")
        # Half is not most: physics, distinguishable in the other half.
        self.assertEqual(val.physics_or_noise([1, 0]),
                         "physics (distinguishable from the null in 1 of 2)")
        self.assertEqual(val.physics_or_noise([0, 0, 0, 1]),
                         "physics (distinguishable from the null in 3 of 4)")
        self.assertTrue(val.physics_or_noise([]).startswith("n/a"))

    def test_noise_that_fails_only_the_temporal_test_is_named_so(self):
        # 3 of 4 probe-runs noise-dominated; two of them fail only the temporal test (their
        # counts vary above the floor), one the counting floor: no temporal structure.
        f = val.Flags([1, 1, 1, 0], ["no temporal structure: cluster frequency 5 Hz within 3 sd",
                                     "no temporal structure: cluster frequency 6 Hz within 3 sd",
                                     "counting noise: variance 1.2 x its Poisson floor (< 2)", ""])
        self.assertEqual(val.physics_or_noise(f),
                         "no temporal structure (null reproduces it: 3 of 4 probe-runs "
                         "noise-dominated, 2 of them above the counting floor)")
        f.reasons[1] = "counting noise: variance 1.1 x its Poisson floor (< 2)"
        self.assertEqual(val.physics_or_noise(f),
                         "counting noise (null reproduces it: 3 of 4 probe-runs noise-dominated)")
        # Groups that are both noise, for different reasons, give one verdict over both.
        g = val.Flags([1, 1], ["no temporal structure: x", "no temporal structure: y"])
        self.assertTrue(val.is_noise(val.physics_or_noise_groups([("a", f), ("b", g)])))
        self.assertNotIn(";", val.physics_or_noise_groups([("a", f), ("b", g)]))

    def test_groups_agreeing_give_one_verdict_and_disagreeing_each_their_own(self):
        self.assertEqual(val.physics_or_noise_groups([("centre", [1, 1]), ("wall", [1, 0, 1])]),
                         "counting noise (null reproduces it: 4 of 5 probe-runs noise-dominated)")
        self.assertEqual(val.physics_or_noise_groups([("centre", [0, 0]), ("wall", [1, 1])]),
                         "centre: physics (distinguishable from the null in 2 of 2); wall: "
                         "counting noise (null reproduces it: 2 of 2 probe-runs noise-dominated)")

    def test_spectral_rows_without_a_significant_peak_read_not_significant(self):
        self.assertEqual(val.spectral_verdict([("", [])]), "not significant")
        self.assertEqual(val.spectral_verdict([("Ug 4", []), ("Ug 8", [])]), "not significant")
        self.assertEqual(val.spectral_verdict([("Ug 4", [0]), ("Ug 8", [])]),
                         "Ug 4: physics (distinguishable from the null in 1 of 1); Ug 8: not "
                         "significant")

    def test_absent_dominant_frequencies_are_counted_and_left_out_of_the_mean(self):
        # Two runs x three probes; the peak is significant at 2 of the 6 probe-runs.
        p = synthetic_point([[1, 0, 1], [1, 1, 0]], [[None, 0.5, None], [None, None, 1.5]])
        self.assertEqual(val.significance_count(p, ["p0", "p1", "p2"], "dominant"), (2, 6))
        self.assertEqual(val.probe_values(p["runs"][0], "", ["p0", "p1", "p2"], "dominant"), [0.5])
        n, m, _, _ = val.averaged(p, "", ["p0", "p1", "p2"], "dominant")
        self.assertEqual((n, m), (2, 1.0))  # the per-run means 0.5 and 1.5
        # The verdict speaks of the significant probe-runs only (p1 of run 0, p2 of run 1: both
        # physics), not of the four noise-dominated ones without a peak.
        self.assertEqual(val.noise_flags(p, ["p0", "p1", "p2"], source="dominant"), [0, 0])
        self.assertEqual(val.noise_flags(p, ["p0", "p1", "p2"]), [1, 0, 1, 1, 1, 0])
        # Nowhere significant: no values, a NaN mean that fmt_ci shows as n/a, "not significant".
        q = synthetic_point([[1, 1]], [[None, None]])
        self.assertEqual(val.probe_values(q["runs"][0], "", ["p0", "p1"], "dominant"), [])
        self.assertEqual(val.fmt_ci(val.averaged(q, "", ["p0", "p1"], "dominant")), "n/a")
        self.assertEqual(val.spectral_verdict([("", val.noise_flags(q, ["p0", "p1"],
                                                                    source="dominant"))]),
                         "not significant")
        self.assertEqual(val.band_mode(q)[3:], (0, 0, 2))

    def test_the_wavelet_band_comes_from_the_probe_runs_with_a_band(self):
        p = synthetic_point([[1, 0, 1]], [[None] * 3], wavelet_hz=[[9.5, None, 12.0]])
        self.assertEqual(val.band_mode(p), (2, 16.64, 33.28, 2, 2, 3))
        self.assertEqual(val.significance_count(p, ["p0", "p1", "p2"], "wavelet"), (2, 3))
        self.assertEqual(val.spectral_verdict([("", val.noise_flags(p, ["p0", "p1", "p2"],
                                                                    source="wavelet"))]),
                         "counting noise (null reproduces it: 2 of 2 probe-runs noise-dominated)")

    def test_stored_spectrum_and_wavelet_without_significant_peak_read_as_none(self):
        import h5py
        import numpy as np
        d = tempfile.mkdtemp(prefix="val_h5_")
        try:
            path = os.path.join(d, "r.h5")
            with h5py.File(path, "w") as f:
                s = f.create_group("spectra/a")
                s["freq_hz"], s["psd"] = np.arange(4.0), np.ones(4)
                s["periodogram_freq_hz"], s["periodogram"] = np.arange(8.0), np.ones(8)
                s.attrs.update(peak_hz=2.0, peak_p=0.4, white_noise_psd=1.0,
                               dominant_significant=0, periodogram_peak_hz=3.0,
                               periodogram_peak_p=0.02, periodogram_dominant_significant=0)
                t = f.create_group("spectra/b")
                t["freq_hz"], t["psd"] = np.arange(4.0), np.ones(4)
                t.attrs.update(peak_hz=1.0, peak_p=1e-4, dominant_hz=1.0, dominant_significant=1)
                w = f.create_group("wavelet/a")
                w.attrs.update(levels=3, cluster_level=0, has_cluster_band=0)
                for j in (1, 2, 3):
                    w[f"detail_{j}"] = np.zeros(4)
                    w[f"detail_{j}"].attrs["band_hz"] = [2.0 ** -j, 2.0 ** (1 - j)]
                v = f.create_group("wavelet/b")
                v.attrs.update(levels=3, cluster_level=2, has_cluster_band=1,
                               cluster_frequency_hz=7.5)
                v["detail_2"] = np.zeros(4)
                v["detail_2"].attrs["band_hz"] = [0.25, 0.5]
            with h5py.File(path, "r") as f:
                sa_, sb = val.load_spectrum(f["spectra/a"]), val.load_spectrum(f["spectra/b"])
                wa, wb = val.load_wavelet(f["wavelet/a"]), val.load_wavelet(f["wavelet/b"])
            self.assertIsNone(sa_["dominant_hz"])
            self.assertIsNone(sa_["pg_dominant_hz"])
            self.assertEqual((sa_["peak_hz"], sa_["pg_peak_hz"]), (2.0, 3.0))
            self.assertEqual(sb["dominant_hz"], 1.0)
            self.assertNotIn("pg", sb)  # no periodogram stored: analyze fills it in
            self.assertEqual((wa["hz"], wa["has_band"], wa["level"]), (None, False, 0))
            self.assertTrue(all(math.isnan(b) for b in wa["band"]))
            self.assertEqual((wb["hz"], wb["has_band"], wb["level"], wb["band"]),
                             (7.5, True, 2, [0.25, 0.5]))
        finally:
            shutil.rmtree(d)

    def test_the_prose_says_the_null_reproduces_an_agreement_of_noise(self):
        noise = "counting noise (null reproduces it: 5 of 6 probe-runs noise-dominated)"
        rows = [("cluster frequency", "3-7 Hz", "-", "4.3 Hz", "4.7 Hz", "inside", noise),
                ("time fraction", "7-11%", "-", "3%", "2.9%", "below",
                 "physics (distinguishable from the null in 6 of 6)"),
                ("dominant PSD frequency", "0.1-1.0 Hz", "-", "none significant in 6 of 6 "
                 "probe-runs", "significant peak in 0 of 6 probe-runs", "n/a",
                 "not significant"),
                ("core-annulus", "> 1", "-", "2.3", "-", "annulus", "-")]
        out = val.null_sentences(rows, ["cluster", "cluster", "spectral", None])
        self.assertEqual(len(out), 3)  # the core-annulus row is no cluster statistic
        self.assertIn("The null model reproduces it (5 of 6 probe-runs noise-dominated)", out[0])
        self.assertIn("'inside' is no agreement with the paper", out[0])
        self.assertIn("Distinguishable from the null model", out[1])
        self.assertIn("'below' stands", out[1])
        self.assertIn("No peak passed the significance test", out[2])


    def test_converged_column_applies_the_ladder_criterion_to_every_number_of_a_row(self):
        def row(q):
            return (q, "", "", "", "", "", "")

        def table(entries):
            """entries: {quantity: [(mean, half), ...]}; an empty list is a row without a CI."""
            rows = [row(q) for q in entries]
            nums = [[(3, m, h, 0.0) for m, h in v] for v in entries.values()]
            return rows, [None] * len(rows), nums

        coarse = table({"steady": [(1.0, 0.1)], "moves": [(1.0, 0.01), (5.0, 0.1)],
                        "pooled": [], "late": [(0.0, 0.1)]})
        middle = table({"steady": [(1.05, 0.1)], "moves": [(1.0, 0.01), (5.0, 0.1)],
                        "pooled": [], "late": [(1.0, 0.1)], "new": [(1.0, 0.1)]})
        fine = table({"steady": [(1.02, 0.1)], "moves": [(2.0, 0.01), (5.05, 0.1)],
                      "pooled": [], "late": [(1.05, 0.1)], "new": [(1.0, 0.1)]})
        labels = ["100 per parcel, 40 x 150", "30 per parcel, 40 x 150",
                  "10 per parcel, 40 x 150"]
        got = dict(zip([r[0] for r in fine[0]],
                       val.settings_verdicts([coarse, middle, fine], labels)))
        # steady: |1.0 - 1.05| = 0.05 <= sqrt(0.1^2 + 0.1^2) = 0.141, and 0.03 <= 0.141.
        self.assertEqual(got["steady"], ("converged", "converged from " + labels[0]))
        # weak: at the finest setting the half-width 0.1 exceeds half of the mean 0.1.
        weak = table({"w": [(0.1, 0.1)]})
        self.assertEqual(val.settings_verdicts([weak, weak], labels[:2])[0],
                         ("converged", "converged from " + labels[0]
                          + "; weak: a CI wider than half the value"))
        # moves: its first number changes by 1.0 against sqrt(2) * 0.01 at the finest pair; the
        # second (5.0 -> 5.05, within 0.141) does not rescue the row.
        self.assertEqual(got["moves"], ("not converged", "not converged: 1 -> 1 -> 2"))
        self.assertEqual(got["pooled"][0], "undetermined")
        # late: 0 -> 1 differs (1 > 0.141), 1 -> 1.05 agrees: converged from the middle rung only.
        self.assertEqual(got["late"], ("converged", "converged from " + labels[1]))
        self.assertEqual(got["new"][0], "undetermined")  # absent at the coarsest setting
        one = val.settings_verdicts([fine], labels[2:])
        self.assertTrue(all(v == ("undetermined", "one setting: not refined") for v in one))
        self.assertIn("converged in the parcel weight at this grid", val.grid_note(labels))
        # The grid ladder joins the weight's verdict: converged only where both are.
        c, n, u = ("converged", "c"), ("not converged", "n"), ("undetermined", "u")
        self.assertEqual(val.join_verdicts(c, c), ("converged", "weight: c; grid: c"))
        self.assertEqual(val.join_verdicts(c, n)[0], "not converged")
        self.assertEqual(val.join_verdicts(u, n)[0], "not converged")
        self.assertEqual(val.join_verdicts(c, u)[0], "undetermined")
        self.assertEqual(val.cells_of("10 per parcel, 60 x 225, dt_max 0.0002 s"), 13500)


class TinyValidationThroughLocalService(ToolThroughServiceCase):

    TOOL = TOOL
    DIR_ENV = "RISER_VAL_TEST_DIR"
    PREFIX = "val_service_"

    def test_fewer_than_three_seeds_are_refused_before_anything_runs(self):
        svc = os.path.join(self.dir, "few-service")
        rc, _, err = self.tool(["run", "--seeds", "2", "--local-service", svc, "--out",
                                os.path.join(self.dir, "few-out"), "--riser", self.bins["riser"],
                                "--server-bin", self.bins["server"], "--worker-bin",
                                self.bins["worker"]], timeout=60)
        self.assertEqual(rc, 2)
        self.assertIn("--seeds 2", err)
        self.assertFalse(os.path.exists(os.path.join(svc, "server-data")))

    def test_tiny_validation_runs_and_writes_the_document(self):
        svc = os.path.join(self.dir, "service")
        out = os.path.join(self.dir, "out")
        docdir = os.path.join(self.dir, "doc")
        t0 = time.time()
        try:
            rc, _, err = self.tool(["run", "--ug", "4.9,8.0", "--seeds", "2", "--allow-few-seeds",
                                    "--workers", "2", "--local-service", svc, "--out", out,
                                    "--max-wait", "300", "--riser", self.bins["riser"],
                                    "--server-bin", self.bins["server"], "--worker-bin",
                                    self.bins["worker"]] + sum((["--set", s] for s in SMALL), []),
                                   timeout=360)
        finally:
            killed = kill_listed(os.path.join(svc, "pids"))
        self.assertEqual(rc, 0, err)
        self.assertEqual(killed, [], "the tool left service processes running")
        sys.stderr.write(f"run: {time.time() - t0:.1f} s\n")
        doc = os.path.join(docdir, "validation.md")
        rc, _, err = self.tool(["doc", out, "--doc", doc, "--riser", self.bins["riser"]],
                               timeout=120)
        self.assertEqual(rc, 0, err)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["seeds"], 2)
        self.assertEqual(s["ug"], [4.9, 8.0])
        # The solver's /clusters and `riser analyze` of the stored signal are the same library
        # on the same samples: equal to rounding.
        self.assertLess(s["analyze_mismatch"], 1e-9)
        for f in s["figures"]:
            self.assertGreater(os.path.getsize(f), 2000, f)
        self.assertGreaterEqual(len(s["figures"]), 13)
        # Convergence: the last window is the whole observation.
        for ug, rows in s["convergence"].items():
            self.assertAlmostEqual(max(float(t) for t in rows), s["observation_s"], delta=0.02)
        with open(doc) as f:
            text = f.read()
        for needle in ("| cluster time fraction, centre", "| cluster time fraction, wall",
                       "| cluster frequency, centre / wall", "against Ug, all probes, Soong",
                       "across the width", "| mean eps_s inside clusters", "dominant PSD",
                       "wavelet band", "core-annulus", "axial particle velocity, wall / centre",
                       "velocity histograms", "granular temperature", "collision frequency: with g0",
                       "Manyele", "Sharma", "7-11%", "13-18%", "3-7 Hz", "0.52-1.04 Hz",
                       "## Convergence with observation time", "fig15_time_fraction.png",
                       "| null model | reads | physics or noise? |", "## Physics or counting noise",
                       "within 3 sd of its permuted copies'", "twice its Poisson counting floor",
                       "## The probes as instruments", "| mean parcels per sample |",
                       "granular temperature at a point over time (Eq. 32",
                       "slope of log theta on log eps_s",
                       "collision frequency against Eq. 33 on the DSMC's own eps_s"):
            self.assertIn(needle, text)
        # The case's 10 mm x 20 mm probe window is the validation's, probe by probe.
        for name in ("centre_y10", "wall_y50", "width_x13_y50"):
            self.assertRegex(text, r"\| " + name + r" \| rectangle 10 x 20 mm \| box-car ")
        with open(os.path.join(out, "table.json")) as f:
            rows = json.load(f)
        self.assertEqual(len(rows), s["rows"])
        for r in rows:
            self.assertNotIn("nan", r["riser"].lower(), r["quantity"])
            self.assertNotIn("nan", r["null_model"].lower(), r["quantity"])
        # Every cluster statistic of the table has the null model's verdict: counting noise,
        # physics or (PSD, wavelet) not significant, for the whole row or by group.
        verdict = (r"(counting noise \(null reproduces it: \d+ of \d+ probe-runs "
                   r"noise-dominated\)|no temporal structure \(null reproduces it: \d+ of \d+ "
                   r"probe-runs noise-dominated, \d+ of them above the counting floor\)|"
                   r"physics \(distinguishable from the null in \d+ of \d+\)|not significant)")
        self.assertGreaterEqual(len(s["noise_rows"]), 14)
        for q, v in s["noise_rows"].items():
            self.assertRegex(v, r"^(" + verdict + r"|([^:;]+: " + verdict + r"(; )?)+)$", q)
        by_q = {r["quantity"]: r for r in rows}
        for q in s["noise_rows"]:
            self.assertNotEqual(by_q[q]["null_model"], "-", q)
        with open(os.path.join(out, "manifest.json")) as f:
            man = json.load(f)
        self.assertTrue(man["complete"])
        self.assertIn("MONOLAYER", " ".join(man["overrides"]))
        # One setting: the convergence column says there was nothing to compare.
        self.assertTrue(all(r["converged"] == "undetermined" for r in rows))
        # The same validation at a coarser parcel weight, then the document over both settings.
        coarse = os.path.join(self.dir, "out-coarse")
        try:
            rc, _, err = self.tool(["run", "--ug", "4.9,8.0", "--seeds", "2", "--allow-few-seeds",
                                    "--workers", "2", "--local-service",
                                    os.path.join(self.dir, "service-coarse"), "--out", coarse,
                                    "--max-wait", "300", "--riser", self.bins["riser"],
                                    "--server-bin", self.bins["server"], "--worker-bin",
                                    self.bins["worker"]]
                                   + sum((["--set", s] for s in SMALL), [])
                                   + ["--set", "parcels.real_per_parcel=300"], timeout=360)
        finally:
            killed = kill_listed(os.path.join(self.dir, "service-coarse", "pids"))
        self.assertEqual(rc, 0, err)
        self.assertEqual(killed, [])
        rc, _, err = self.tool(["doc", out, out, "--doc", doc, "--riser", self.bins["riser"]],
                               timeout=120)
        self.assertEqual(rc, 2)
        self.assertIn("repeat", err)
        rc, _, err = self.tool(["doc", coarse, out, "--doc", doc, "--riser", self.bins["riser"]],
                               timeout=120)
        self.assertEqual(rc, 0, err)
        with open(doc) as f:
            text = f.read()
        self.assertIn("| physics or noise? | converged? |", text)
        self.assertIn("**100 per parcel, 10 x 30, dt_max", text)
        self.assertIn("the finest of the settings run (300 per parcel, 10 x 30", text)
        self.assertIn("--set parcels.real_per_parcel=300", text)
        with open(os.path.join(out, "table.json")) as f:
            rows = json.load(f)
        status = {r["quantity"]: r["converged"] for r in rows}
        self.assertTrue(set(status.values()) <= {"converged", "not converged", "undetermined"})
        # Every row with numbers and a CI at both settings gets a verdict; the pooled histogram
        # rows (granular temperature, collision frequency) have none.
        self.assertEqual(status[next(q for q in status if q.startswith("granular"))],
                         "undetermined")
        decided = [q for q, v in status.items() if v != "undetermined"]
        self.assertGreaterEqual(len(decided), 10, status)
        for r in rows:
            if r["converged"] == "not converged":
                self.assertRegex(r["converged_text"], r"^not converged: [-0-9.e]+ -> [-0-9.e]+")
        # A finer grid at the finest weight: the grid ladder joins the weight's verdict.
        fine = os.path.join(self.dir, "out-grid")
        try:
            rc, _, err = self.tool(["run", "--ug", "4.9,8.0", "--seeds", "2", "--allow-few-seeds",
                                    "--workers", "2", "--local-service",
                                    os.path.join(self.dir, "service-grid"), "--out", fine,
                                    "--max-wait", "300", "--riser", self.bins["riser"],
                                    "--server-bin", self.bins["server"], "--worker-bin",
                                    self.bins["worker"]]
                                   + sum((["--set", s] for s in SMALL), [])
                                   + ["--set", "grid.nx=15", "--set", "grid.ny=45"], timeout=360)
        finally:
            kill_listed(os.path.join(self.dir, "service-grid", "pids"))
        self.assertEqual(rc, 0, err)
        rc, _, err = self.tool(["doc", coarse, out, "--grid", coarse, "--doc", doc, "--riser",
                                self.bins["riser"]], timeout=120)
        self.assertEqual(rc, 2)  # the grid rung must be at the weight ladder's weight, finer
        rc, _, err = self.tool(["doc", coarse, out, "--grid", fine, "--doc", doc, "--riser",
                                self.bins["riser"]], timeout=180)
        self.assertEqual(rc, 0, err)
        with open(doc) as f:
            text = f.read()
        self.assertIn("Two ladders were run", text)
        # The rebuild command names the grid rung (relative to the source tree when inside it).
        self.assertRegex(text, r"tools/validation\.py doc \S*out-coarse \S*out --grid \S*out-grid\n")
        with open(os.path.join(out, "table.json")) as f:
            rows = json.load(f)
        for r in rows:
            self.assertRegex(r["converged_text"], r"^weight: .+; grid: .+$", r["quantity"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
