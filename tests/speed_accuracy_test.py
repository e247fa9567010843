#!/usr/bin/python3
"""Tests of tools/speed_accuracy.py (docs/speed_accuracy.md).

  ErrorArithmetic: `analyze` on stored results written here with h5py (known profiles, known
    metric rows), so the error, noise-floor and Pareto arithmetic is pinned; no server.
  TinyLadderThroughLocalService: `run --local-service` with a 3-rung ladder of the small e2e case
    (reference, coarse grid, collisions off; 2 seeds) on a real riser-server and two riser-workers,
    then `analyze`; and a ladder with an invalid rung is refused before anything starts.
    Needs RISER_CLI_BIN, RISER_SERVER_BIN, RISER_WORKER_BIN (ctest sets them) or a build in
    RISER_BIN_DIR (default <source>/build).

Run: /usr/bin/python3 tests/speed_accuracy_test.py [ErrorArithmetic|TinyLadderThroughLocalService]
"""

import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.environ.get("RISER_SOURCE_DIR", os.path.dirname(HERE))
TOOL = os.path.join(SOURCE_DIR, "tools", "speed_accuracy.py")
PYTHON = "/usr/bin/python3"
sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))
import speed_accuracy as sa  # noqa: E402

# The small case of tests/e2e_test.cpp (SmallCase), 0.4 s.
SMALL = ["grid.nx=10", "grid.ny=30", "geometry.height_m=0.3", "time.end_s=0.4",
         "time.averaging_start_s=0.1", "output.snapshot_interval_s=0.1"]
# The case's ten probe windows moved into the 0.3 m riser (tests/case_probes.h).
SMALL += [f"probes[{2 * k + w}].y_m={0.3 * pct / 100:g}"
          for k, pct in enumerate((10, 30, 50, 70, 90)) for w in (0, 1)]


def dominated(i, pts):
    c, e = pts[i]
    return any(j != i and c2 <= c and e2 <= e and (c2 < c or e2 < e)
               for j, (c2, e2) in enumerate(pts))


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ------------------------------------------------------------------------------------------

def write_ens(path, nx, ny, mean, std, n, width=0.08, height=1.2, parcels=None, rpp=100):
    import h5py
    import numpy as np
    x = (np.arange(nx) + 0.5) * width / nx
    y = (np.arange(ny) + 0.5) * height / ny
    with h5py.File(path, "w") as f:
        f["grid/x"] = x
        f["grid/y"] = y
        f["mean/eps_s"] = mean
        if std is not None:
            f["std/eps_s"] = std
        if parcels is not None:  # a run file: time-mean parcels per cell and the case
            f["mean/parcels"] = parcels
            f.attrs["case_textproto"] = np.bytes_(
                f'name: "x"\nparcels {{\n  real_per_parcel: {rpp}\n}}\n'.encode())
        f.attrs["n"] = n


def centres(n, length):
    import numpy as np
    return (np.arange(n) + 0.5) * length / n


class ErrorArithmetic(unittest.TestCase):
    """Known fields and metric rows -> known errors, noise floors and Pareto front."""

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="sa_arith_")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def test_bilinear_is_exact_for_a_linear_field_and_clamps_at_the_walls(self):
        import numpy as np
        xs, ys = centres(4, 0.08), centres(6, 1.2)
        xt, yt = centres(8, 0.08), centres(12, 1.2)
        f = 0.3 + 2.0 * xs[None, :] + 0.5 * ys[:, None]
        g = sa.bilinear(xs, ys, f, xt, yt)
        xc = np.clip(xt, xs[0], xs[-1])
        yc = np.clip(yt, ys[0], ys[-1])
        np.testing.assert_allclose(g, 0.3 + 2.0 * xc[None, :] + 0.5 * yc[:, None], rtol=1e-13)

    def test_pareto_marks_exactly_the_non_dominated_points(self):
        pts = [(10, 0.0), (1, 0.5), (2, 0.2), (3, 0.3), (2, 0.2), (0.5, 0.9), (5, float("nan"))]
        self.assertEqual(set(sa.pareto(pts)), {0, 1, 2, 4, 5})
        # An equal error at a lower cost dominates; equal points do not dominate each other.
        self.assertEqual(set(sa.pareto(pts + [(4, 0.0)])), {1, 2, 4, 5, 7})

    def _stored(self, rungs):
        """rungs: name -> dict(nx, ny, mean, std, runs=[means], metrics={(probe, metric): [..]},
        wall=[..])."""
        ladder = []
        man = {"case": "synthetic", "common": [], "seeds": 2, "reference": "ref", "ladder": ladder,
               "workers": 2, "threads": 1, "nproc": 2, "rungs": {}}
        for k, (name, r) in enumerate(rungs.items()):
            d = os.path.join(self.dir, "rungs", name)
            os.makedirs(d)
            write_ens(os.path.join(d, "ensemble.h5"), r["nx"], r["ny"], r["mean"], r["std"],
                      len(r["runs"]))
            for i, m in enumerate(r["runs"]):
                write_ens(os.path.join(d, f"run-{10 * k + i + 1}.h5"), r["nx"], r["ny"], m, None, 1,
                          parcels=r["parcels"][i] if "parcels" in r else None,
                          rpp=r.get("rpp", 100))
            rows = []
            for i, w in enumerate(r["wall"]):
                rid = f"run-{10 * k + i + 1}"
                rows.append({"run_id": rid, "probe": "", "metric": "wall_time_s", "value": w})
                rows.append({"run_id": rid, "probe": "", "metric": "steps", "value": 1000})
                for (probe, metric), vals in r["metrics"].items():
                    rows.append({"run_id": rid, "probe": probe, "metric": metric, "value": vals[i]})
            with open(os.path.join(d, "metrics.json"), "w") as f:
                json.dump({"rows": rows}, f)
            ladder.append({"name": name, "set": [f"x={k}"], "note": ""})
            man["rungs"][name] = {"state": "done", "ensemble_id": f"ens-{k + 1}", "end_s": 2.0}
        with open(os.path.join(self.dir, "manifest.json"), "w") as f:
            json.dump(man, f)

    def test_known_profiles_give_known_errors_noise_and_front(self):
        import numpy as np
        nx, ny = 8, 12
        y = centres(ny, 1.2)
        base = np.repeat((0.01 * (1 + y))[:, None], nx, axis=1)  # linear in height
        s = 0.002
        std = np.full((ny, nx), s)
        # The coarse rung: 1.2 x the reference's linear field sampled on 4 x 6 centres.
        yc = centres(6, 1.2)
        coarse = np.repeat((1.2 * 0.01 * (1 + yc))[:, None], 4, axis=1)
        m = {("p1", "time_fraction"): [0.09, 0.11], ("p1", "frequency_hz"): [4.0, 4.0],
             ("p2", "time_fraction"): [0.0, 0.0], ("p2", "frequency_hz"): [2.0, 2.0],
             ("p1", "mean_eps_s_in_cluster"): [0.1, 0.1], ("p2", "mean_eps_s_in_cluster"): [0, 0]}
        m_scaled = {k: [v * 1.1 for v in vals] for k, vals in m.items()}
        m_scaled[("p2", "frequency_hz")] = [2.5, 2.5]  # 0.25 off
        rungs = {
            "ref": dict(nx=nx, ny=ny, mean=base, std=std, runs=[base - s / math.sqrt(2),
                                                                base + s / math.sqrt(2)],
                        metrics=m, wall=[100.0, 110.0]),
            "scaled": dict(nx=nx, ny=ny, mean=1.1 * base, std=std,
                           runs=[1.1 * base - s / math.sqrt(2), 1.1 * base + s / math.sqrt(2)],
                           metrics=m_scaled, wall=[10.0, 10.0]),
            "coarse": dict(nx=4, ny=6, mean=coarse, std=np.zeros((6, 4)), runs=[coarse, coarse],
                           metrics=m, wall=[1.0, 3.0]),
            "bad": dict(nx=nx, ny=ny, mean=1.5 * base, std=std, runs=[1.5 * base, 1.5 * base],
                        metrics=m, wall=[50.0, 50.0]),
        }
        self._stored(rungs)
        res = {r["rung"]: r for r in sa.analyze_dir(self.dir)}

        self.assertEqual(res["ref"]["eps_err"], 0.0)
        self.assertEqual(res["ref"]["cluster_err"], 0.0)
        self.assertAlmostEqual(res["scaled"]["eps_err"], 0.1, places=12)
        self.assertAlmostEqual(res["scaled"]["profile_err"], 0.1, places=12)
        self.assertAlmostEqual(res["bad"]["eps_err"], 0.5, places=12)
        # Coarse: exact inside the coarse centres, the edge value at the outer fine rows.
        yclamp = np.clip(y, yc[0], yc[-1])
        expect = np.repeat((1.2 * 0.01 * (1 + yclamp))[:, None], nx, axis=1)
        e = math.sqrt(((expect - base) ** 2).sum() / (base ** 2).sum())
        self.assertAlmostEqual(res["coarse"]["eps_err"], e, places=12)
        self.assertNotAlmostEqual(res["coarse"]["eps_err"], 0.2, places=3)  # the clamped rows
        # Noise floor of the field: sqrt(N (s^2/2 + s^2/2)) / ||ref||.
        floor = math.sqrt(nx * ny * s * s) / math.sqrt((base ** 2).sum())
        self.assertAlmostEqual(res["scaled"]["eps_noise"], floor, places=12)
        self.assertAlmostEqual(res["ref"]["eps_noise"], floor, places=12)
        # Coarse has std 0: only the reference's half of the variance.
        self.assertAlmostEqual(res["coarse"]["eps_noise"], floor / math.sqrt(2), places=12)
        # Profile noise from the runs: per-x sample variance (s^2 over two runs at +-s/sqrt 2).
        rows = y >= 1.2 / 3
        pfloor = math.sqrt(nx * s * s) / math.sqrt(nx * base[rows].mean(axis=0)[0] ** 2)
        self.assertAlmostEqual(res["scaled"]["profile_noise"], pfloor, places=12)
        # Cluster: tf at p1 0.1 (p2's reference tf is 0: left out), freq 0.1 at p1, 0.25 at p2.
        self.assertAlmostEqual(res["scaled"]["cluster_err"], (0.1 + 0.1 + 0.25) / 3, places=12)
        self.assertEqual(res["scaled"]["cluster_skipped"], 1)
        self.assertAlmostEqual(res["scaled"]["tf_err"], 0.1, places=12)
        # Its noise: only p1's tf varies (sd 0.01414 ref, 0.01556 scaled); freq sd 0.
        s0 = np.std([0.09, 0.11], ddof=1)
        s1 = np.std([0.099, 0.121], ddof=1)
        cn = math.sqrt(2 / math.pi) * math.sqrt(s0 ** 2 / 2 + s1 ** 2 / 2) / 0.1 / 3
        self.assertAlmostEqual(res["scaled"]["cluster_noise"], cn, places=12)
        # Cost and the front.
        self.assertEqual(res["coarse"]["wall_s"], 2.0)
        self.assertAlmostEqual(res["ref"]["sim_s_per_wall_s"], 2.0 / 105.0, places=12)
        self.assertEqual({k for k, r in res.items() if r["pareto_eps"]}, {"ref", "scaled", "coarse"})
        rows_csv = read_csv(os.path.join(self.dir, "results.csv"))
        self.assertEqual([r["rung"] for r in rows_csv], ["ref", "scaled", "coarse", "bad"])
        self.assertEqual(float(rows_csv[1]["eps_err"]), res["scaled"]["eps_err"])
        with open(os.path.join(self.dir, "pareto.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        with open(os.path.join(self.dir, "table.md")) as f:
            table = f.read()
        self.assertEqual(sum(1 for ln in table.splitlines() if ln.startswith("| ") and
                             ln.split("|")[1].strip() in res), 4)
        # Picks: the study is the cheapest rung within 2 noise floors in both errors.
        with open(os.path.join(self.dir, "summary.json")) as f:
            picks = json.load(f)["picks"]
        self.assertEqual(picks["eps"]["reference"], "ref")
        self.assertEqual(picks["eps"]["quick_look"], "coarse")  # error 0.2x <= 0.3, cheapest on the front
        # scaled: eps within 2 floors but its cluster error 0.15 is far above its floor 0.004;
        # coarse: eps error 0.2 above 2 x 0.085; so only the reference qualifies.
        self.assertEqual(picks["eps"]["study"], "ref")

    def test_loading_is_the_same_for_a_coarser_grid_with_heavier_parcels(self):
        import numpy as np
        # Reference 8 x 12 with 3 +- 1 parcels of 100 per cell; rung 4 x 6 (cells 4x larger) with
        # 6 +- 2 parcels of 200: the same real particles per area, so the loading error is 0,
        # while eps_s (given here as 1 and 2) differs by 1.
        ones = np.ones((12, 8))
        m = {("p", "frequency_hz"): [1.0, 1.0]}
        self._stored({
            "ref": dict(nx=8, ny=12, mean=ones, std=0 * ones, runs=[ones, ones], metrics=m,
                        wall=[2.0, 2.0], parcels=[2 * ones, 4 * ones], rpp=100),
            "heavy": dict(nx=4, ny=6, mean=2 * np.ones((6, 4)), std=np.zeros((6, 4)),
                          runs=[2 * np.ones((6, 4))] * 2, metrics=m, wall=[1.0, 1.0],
                          parcels=[4 * np.ones((6, 4)), 8 * np.ones((6, 4))], rpp=200)})
        res = {r["rung"]: r for r in sa.analyze_dir(self.dir, draw=False)}
        self.assertAlmostEqual(res["heavy"]["load_err"], 0.0, places=12)
        self.assertAlmostEqual(res["heavy"]["eps_err"], 1.0, places=12)
        # Loading noise: per-cell sample sd of the loading over the runs, 1e4 per m^2 per parcel
        # per 100 at the reference (cell 0.01 x 0.1 m): sd = sqrt(2) parcels -> sqrt(2) * 1e5.
        area = 0.01 * 0.1
        sd_ref = math.sqrt(2) * 100 / area
        sd_rung = math.sqrt(8) * 200 / (4 * area)  # var of (4, 8) = 8 parcels^2
        floor = math.sqrt(96 * (sd_ref ** 2 / 2 + sd_rung ** 2 / 2)) / math.sqrt(96 * (3e5) ** 2)
        self.assertAlmostEqual(res["heavy"]["load_noise"], floor, places=12)

    def test_a_domain_mismatch_is_refused(self):
        import numpy as np
        ok = dict(nx=4, ny=6, mean=np.ones((6, 4)), std=None, runs=[np.ones((6, 4))],
                  metrics={("p", "frequency_hz"): [1.0]}, wall=[1.0])
        self._stored({"ref": ok, "other": dict(ok)})
        write_ens(os.path.join(self.dir, "rungs", "other", "ensemble.h5"), 4, 6, np.ones((6, 4)),
                  None, 1, height=0.6)
        with self.assertRaisesRegex(sa.LadderError, "not the reference's"):
            sa.analyze_dir(self.dir, draw=False)


# ------------------------------------------------------------------------------------------

def binaries():
    bdir = os.environ.get("RISER_BIN_DIR", os.path.join(SOURCE_DIR, "build"))
    return {"riser": os.environ.get("RISER_CLI_BIN", os.path.join(bdir, "client", "riser")),
            "server": os.environ.get("RISER_SERVER_BIN", os.path.join(bdir, "server", "riser-server")),
            "worker": os.environ.get("RISER_WORKER_BIN", os.path.join(bdir, "worker", "riser-worker"))}


def kill_listed(pid_file):
    """SIGKILL every process of the tool's pid file that is still a riser process."""
    if not os.path.exists(pid_file):
        return []
    left = []
    with open(pid_file) as f:
        for line in f:
            pid = int(line)
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as c:
                    if b"riser-" not in c.read():
                        continue
                with open(f"/proc/{pid}/stat") as st:
                    if st.read().split(")")[-1].split()[0] == "Z":
                        continue
                os.kill(pid, signal.SIGKILL)
                left.append(pid)
            except (OSError, ProcessLookupError):
                pass
    return left


class ToolThroughServiceCase(unittest.TestCase):
    """Base of the tests that run a tool (TOOL) which starts its own local service: the built
    binaries, a scratch folder (the DIR_ENV folder under ctest, else a new temporary one) and
    tool(), which runs the tool and stops it with SIGTERM (it then stops its service) if it hangs.
    tests/validation_test.py and tests/stability_service_test.py use it too."""

    TOOL = None
    DIR_ENV = None
    PREFIX = "tool_service_"

    @classmethod
    def setUpClass(cls):
        cls.bins = binaries()
        for k, p in cls.bins.items():
            if not os.access(p, os.X_OK):
                # Under ctest the paths come from the build (RISER_*_BIN): missing is a failure.
                if os.environ.get("RISER_CLI_BIN"):
                    raise AssertionError(f"{k} binary {p} is not an executable")
                raise unittest.SkipTest(f"{k} binary {p} not built")
        base = os.environ.get(cls.DIR_ENV) if cls.DIR_ENV else None
        if base:
            shutil.rmtree(base, ignore_errors=True)
            os.makedirs(base)
            cls.dir = base
        else:
            cls.dir = tempfile.mkdtemp(prefix=cls.PREFIX)

    def tool(self, args, timeout):
        cmd = [PYTHON, self.TOOL] + args
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
        try:
            out, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGTERM)  # the tool stops its service on SIGTERM
            try:
                out, err = p.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                out, err = p.communicate()
            self.fail(f"{' '.join(cmd)} did not finish in {timeout} s:\n{err}")
        return p.returncode, out, err


class TinyLadderThroughLocalService(ToolThroughServiceCase):

    TOOL = TOOL
    DIR_ENV = "RISER_SA_TEST_DIR"
    PREFIX = "sa_service_"

    def bin_args(self):
        return ["--riser", self.bins["riser"], "--server-bin", self.bins["server"],
                "--worker-bin", self.bins["worker"]]

    def test_an_invalid_rung_is_refused_naming_it_before_anything_runs(self):
        ladder = os.path.join(self.dir, "bad_ladder.json")
        with open(ladder, "w") as f:
            json.dump({"rungs": [{"name": "reference", "set": []},
                                 {"name": "broken", "set": ["grid.nx=0"]}]}, f)
        svc = os.path.join(self.dir, "bad-service")
        rc, _, err = self.tool(["run", "--ladder", ladder, "--seeds", "2", "--local-service", svc,
                                "--out", os.path.join(self.dir, "bad-out")] + self.bin_args()
                               + sum((["--set", s] for s in SMALL), []), timeout=60)
        self.assertNotEqual(rc, 0)
        self.assertIn("rung broken", err)
        self.assertIn("validate", err)
        self.assertIn("grid.nx", err)
        self.assertFalse(os.path.exists(os.path.join(svc, "server-data")), "no server may start")

    def test_tiny_ladder_runs_and_analyzes(self):
        ladder = os.path.join(self.dir, "ladder.json")
        with open(ladder, "w") as f:
            json.dump({"reference": "reference", "common": SMALL, "rungs": [
                {"name": "reference", "set": ["grid.nx=20", "grid.ny=60",
                                              "time.adaptive.dt_max_s=1e-4"]},
                {"name": "coarse", "set": ["grid.nx=5", "grid.ny=15"]},
                {"name": "no-collisions", "set": ["models.collisions=COLLISIONS_NONE"]}]}, f)
        svc = os.path.join(self.dir, "service")
        out = os.path.join(self.dir, "out")
        t0 = time.time()
        try:
            rc, _, err = self.tool(["run", "--ladder", ladder, "--seeds", "2", "--workers", "2",
                                    "--local-service", svc, "--out", out, "--max-wait", "200"]
                                   + self.bin_args(), timeout=240)
        finally:
            killed = kill_listed(os.path.join(svc, "pids"))
        self.assertEqual(rc, 0, err)
        self.assertEqual(killed, [], "the tool left service processes running")
        sys.stderr.write(f"run: {time.time() - t0:.1f} s\n")
        rc, table, err = self.tool(["analyze", out], timeout=60)
        self.assertEqual(rc, 0, err)

        rows = read_csv(os.path.join(out, "results.csv"))
        self.assertEqual([r["rung"] for r in rows], ["reference", "coarse", "no-collisions"])
        ref = rows[0]
        self.assertEqual(float(ref["eps_err"]), 0.0)
        self.assertEqual(float(ref["profile_err"]), 0.0)
        self.assertEqual(float(ref["load_err"]), 0.0)
        for r in rows:
            self.assertGreater(float(r["wall_s"]), 0.0, r["rung"])
            self.assertEqual(int(r["seeds"]), 2, r["rung"])
            self.assertTrue(math.isfinite(float(r["eps_noise"])), r["rung"])
        for r in rows[1:]:
            self.assertGreater(float(r["eps_err"]), 0.0, r["rung"])
        for key, col in (("eps_err", "pareto_eps"), ("cluster_err", "pareto_cluster"),
                         ("load_err", "pareto_load")):
            pts = [(float(r["wall_s"]), float(r[key])) for r in rows]
            for i, r in enumerate(rows):
                if math.isnan(pts[i][1]):
                    self.assertEqual(r[col], "False")
                    continue
                self.assertEqual(r[col] == "True", not dominated(i, pts),
                                 f"{r['rung']} {col}: {pts}")
        self.assertTrue(os.path.getsize(os.path.join(out, "pareto.png")) > 1000)
        self.assertIn("| reference |", table)
        for name in ("reference", "coarse", "no-collisions"):
            self.assertTrue(os.path.exists(os.path.join(out, "rungs", name, "ensemble.h5")))
        with open(os.path.join(out, "manifest.json")) as f:
            self.assertTrue(json.load(f)["complete"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
