#!/usr/bin/python3
"""Tests of `riser report` (client/report/riser_report.py) on synthetic result files.

The files are written here with h5py in the public HDF5 layout of issue 6, so no solver run is
needed. Run: /usr/bin/python3 tests/report_test.py   (unittest; exit 0 when all pass)
Also: /usr/bin/python3 tests/report_test.py --write-synthetic OUT.h5   (used by
tests/report_command_test.cpp to get the same file).
"""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.environ.get("RISER_SOURCE_DIR", os.path.dirname(HERE))
SCRIPT = os.environ.get("RISER_REPORT_SCRIPT",
                        os.path.join(SOURCE_DIR, "client", "report", "riser_report.py"))
PYTHON = "/usr/bin/python3"

# Metric values chosen to print exactly with 4 significant digits.
METRICS = {
    "centre_y10": dict(count=5, time_fraction=0.125, frequency_hz=2.5, mean_duration_s=0.05,
                       mean_eps_s_in_cluster=0.1875, threshold=0.0625, dominant_hz=1.25,
                       wavelet_hz=3.75),
    "centre_y50": dict(count=3, time_fraction=0.0625, frequency_hz=1.5, mean_duration_s=0.04125,
                       mean_eps_s_in_cluster=0.09375, threshold=0.03125, dominant_hz=0.75,
                       wavelet_hz=1.875),
    "wall_y10": dict(count=8, time_fraction=0.21875, frequency_hz=4.0, mean_duration_s=0.0546875,
                     mean_eps_s_in_cluster=0.3125, threshold=0.15625, dominant_hz=2.25,
                     wavelet_hz=4.375),
    "wall_y50": dict(count=0, time_fraction=0.0, frequency_hz=0.0, mean_duration_s=0.0,
                     mean_eps_s_in_cluster=0.0, threshold=0.046875, dominant_hz=0.5,
                     wavelet_hz=1.625),
}
EXPECTED_PNGS = [
    "fig04_snapshots.png", "fig05_track.png", "fig06_eps_wall.png", "fig07_eps_centre.png",
    "fig08_mean_eps_profiles.png", "fig09_probe_velocities.png",
    "fig10_mean_vp_y_profiles.png", "fig11_velocity_histograms.png",
    "fig12_granular_temperature.png", "fig13_collision_frequency.png",
    "fig15_cluster_time_fraction.png", "fig16_cluster_frequency.png",
    "fig17_cluster_mean_eps.png", "fig19_psd.png", "fig20_wavelet_wall_y50.png",
]


def write_synthetic(path, short=False):
    """A small riser result in the contract layout. short=True: a run too short for the
    cluster, spectrum and wavelet analysis (those groups absent) with empty bins."""
    import h5py
    import numpy as np
    rng = np.random.default_rng(7)
    nx, ny = 8, 40
    width, height = 0.08, 1.0
    x = (np.arange(nx) + 0.5) * width / nx
    y = (np.arange(ny) + 0.5) * height / ny
    rate = 128.0
    ns = 2 if short else 512
    t = 0.5 + np.arange(ns) / rate
    with h5py.File(path, "w") as f:
        f.attrs["case_textproto"] = np.bytes_('name: "synthetic"\ndescription: "report test"\n')
        f.attrs["case_sha256"] = np.bytes_("0" * 64)
        f.attrs["seed"] = 3
        f.attrs["solver_version"] = np.bytes_("riser test")
        f.attrs["wall_time_s"] = np.array([1.5])
        f.attrs["steps"] = 1000
        f["grid/x"] = x
        f["grid/y"] = y
        X, Y = np.meshgrid(x, y)
        core = 1.0 + 2.0 * ((X - width / 2) / (width / 2)) ** 2
        f["mean/eps_s"] = 0.02 * core * (1.2 - Y)
        f["mean/vp_x"] = 0.01 * np.sin(X * 40)
        vpy = 3.0 - 2.0 * ((X - width / 2) / (width / 2)) ** 2
        f["mean/vp_y"] = vpy
        f["mean/ug_x"] = np.zeros((ny, nx))
        f["mean/ug_y"] = vpy + 1.5
        par = np.ones((ny, nx))
        par[0, 0] = 0
        f["mean/parcels"] = par
        f["probes/time"] = t
        for name in METRICS:
            fam, pct = name.split("_y")
            px = width / 2 if fam == "centre" else 0.005
            py = float(pct) / 100 * height
            base = 0.05 if fam == "centre" else 0.12
            eps = base + 0.02 * np.sin(2 * np.pi * 1.25 * t) + 0.01 * rng.standard_normal(ns)
            eps = np.clip(eps, 0, 0.6)
            ds = f.create_dataset(f"probes/{name}/eps_s", data=eps)
            ds.attrs["x"] = np.array([px])
            ds.attrs["y"] = np.array([py])
            n_par = rng.integers(0, 4, ns).astype(float)
            f[f"probes/{name}/parcels"] = n_par
            f[f"probes/{name}/vp_x"] = np.where(n_par > 0, 0.2 * rng.standard_normal(ns), 0.0)
            f[f"probes/{name}/vp_y"] = np.where(n_par > 0, 3 + rng.standard_normal(ns), 0.0)
            if short:
                continue
            m = METRICS[name]
            c = f.create_group(f"clusters/{name}")
            c.attrs["count"] = m["count"]
            for k in ("time_fraction", "frequency_hz", "mean_duration_s",
                      "mean_eps_s_in_cluster", "threshold"):
                c.attrs[k] = np.array([m[k]])
            c.attrs["sigma_multiplier"] = np.array([2.0])
            c.attrs["observation_s"] = np.array([ns / rate])
            starts = np.linspace(0.1, 3.0, m["count"])
            c["start_s"] = starts
            c["end_s"] = starts + m["mean_duration_s"]
            fr = np.arange(65) * rate / 128
            psd = 1e-4 / (1 + (fr - m["dominant_hz"]) ** 2)
            s = f.create_group(f"spectra/{name}")
            s["freq_hz"] = fr
            s["psd"] = psd
            s.attrs["dominant_hz"] = np.array([m["dominant_hz"]])
            w = f.create_group(f"wavelet/{name}")
            levels = 4
            rest = eps.copy()
            for lvl in range(1, levels + 1):
                d = 0.5 ** lvl * 0.01 * np.sin(2 * np.pi * rate / 2 ** (lvl + 1) * t)
                rest = rest - d
                ds = w.create_dataset(f"detail_{lvl}", data=d)
                ds.attrs["band_hz"] = np.array([rate / 2 ** (lvl + 1), rate / 2 ** lvl])
            ds = w.create_dataset(f"approx_{levels}", data=rest)
            ds.attrs["band_hz"] = np.array([0.0, rate / 2 ** (levels + 1)])
            w.attrs["wavelet"] = np.bytes_("db4")
            w.attrs["levels"] = levels
            w.attrs["mode"] = np.bytes_("periodization")
            w.attrs["cluster_level"] = 3  # detail_3: 8-16 Hz at 128 Hz
            w.attrs["cluster_frequency_hz"] = np.array([m["wavelet_hz"]])
        nb = 12
        edges = np.linspace(0, 0.6, nb + 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
        count = np.where(np.arange(nb) < (2 if short else 8), 100.0, 0.0)
        if short:
            count[:] = 0.0
        f["granular/eps_s_edges"] = edges
        f["granular/eps_s_bin"] = centres
        f["granular/theta"] = np.where(count > 0, 0.01 * centres * (0.6 - centres) * 10, 0.0)
        f["granular/count"] = count
        f["collisions/eps_s_bin"] = centres
        f["collisions/frequency"] = np.where(count > 0, 1e3 * centres / (1 - centres / 0.63), 0)
        f["collisions/frequency_g0_1"] = np.where(count > 0, 1e3 * centres, 0.0)
        f["collisions/ktgf"] = np.where(count > 0, 1.2e3 * centres, 0.0)
        f["collisions/count"] = count
        for comp, (lo, hi, mu, sd) in {"vp_x": (-2, 2, 0.0, 0.3),
                                       "vp_y": (-2, 8, 3.0, 1.0)}.items():
            e = np.linspace(lo, hi, 81)
            cc = 0.5 * (e[:-1] + e[1:])
            counts = np.round(1e4 * np.exp(-0.5 * ((cc - mu) / sd) ** 2))
            g = f.create_group(f"histograms/{comp}")
            g["edges"] = e
            g["counts"] = counts
            g.attrs["mean"] = np.array([mu])
            g.attrs["sigma"] = np.array([sd])
        if not short:
            for tid in ("3", "11"):
                n = 40 if tid == "3" else 20
                tt = 0.5 + np.arange(n) * 0.01
                f[f"tracks/{tid}/t"] = tt
                f[f"tracks/{tid}/x"] = 0.04 + 0.01 * np.sin(tt * 10)
                f[f"tracks/{tid}/y"] = 0.1 + 2.0 * (tt - 0.5)
                f[f"tracks/{tid}/vx"] = 0.1 * np.cos(tt * 10)
                f[f"tracks/{tid}/vy"] = 2.0 + 0.1 * np.sin(tt * 20)
            for k in range(3):
                g = f.create_group(f"snapshots/{k}")
                g.attrs["time_s"] = np.array([0.5 + k * 0.25])
                g["eps_s"] = np.clip(0.02 * core * (1.2 - Y) + 0.01 * rng.random((ny, nx)), 0, 1)
                g["ug_x"] = 0.1 * rng.standard_normal((ny, nx))
                g["ug_y"] = vpy + 1.5
                g["vp_x"] = 0.1 * rng.standard_normal((ny, nx))
                g["vp_y"] = vpy
        f.create_group("mass_balance").attrs["mass_in_kg"] = np.array([0.5])
        f.create_group("timings").attrs["gas_s"] = np.array([0.25])


def run_report(result, out_dir, *extra):
    return subprocess.run([PYTHON, SCRIPT, result, "-o", out_dir, *extra],
                          capture_output=True, text=True, timeout=300)


def fmt4(v):
    if float(v).is_integer():
        return str(int(v))
    return f"{v:.4g}"


class ReportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="riser-report-test-")
        cls.full = os.path.join(cls.tmp, "full.h5")
        write_synthetic(cls.full)
        cls.out = os.path.join(cls.tmp, "full_out")
        cls.proc = run_report(cls.full, cls.out)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def page(self, name):
        with open(os.path.join(self.out, name), encoding="utf-8") as fh:
            return fh.read()

    def test_full_run_exits_zero(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr + self.proc.stdout)
        self.assertIn("index.html", self.proc.stdout)

    def test_every_figure_is_a_png(self):
        for name in EXPECTED_PNGS:
            path = os.path.join(self.out, name)
            self.assertTrue(os.path.isfile(path), f"{name} missing; stdout:\n{self.proc.stdout}")
            with open(path, "rb") as fh:
                self.assertEqual(fh.read(8), b"\x89PNG\r\n\x1a\n", name)
            self.assertGreater(os.path.getsize(path), 2000, name)

    def test_pages_list_figures_and_metrics(self):
        for page in ("index.html", "report.md"):
            text = self.page(page)
            for name in EXPECTED_PNGS:
                self.assertIn(name, text, f"{page} does not show {name}")
            self.assertNotIn("skipped", text.lower(), page)
            for probe, m in METRICS.items():
                self.assertIn(probe, text, page)
                for key in ("time_fraction", "frequency_hz", "mean_duration_s", "threshold",
                            "dominant_hz", "wavelet_hz"):
                    self.assertIn(fmt4(m[key]), text, f"{page}: {probe} {key}")
                if m["count"] > 0:
                    self.assertIn(fmt4(m["mean_eps_s_in_cluster"]), text, f"{page}: {probe}")
            # the wavelet band of the cluster level (detail_4 = 8-16 Hz at 128 Hz sampling)
            self.assertIn("8–16", text, page)
            self.assertIn("synthetic", text, page)

    def test_table_rows_hold_the_values_in_order(self):
        md = self.page("report.md")
        row = next(line for line in md.splitlines() if line.startswith("| wall_y10 |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        self.assertEqual(cells, ["wall_y10", "0.005", "0.1", "8", "0.2188", "4", "0.05469",
                                 "0.3125", "0.1562", "2.25", "4.375", "8–16"])
        row = next(line for line in md.splitlines() if line.startswith("| wall_y50 |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        self.assertEqual(cells[3], "0")
        self.assertEqual(cells[7], "–")  # no cluster: no mean eps_s inside one

    def test_zero_count_bins_left_out(self):
        md = self.page("report.md")
        self.assertIn("(8 non-empty bins)", md)  # Fig. 12 and 13 captions

    def test_longest_track_is_drawn(self):
        self.assertIn("Tracked parcel 3 (40 samples)", self.page("report.md"))

    def test_main_in_process(self):
        sys.dont_write_bytecode = True
        sys.path.insert(0, os.path.dirname(SCRIPT))
        try:
            import riser_report
        finally:
            sys.path.pop(0)
        out = os.path.join(self.tmp, "inproc")
        rc = riser_report.main([self.full, "-o", out, "--wavelet-probe", "centre_y10",
                                "--max-snapshots", "1"])
        self.assertEqual(rc, 0)
        self.assertTrue(os.path.isfile(os.path.join(out, "fig20_wavelet_centre_y10.png")))
        self.assertEqual(riser_report.main([os.path.join(self.tmp, "nope.h5"), "-o", out]), 2)

    def test_short_run_skips_with_reasons(self):
        short = os.path.join(self.tmp, "short.h5")
        write_synthetic(short, short=True)
        out = os.path.join(self.tmp, "short_out")
        p = run_report(short, out)
        self.assertEqual(p.returncode, 0, p.stderr + p.stdout)
        for page in ("index.html", "report.md"):
            with open(os.path.join(out, page), encoding="utf-8") as fh:
                text = fh.read()
            for num in (4, 5, 12, 13, 15, 16, 17, 19, 20):
                self.assertRegex(text, rf"Fig\. {num} \([^)]*\) skipped: \S", f"{page}: {num}")
            self.assertIn("no /clusters in the file", text)
            self.assertIn("No cluster, spectrum or wavelet metrics", text)
        for name in ("fig08_mean_eps_profiles.png", "fig11_velocity_histograms.png"):
            self.assertTrue(os.path.isfile(os.path.join(out, name)), name)

    def test_bad_inputs_exit_2(self):
        out = os.path.join(self.tmp, "bad_out")
        p = run_report(os.path.join(self.tmp, "missing.h5"), out)
        self.assertEqual(p.returncode, 2)
        self.assertIn("no such file", p.stderr)
        text = os.path.join(self.tmp, "text.h5")
        with open(text, "w") as fh:
            fh.write("not hdf5\n")
        p = run_report(text, out)
        self.assertEqual(p.returncode, 2)
        self.assertIn("not an HDF5 file", p.stderr)
        import h5py
        other = os.path.join(self.tmp, "other.h5")
        with h5py.File(other, "w") as f:
            f["data"] = [1, 2, 3]
        p = run_report(other, out)
        self.assertEqual(p.returncode, 2)
        self.assertIn("not a riser result", p.stderr)
        p = subprocess.run([PYTHON, SCRIPT, self.full], capture_output=True, text=True)
        self.assertEqual(p.returncode, 2)  # -o missing

    def test_unwritable_output_exits_3(self):
        blocker = os.path.join(self.tmp, "a_file")
        with open(blocker, "w") as fh:
            fh.write("x")
        p = run_report(self.full, os.path.join(blocker, "sub"))
        self.assertEqual(p.returncode, 3, p.stderr)
        self.assertIn("cannot write", p.stderr)


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--write-synthetic":
        write_synthetic(sys.argv[2])
        sys.exit(0)
    unittest.main()
