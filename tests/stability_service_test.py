#!/usr/bin/python3
"""Tests of tools/stability_service.py and of models.unguarded_stability_study (docs/stability.md).

  Arithmetic: the DSMC expectations and the failure parsing on numbers written here; no server.
  ShortSweepThroughLocalService: the switch off refuses the unstable case naming the rule
    (`riser validate`); then `run --short --local-service` on a real riser-server and two
    riser-workers, and `plot` into the build tree: explicit Euler beyond its drag limit ends
    FAILED (non-retryable, the speed bound, the step) while the exponential step settles on w_t;
    the sub-cycled DSMC matches kinetic theory where the single-step one under-counts as
    erf(sqrt(pi) / 2a) predicts; the gas step beyond Courant 1 ends FAILED at the velocity bound;
    without the switch `riser submit` refuses the same settings (exit 2, INVALID_ARGUMENT, the
    rule). Needs RISER_CLI_BIN, RISER_SERVER_BIN, RISER_WORKER_BIN (ctest sets them) or a build
    in RISER_BIN_DIR (default <source>/build).

Run: /usr/bin/python3 tests/stability_service_test.py [Arithmetic|ShortSweepThroughLocalService]
"""

import csv
import json
import math
import os
import subprocess
import sys
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.environ.get("RISER_SOURCE_DIR", os.path.dirname(HERE))
TOOL = os.path.join(SOURCE_DIR, "tools", "stability_service.py")
PYTHON = "/usr/bin/python3"
sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))
sys.path.insert(0, HERE)
import stability_service as ss  # noqa: E402
from speed_accuracy_test import ToolThroughServiceCase, kill_listed  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class Arithmetic(unittest.TestCase):

    def test_dsmc_expectation_is_the_mean_field_rate_for_full_cells(self):
        # eps_s = 0.05 in the 4 x 4 box: M = round(0.05 x 1.6e-8 / 5.236e-13) = 1528 parcels, 95.5
        # per cell. The binomial average of n (N - 1)/N g0 is the mean-field n g0(eps_s) up to
        # O(1/N) (0.5% here, and g0's curvature); with e = 1 there is no cooling correction, so one
        # step at theta = 1 gives M nu dt, nu = 6 eps_s g0 sqrt(pi) / d, g0 = (1 - (0.05/0.63)^(1/3))^-1
        # = 1.7536 (nu dt = 0.093).
        box = dict(ss.DSMC_BOX, e=1.0)
        kin, single, nu0, m = ss.dsmc_expectation(0.05, [1.0], box)
        self.assertEqual(m, 1528)
        eps = m * math.pi / 6 * 1e-12 / 1.6e-8
        g0 = ss.g0_eq3(eps, 0.63)
        self.assertAlmostEqual(g0, 1.7536, places=3)
        mean_field = m * 6 * eps * g0 * math.sqrt(math.pi) / 1e-4 * 1e-5
        self.assertLess(abs(kin / mean_field - 1), 0.01)
        self.assertAlmostEqual(nu0 * 1e-5 * m, kin, delta=1e-9 * kin)
        # nu dt = 0.093: erf(sqrt(pi) / 0.19) = 1 to 1e-30, the single step loses nothing.
        self.assertAlmostEqual(single / kin, 1.0, places=9)

    def test_single_step_fraction_falls_as_erf_at_large_nu_dt(self):
        # eps_s = 0.5: nu0 dt ~ 7; the single-step fraction is erf(sqrt(pi) / 2a) ~ 0.13 (the
        # binomial spread of g0 moves it a little), far below 1.
        kin, single, nu0, _ = ss.dsmc_expectation(0.5, [1.0], dict(ss.DSMC_BOX, e=1.0))
        a = nu0 * 1e-5
        self.assertGreater(a, 6)
        self.assertLess(a, 8.5)
        self.assertLess(abs(single / kin - math.erf(math.sqrt(math.pi) / (2 * a))), 0.03)

    def test_failure_reads_step_and_reason(self):
        step, reason = ss.failure({"error": "attempt 1: run diverged at step 12 (t = 0.5 s): the "
                                            "parcel's speed 130 m/s exceeds the bound 100 m/s"})
        self.assertEqual(step, 12)
        self.assertTrue(reason.startswith("the parcel's speed 130 m/s"))
        self.assertEqual(ss.failure({"error": ""}), (None, ""))

    def test_drag_values_are_multiples_of_tau_p(self):
        # tau_p = rho_s d^2 / (18 mu) = 1700 x 1e-8 / 2.7e-4 = 0.0629630 s.
        self.assertAlmostEqual(ss.TAU_P, 0.06296296296, places=10)
        sw = ss.sweeps(True)
        self.assertEqual([v for _, v in sw["drag-euler"][3]],
                         [ss.fmt(0.5 * ss.TAU_P), ss.fmt(3.0 * ss.TAU_P)])
        # Gas: dt = c dy / (1.5 U_g), dy = 0.2 / 128: c = 2 is 2.0833e-3 s.
        self.assertEqual(sw["gas"][3][1][1], ss.fmt(2.0 * 0.2 / 128 / 1.5))


class ShortSweepThroughLocalService(ToolThroughServiceCase):

    TOOL = TOOL
    DIR_ENV = "RISER_STAB_TEST_DIR"
    PREFIX = "stab_service_"

    def test_switch_off_refuses_the_unstable_case_naming_the_rule(self):
        # Explicit Euler at 3 tau_p = 0.18889 s > 2 m / f'(w_t) = 0.0714689 s.
        case = os.path.join(SOURCE_DIR, "cases", "single_parcel.textproto")
        sets = ["--set", "models.drag_integration=EXPLICIT_EULER", "--set",
                f"time.fixed_dt_s={ss.fmt(3 * ss.TAU_P)}", "--set", "time.sample_rate_hz=1"]
        p = subprocess.run([self.bins["riser"], "validate", case] + sets, capture_output=True,
                           text=True)
        self.assertEqual(p.returncode, 2, p.stdout)
        self.assertIn("models.drag_integration = EXPLICIT_EULER: needs the time step 0.1888888889 s "
                      "(time.fixed_dt_s) <= 2 m / f'(w_t) = 0.0714", p.stderr)
        p = subprocess.run([self.bins["riser"], "validate", case] + sets +
                           ["--set", ss.STUDY], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("warning: models.drag_integration.step: models.drag_integration = "
                      "EXPLICIT_EULER: needs the time step", p.stdout)
        p = subprocess.run([self.bins["riser"], "validate", case] + sets +
                           ["--set", ss.STUDY, "--json"], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        j = json.loads(p.stdout)
        self.assertTrue(j["valid"])
        self.assertEqual([w["rule"] for w in j["warnings"]], ["models.drag_integration.step"])

    def test_short_sweep_runs_and_plots(self):
        svc = os.path.join(self.dir, "service")
        out = os.path.join(self.dir, "out")
        figs = os.path.join(self.dir, "figures")
        t0 = time.time()
        try:
            rc, _, err = self.tool(["run", "--short", "--workers", "2", "--local-service", svc,
                                    "--out", out, "--max-wait", "240", "--riser", self.bins["riser"],
                                    "--server-bin", self.bins["server"],
                                    "--worker-bin", self.bins["worker"]], timeout=300)
        finally:
            killed = kill_listed(os.path.join(svc, "pids"))
        self.assertEqual(rc, 0, err)
        self.assertEqual(killed, [], "the tool left service processes running")
        sys.stderr.write(f"run --short: {time.time() - t0:.1f} s\n")
        rc, table, err = self.tool(["plot", out, figs], timeout=120)
        self.assertEqual(rc, 0, err)
        sys.stderr.write(table)
        for name in ("drag", "dsmc", "gas"):
            self.assertGreater(os.path.getsize(os.path.join(figs, f"service_{name}.png")), 1000)

        # Drag. Euler at 3 tau_p (2.6 x its limit): the slip error grows by |1 - 2 x 3 / 1.1351|
        # = 4.3 per step from the first overshoot (v = -g' dt = 1.85 m/s), so the parcel passes
        # 100 m/s within a few steps: FAILED with the speed bound, after one attempt
        # (non-retryable), at a step < 10. The exponential step at the same dt settles on w_t
        # (fixed point of the linearised step; 1e-4 covers the 6 digits of w_t). At 0.5 tau_p both
        # settle (Euler's factor 1 - 2 x 0.5 / 1.1351 = 0.12 per step over 1270 steps).
        drag = {(r["scheme"], float(r["dt_over_tau_p"])): r
                for r in read_csv(os.path.join(figs, "service_drag.csv"))}
        eu = drag[("EXPLICIT_EULER", 3.0)]
        self.assertEqual(eu["state"], "FAILED")
        self.assertEqual(int(eu["attempts_used"]), 1)
        self.assertIn("exceeds the bound 100 m/s", eu["reason"])
        self.assertIn("EXPLICIT_EULER", eu["reason"])
        self.assertLess(int(eu["failed_step"]), 10)
        ex = drag[("EXPONENTIAL", 3.0)]
        self.assertEqual(ex["state"], "SUCCEEDED")
        self.assertLess(float(ex["settled_error"]), 1e-4)
        for s in ("EXPLICIT_EULER", "EXPONENTIAL"):
            self.assertEqual(drag[(s, 0.5)]["outcome"], "settled", s)
            self.assertLess(float(drag[(s, 0.5)]["settled_error"]), 1e-4, s)

        # DSMC: nu0 dt = 0.093 and 3.0 at eps_s = 0.05 and 0.4. Sub-cycled: the count is kinetic
        # within 5% at both (Poisson 1.9% at 0.05 with 2.9e3 collisions; Nanbu's O(1/N_p)
        # correlation and the cells' differing cooling, a few % over 2.9 Haff times at 0.4).
        # Single step: kinetic at 0.05, and at 0.4 the clipped erf(sqrt(pi) / 2a) ~ 0.3 of it,
        # within 5% of that prediction.
        dsmc = {(int(r["subcycling"]), float(r["eps_s"])): r
                for r in read_csv(os.path.join(figs, "service_dsmc.csv"))}
        for eps in (0.05, 0.4):
            self.assertLess(abs(float(dsmc[(1, eps)]["measured_over_kinetic"]) - 1), 0.05, eps)
            self.assertEqual(int(dsmc[(0, eps)]["subcycled_cell_steps"]), 0, eps)
        self.assertGreater(int(dsmc[(1, 0.4)]["subcycled_cell_steps"]), 0)
        self.assertLessEqual(float(dsmc[(1, 0.4)]["max_guard_probability"]), 0.5)
        self.assertGreater(float(dsmc[(0, 0.4)]["max_guard_probability"]), 1.0)
        self.assertLess(abs(float(dsmc[(0, 0.05)]["measured_over_kinetic"]) - 1), 0.05)
        un = dsmc[(0, 0.4)]
        self.assertLess(float(un["measured_over_kinetic"]), 0.5)
        self.assertLess(abs(float(un["measured_over_single_step"]) - 1), 0.05)

        # Gas: Courant 0.5 stays a bounded developing channel flow (peak 1.5 U_g, < 1.65);
        # Courant 2 (full upwind, |1 - 2c| = 3 per step) is stopped by the velocity bound (or the
        # non-finite check) after one attempt.
        gas = {float(r["cfl"]): r for r in read_csv(os.path.join(figs, "service_gas.csv"))}
        self.assertEqual(gas[0.5]["state"], "SUCCEEDED")
        self.assertLess(float(gas[0.5]["max_outlet_v_over_ug"]), 1.65)
        self.assertEqual(gas[2.0]["state"], "FAILED")
        self.assertEqual(int(gas[2.0]["attempts_used"]), 1)
        self.assertTrue("gas velocity" in gas[2.0]["reason"] or "non-finite" in gas[2.0]["reason"],
                        gas[2.0]["reason"])
        self.assertNotIn("CFL number", gas[2.0]["reason"])

        # Guarded: without the switch riser submit refuses what is out of bounds, naming the rule;
        # Euler at 0.5 tau_p (0.0315 s < 0.0715 s) is accepted and runs.
        g = {(r["sweep"], float(r["x"])): r for r in read_csv(os.path.join(figs, "service_guarded.csv"))}
        for key, rule in ((("drag-euler", 3.0), "models.drag_integration.step"),
                          (("gas", 2.0), "time.fixed_dt_s.cfl"), (("gas", 0.5), "time.fixed_dt_s.cfl")):
            self.assertEqual(int(g[key]["submit_exit"]), 2, key)
            self.assertEqual(g[key]["status"], "refused", key)
            self.assertEqual(g[key]["rule"], rule, key)
            self.assertIn("INVALID_ARGUMENT", g[key]["message"], key)
        self.assertEqual(g[("drag-euler", 0.5)]["status"], "accepted")
        self.assertEqual(g[("drag-euler", 0.5)]["run_state"], "SUCCEEDED")
        with open(os.path.join(out, "manifest.json")) as f:
            self.assertTrue(json.load(f)["complete"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
