#!/usr/bin/python3
"""Tests of tools/convergence.py (docs/convergence.md).

  Arithmetic: the convergence criterion on synthetic CIs, the field quantities of known fields,
    the window ladder's probes; no server.
  TinyLadderThroughLocalService: `run --local-service` with two weights of the weight ladder and
    two windows of the window ladder (2 seeds, the small e2e riser) on a real riser-server and
    two riser-workers, then `analyze` down to the table and the figures; bad arguments refused
    before anything starts. Needs RISER_CLI_BIN, RISER_SERVER_BIN, RISER_WORKER_BIN (ctest sets
    them) or a build in RISER_BIN_DIR (default <source>/build).

Run: /usr/bin/python3 tests/convergence_test.py [Arithmetic|TinyLadderThroughLocalService]
"""

import json
import math
import os
import sys
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.environ.get("RISER_SOURCE_DIR", os.path.dirname(HERE))
TOOL = os.path.join(SOURCE_DIR, "tools", "convergence.py")
sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))
sys.path.insert(0, HERE)
import convergence as cv  # noqa: E402
import speed_accuracy_test as sat  # noqa: E402  (SMALL, ToolThroughServiceCase, kill_listed)

NAN = float("nan")


def c(mean, half):
    return {"n": 3, "mean": mean, "half": half, "sd": half}


class Arithmetic(unittest.TestCase):

    def test_two_rungs_agree_when_their_difference_is_within_the_combined_ci(self):
        # Combined half-width sqrt(0.3^2 + 0.4^2) = 0.5: a difference of 0.4 agrees, 0.6 does not.
        ok, d, h = cv.pair_agrees(c(1.0, 0.3), c(1.4, 0.4))
        self.assertTrue(ok)
        self.assertAlmostEqual(d, 0.4)
        self.assertAlmostEqual(h, 0.5)
        self.assertFalse(cv.pair_agrees(c(1.0, 0.3), c(1.6, 0.4))[0])

    def test_converged_at_the_coarsest_rung_from_which_every_change_agrees(self):
        names = ["a", "b", "c", "d"]
        # Pairs: a-b differs by 0.5 (allowed 0.071), b-c by 0.05, c-d by 0.01: converged at b.
        v = cv.converged_at([c(1.0, 0.05), c(0.5, 0.05), c(0.45, 0.05), c(0.44, 0.05)], names)
        self.assertEqual((v["status"], v["rung"]), ("converged", "b"))
        self.assertEqual([p["agrees"] for p in v["pairs"]], [False, True, True])
        # An early agreement does not count when a later pair differs: a-b agree, b-c differ,
        # c-d agree -> converged at c, not a.
        v = cv.converged_at([c(0.5, 0.05), c(0.52, 0.05), c(0.8, 0.05), c(0.81, 0.05)], names)
        self.assertEqual((v["status"], v["rung"]), ("converged", "c"))
        # Every pair agrees: the coarsest rung.
        v = cv.converged_at([c(1.0, 0.1)] * 4, names)
        self.assertEqual((v["status"], v["rung"]), ("converged", "a"))

    def test_a_differing_finest_pair_is_not_converged_and_names_the_finest_rung(self):
        v = cv.converged_at([c(1.0, 0.01), c(1.0, 0.01), c(2.0, 0.01)], ["a", "b", "c"])
        self.assertEqual((v["status"], v["rung"]), ("not converged", "c"))
        self.assertIn("b -> c", v["why"])

    def test_a_rung_without_a_finite_ci_leaves_the_verdict_undetermined(self):
        # One seed: no CI half-width; a statistic undefined in every run: no mean.
        for bad in (c(1.0, NAN), c(NAN, NAN)):
            v = cv.converged_at([c(1.0, 0.1), bad], ["a", "b"])
            self.assertEqual(v["status"], "undetermined")
            self.assertIsNone(v["rung"])
        self.assertEqual(cv.converged_at([c(1.0, 0.1)], ["a"])["status"], "undetermined")

    def test_profiles_compare_by_the_l2_norm_against_the_stations_combined_ci(self):
        # Four stations each 0.1 apart: ||d|| = 0.2; h = 0.05 at every station of both rungs:
        # sqrt(8 * 0.05^2) = 0.1414 < 0.2 -> differ; h = 0.08: sqrt(8 * 0.0064) = 0.226 -> agree.
        lo = [c(1.0, 0.05)] * 4
        hi = [c(1.1, 0.05)] * 4
        ok, d, h = cv.pair_agrees(lo, hi)
        self.assertFalse(ok)
        self.assertAlmostEqual(d, 0.2)
        self.assertAlmostEqual(h, math.sqrt(8) * 0.05)
        self.assertTrue(cv.pair_agrees([c(1.0, 0.08)] * 4, [c(1.1, 0.08)] * 4)[0])
        self.assertIsNone(cv.pair_agrees(lo, hi[:3])[0])  # different station counts

    def test_the_profile_distance_is_relative_to_the_reference_with_its_own_ci_as_floor(self):
        # Reference 1.0 at four stations (norm 2), h = 0.1 each (floor sqrt(4 x 0.01) / 2 = 0.1);
        # a rung 0.1 above everywhere: distance sqrt(4 x 0.01) / 2 = 0.1.
        err, floor = cv.profile_error([c(1.1, 0.2)] * 4, [c(1.0, 0.1)] * 4)
        self.assertAlmostEqual(err, 0.1)
        self.assertAlmostEqual(floor, 0.1)
        self.assertEqual(cv.profile_error([c(1.0, 0.1)] * 4, [c(1.0, 0.1)] * 4)[0], 0.0)

    def test_a_wide_ci_is_weak_and_a_noise_dominated_statistic_says_so(self):
        v = cv.qualify({"status": "converged", "rung": "a"}, c(1.0, 0.6), noise_share=0.75)
        self.assertTrue(v["weak"])   # 0.6 > 0.5 x 1.0
        self.assertTrue(v["noise"])  # 3 of 4 probe-runs noise-dominated
        v = cv.qualify({"status": "converged", "rung": "a"}, c(1.0, 0.4), noise_share=0.5)
        self.assertFalse(v["weak"])
        self.assertFalse(v["noise"])  # half is not a majority
        self.assertNotIn("noise", cv.qualify({"status": "x", "rung": None}, None))

    def test_field_quantities_of_known_fields(self):
        import numpy as np
        nx, ny, width, height = 10, 9, 0.08, 0.9
        x = (np.arange(nx) + 0.5) * width / nx   # 0.004 ... 0.076
        y = (np.arange(ny) + 0.5) * height / ny  # 0.05 ... 0.85
        eps = np.full((ny, nx), 0.01)
        eps[:, 0] = eps[:, -1] = 0.04  # the wall columns (x < 0.1 W and x > 0.9 W)
        ug = np.full((ny, nx), 5.0)
        vp = np.full((ny, nx), 3.0)
        parcels = np.full((ny, nx), 2.0)
        vp[6, 5], parcels[6, 5] = np.nan, 0.0  # a core cell no parcel visited: no velocity
        p_axial = 100.0 * (height - y)         # linear, 0 at the top face
        q = cv.field_quantities(x, y, width, height, eps, vp, ug, parcels, p_axial)
        # Hold-up: (8 x 0.01 + 2 x 0.04) / 10 = 0.016.
        self.assertAlmostEqual(q["holdup"], 0.016)
        # Annulus ratio: walls 0.04 over the core's (|x - W/2| <= W/4) 0.01.
        self.assertAlmostEqual(q["annulus_ratio"], 4.0)
        # Slip: u_g - v_p = 2 in every visited core cell; the unvisited one weighs nothing.
        self.assertAlmostEqual(q["slip_core"], 2.0)
        # Pressure: drop between the first and last row centres 100 x 0.8 = 80 Pa; the profile
        # at the stations (k + 1/2) / 10 of the height is the line itself (inside the centres;
        # np.interp holds the end values beyond them).
        self.assertAlmostEqual(q["pressure_drop"], 80.0)
        ys = (np.arange(cv.PRESSURE_STATIONS) + 0.5) / cv.PRESSURE_STATIONS * height
        want = 100.0 * (height - np.clip(ys, y[0], y[-1]))
        np.testing.assert_allclose(q["pressure_profile"], want, rtol=1e-12)
        self.assertEqual(len(q["profile"]), cv.PROFILE_STATIONS)
        self.assertAlmostEqual(q["profile"][0], 0.04)  # the first station lies in the wall cell

    def test_the_window_ladder_places_every_window_at_every_site_flush_with_the_wall(self):
        with open(os.path.join(SOURCE_DIR, "cases", "riser_demo.textproto")) as f:
            text = f.read()
        out = cv.window_case_text(text, [], ["cell", "3x1", "5x3", "disc5mm"])
        probes = [line for line in out.splitlines() if line.startswith("probes {")]
        self.assertEqual(len(probes), len(cv.WINDOW_SITES) * 4)
        self.assertNotIn('"centre_y10"', out)  # the case's own probes are gone
        # riser_demo: 40 x 150 cells of 2 mm x 6.67 mm. The 5 x 3 wall window is 10 mm wide,
        # centred 5 mm from the wall; the disc's centre is its radius from the wall.
        wall53 = next(p for p in probes if '"wall_y50_5x3"' in p)
        self.assertIn("x_m: 0.005 ", wall53)
        self.assertIn("width_m: 0.01 ", wall53)
        self.assertIn("height_m: 0.02", wall53)
        disc = next(p for p in probes if '"wall_y30_disc5mm"' in p)
        self.assertIn("x_m: 0.0025 ", disc)
        self.assertIn("radius_m: 0.0025", disc)
        cell = next(p for p in probes if '"centre_y70_cell"' in p)
        self.assertNotIn("width_m", cell)
        self.assertIn("y_m: 0.7 ", cell)


class TinyLadderThroughLocalService(sat.ToolThroughServiceCase):

    TOOL = TOOL
    DIR_ENV = "RISER_CV_TEST_DIR"
    PREFIX = "cv_service_"

    def bin_args(self):
        return ["--riser", self.bins["riser"], "--server-bin", self.bins["server"],
                "--worker-bin", self.bins["worker"]]

    def test_bad_arguments_are_refused_before_anything_starts(self):
        svc = os.path.join(self.dir, "bad-service")
        for args, words in ((["--ladders", "weight,nonsense"], ["nonsense", "weight"]),
                            (["--seeds", "1"], ["--seeds 1", "2 seeds"]),
                            (["--rungs", "rpp7"], ["rpp7"]),
                            (["--grid-weight", "0"], ["--grid-weight", "> 0"])):
            rc, _, err = self.tool(["run", "--local-service", svc, "--out",
                                    os.path.join(self.dir, "bad-out")] + args + self.bin_args(),
                                   timeout=60)
            self.assertEqual(rc, 2, err)
            for w in words:
                self.assertIn(w, err)
            self.assertFalse(os.path.exists(os.path.join(svc, "server-data")),
                             "no server may start")

    def test_tiny_ladder_runs_and_analyzes_down_to_the_figures(self):
        svc = os.path.join(self.dir, "service")
        out = os.path.join(self.dir, "out")
        t0 = time.time()
        try:
            rc, _, err = self.tool(["run", "--ladders", "weight,window", "--rungs",
                                    "rpp100,rpp30,5x3,cell", "--seeds", "2", "--workers", "2",
                                    "--local-service", svc, "--out", out, "--max-wait", "200"]
                                   + sum((["--set", s] for s in sat.SMALL), []) + self.bin_args(),
                                   timeout=240)
        finally:
            killed = sat.kill_listed(os.path.join(svc, "pids"))
        self.assertEqual(rc, 0, err)
        self.assertEqual(killed, [], "the tool left service processes running")
        sys.stderr.write(f"run: {time.time() - t0:.1f} s\n")
        rc, _, err = self.tool(["analyze", out], timeout=120)
        self.assertEqual(rc, 0, err)
        with open(os.path.join(out, "convergence.json")) as f:
            res = json.load(f)
        self.assertEqual([r["name"] for r in res["weight"]["rungs"]], ["rpp100", "rpp30"])
        self.assertEqual([r["name"] for r in res["window"]["rungs"]], ["5x3", "cell"])
        for lad in ("weight", "window"):
            for r in res[lad]["rungs"]:
                self.assertEqual(r["summary"]["seeds"], 2, r["name"])
            for k, v in res[lad]["verdicts"].items():
                self.assertIn(v["status"], ("converged", "not converged", "undetermined"), k)
        # The weight ladder judges the fields; the window ladder, whose rungs share their runs,
        # only the probes (named without the window's suffix).
        w = res["weight"]["rungs"]
        self.assertGreater(w[1]["summary"]["fields"]["holdup"]["mean"], 0.0)
        self.assertIn("fields/holdup", res["weight"]["verdicts"])
        self.assertFalse(any(k.startswith("fields/") for k in res["window"]["verdicts"]))
        self.assertIn("probes/wall_y50/time_fraction", res["window"]["verdicts"])
        # rpp30 holds about 100/30 times the parcels of rpp100 and costs more per simulated s.
        self.assertGreater(w[1]["summary"]["wall_per_sim_s"]["mean"], 0.0)
        with open(os.path.join(out, "convergence.md")) as f:
            md = f.read()
        self.assertIn("| rpp30 | 2 |", md)
        self.assertIn("## window", md)
        self.assertIn("## Cost against accuracy", md)
        self.assertIn("| weight | rpp100 |", md)
        for fig in ("weight", "window", "speed_accuracy"):
            self.assertGreater(os.path.getsize(os.path.join(out, "figures", f"{fig}.png")), 1000)
        with open(os.path.join(out, "manifest.json")) as f:
            self.assertTrue(json.load(f)["complete"])


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:])
