#!/usr/bin/python3
"""Tests of tools/validation.py (docs/validation.md).

  Arithmetic: the confidence intervals, the core-annulus ratio, the verdicts, Eq. (3) and the
    probe set, on numbers written here; no server.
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
        # 12 x 20 cells; eps_s 0.02 in the two wall columns each side, 0.01 elsewhere: the ratio
        # over the upper two thirds is 2 exactly. The bottom third is made denser at the centre,
        # which must not count.
        nx, ny = 20, 12
        m = np.full((ny, nx), 0.01)
        m[:, :2] = m[:, -2:] = 0.02
        y = (np.arange(ny) + 0.5) / ny
        m[y <= y[-1] / 3, nx // 2 - 4: nx // 2 + 4] = 0.5
        run = {"mean": {"eps_s": m}, "y": y}
        self.assertAlmostEqual(val.region_ratio(run, "eps_s"), 2.0, places=14)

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

    def test_a_case_with_its_own_probes_is_refused(self):
        d = tempfile.mkdtemp(prefix="val_case_")
        try:
            src = os.path.join(d, "c.textproto")
            with open(src, "w") as f:
                f.write('geometry { width_m: 0.08 height_m: 1 }\ngrid { nx: 40 ny: 150 }\n'
                        'probes { name: "a" x_m: 0.01 y_m: 0.5 }\n')
            with self.assertRaises(val.ValidationError) as e:
                val.write_case(src, os.path.join(d, "out.textproto"), [])
            self.assertIn("defines probes", str(e.exception))
        finally:
            shutil.rmtree(d)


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
        for needle in ("| cluster time fraction, centre", "| cluster time fraction, wall cell",
                       "| cluster frequency, centre / wall", "against Ug, all probes, Soong",
                       "across the width", "| mean eps_s inside clusters", "dominant PSD",
                       "wavelet band", "core-annulus", "axial particle velocity, wall / centre",
                       "velocity histograms", "granular temperature", "collision frequency: with g0",
                       "Manyele", "Sharma", "7-11%", "13-18%", "3-7 Hz", "0.52-1.04 Hz",
                       "## Convergence with observation time", "fig15_time_fraction.png"):
            self.assertIn(needle, text)
        with open(os.path.join(out, "table.json")) as f:
            rows = json.load(f)
        self.assertEqual(len(rows), s["rows"])
        for r in rows:
            self.assertNotIn("nan", r["riser"].lower(), r["quantity"])
        with open(os.path.join(out, "manifest.json")) as f:
            man = json.load(f)
        self.assertTrue(man["complete"])
        self.assertIn("MONOLAYER", " ".join(man["overrides"]))


if __name__ == "__main__":
    unittest.main(verbosity=2)
