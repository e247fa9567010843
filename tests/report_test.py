#!/usr/bin/python3
"""Tests of `riser report` (client/report/riser_report.py) on synthetic result files.

The files are written here with h5py in the public HDF5 result layout with the noise null
model, probe windows and significance attributes (write_synthetic), or without them as older
results are (legacy=True), so no solver run is needed.
Run: /usr/bin/python3 tests/report_test.py   (unittest; exit 0 when all pass)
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

# Metric values chosen to print exactly with 4 significant digits. The null-model fields:
# centre_y50 is noise-dominated and its PSD peak not significant (no dominant_hz in the file);
# wall_y50 has no wavelet cluster band (no cluster_frequency_hz); a legacy file has neither.
METRICS = {
    "centre_y10": dict(count=5, time_fraction=0.125, frequency_hz=2.5, mean_duration_s=0.05,
                       mean_eps_s_in_cluster=0.1875, threshold=0.0625, dominant_hz=1.25,
                       wavelet_hz=3.75, noise=0, null_time_fraction=0.03125,
                       null_frequency_hz=0.625, mean_parcels=12.5, dispersion=6.25,
                       significant=True, band=True),
    "centre_y50": dict(count=3, time_fraction=0.0625, frequency_hz=1.5, mean_duration_s=0.04125,
                       mean_eps_s_in_cluster=0.09375, threshold=0.03125, dominant_hz=0.75,
                       wavelet_hz=1.875, noise=1, null_time_fraction=0.05859375,
                       null_frequency_hz=1.4375, mean_parcels=2.375, dispersion=1.3125,
                       significant=False, band=True,
                       reason="counting noise: variance 1.3 x the Poisson floor (< 2)"),
    "wall_y10": dict(count=8, time_fraction=0.21875, frequency_hz=4.0, mean_duration_s=0.0546875,
                     mean_eps_s_in_cluster=0.3125, threshold=0.15625, dominant_hz=2.25,
                     wavelet_hz=4.375, noise=0, null_time_fraction=0.046875,
                     null_frequency_hz=1.125, mean_parcels=31.25, dispersion=9.5,
                     significant=True, band=True),
    "wall_y50": dict(count=0, time_fraction=0.0, frequency_hz=0.0, mean_duration_s=0.0,
                     mean_eps_s_in_cluster=0.0, threshold=0.046875, dominant_hz=0.5,
                     wavelet_hz=1.625, noise=0, null_time_fraction=0.0078125,
                     null_frequency_hz=0.25, mean_parcels=18.75, dispersion=3.5,
                     significant=True, band=False),
}
EXPECTED_PNGS = [
    "fig04_snapshots.png", "fig05_track.png", "fig06_eps_wall.png", "fig07_eps_centre.png",
    "fig08_mean_eps_profiles.png", "fig09_probe_velocities.png",
    "fig10_mean_vp_y_profiles.png", "fig11_velocity_histograms.png",
    "fig12_granular_temperature.png", "fig13_collision_frequency.png",
    "fig15_cluster_time_fraction.png", "fig16_cluster_frequency.png",
    "fig17_cluster_mean_eps.png", "fig19_psd.png", "fig20_wavelet_wall_y50.png",
    "fig22_axial_pressure.png",
]

# The axial pressure profiles of the synthetic riser (H = 1 m): linear in the upper half, with a
# steeper acceleration zone below H/2 so that a fit over every row would give another slope.
# Upper half: dp/dy = -300 Pa/m (gas), -200 Pa/m (weight); bottom row (y = 0.0125 m): 540 Pa.
def pressure_profile(y, height):
    import numpy as np
    return 300.0 * (height - y) + 500.0 * np.maximum(0.0, 0.5 * height - y)


def weight_profile(y, height):
    import numpy as np
    return 200.0 * (height - y) + 100.0 * np.maximum(0.0, 0.5 * height - y)


def write_synthetic(path, short=False, legacy=False, pressure=True, weight=False):
    """A small riser result in the contract layout. short=True: a run too short for the
    cluster, spectrum and wavelet analysis (those groups absent) with empty bins. legacy=True:
    without the noise null model, probe-window attributes and significance attributes (as
    results written before them), dominant_hz and cluster_frequency_hz always present.
    pressure=True: /mean/p and /mean/p_axial (pressure_profile); weight=True: also
    /mean/p_axial_weight (weight_profile)."""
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
        f.attrs["case_textproto"] = np.bytes_(
            'name: "synthetic"\ndescription: "report test"\n'
            f'geometry {{ width_m: {width} height_m: {height} }}\n'
            'probes { name: "centre_y10" x_m: 0.04 y_m: 0.1 width_m: 0.01 height_m: 0.02 }\n')
        f.attrs["case_sha256"] = np.bytes_("0" * 64)
        # A seed above 2^63, as half of SplitMix64's are: uint64 in the current layout; legacy
        # files stored the int64 with its bits (2^64 - 10451216379200822465).
        f.attrs["seed"] = (np.int64(-7995527694508729151) if legacy
                           else np.uint64(10451216379200822465))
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
        if pressure:
            pa = pressure_profile(y, height)
            # a lateral variation of zero row mean, so that p_axial is the row mean of p
            f["mean/p"] = pa[:, None] + 4.0 * np.cos(2 * np.pi * (X - width / 2) / width)
            f["mean/p_axial"] = pa
            f["mean/p"].attrs["units"] = "Pa, relative to gas.outlet_pressure_pa"
        if weight:
            f["mean/p_axial_weight"] = weight_profile(y, height)
            f["mean/p_axial_weight"].attrs["units"] = np.bytes_("Pa")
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
            m = METRICS[name]
            if not legacy:
                pg = f[f"probes/{name}"]
                f[f"probes/{name}/parcels_poisson_var"] = 0.5 * n_par
                for k, v in (("x_m", px), ("y_m", py), ("window_x0_m", px - 0.005),
                             ("window_x1_m", px + 0.005), ("window_y0_m", py - 0.0125),
                             ("window_y1_m", py + 0.0125), ("radius_m", 0.0),
                             ("window_area_m2", 0.01 * 0.025), ("averaging_s", 1 / rate),
                             ("mean_parcels", m["mean_parcels"]),
                             ("poisson_variance_parcels", 0.5 * m["mean_parcels"]),
                             ("effective_parcels", 2 * m["mean_parcels"]),
                             ("variance_parcels", 0.5 * m["mean_parcels"] * m["dispersion"]),
                             ("dispersion_index", m["dispersion"])):
                    pg.attrs[k] = np.float64(v)
                pg.attrs["window"] = "rectangle"
                pg.attrs["averaging"] = "SAMPLE_INTERVAL"
            if short:
                continue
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
            if not legacy:
                c.attrs["noise_dominated"] = np.int64(m["noise"])
                c.attrs["noise_reason"] = m.get("reason", "")
                c.attrs["null_time_fraction"] = np.float64(m["null_time_fraction"])
                c.attrs["null_frequency_hz"] = np.float64(m["null_frequency_hz"])
                c.attrs["null_mean_duration_s"] = np.float64(0.03)
                c.attrs["null_frequency_sd_hz"] = np.float64(0.25)
                c.attrs["null_mean_duration_sd_s"] = np.float64(0.01)
                c.attrs["null_time_fraction_sd"] = np.float64(0.01)
                c.attrs["frequency_z"] = np.float64(
                    (m["frequency_hz"] - m["null_frequency_hz"]) / 0.25)
                c.attrs["null_permutations"] = np.int64(20)
                c.attrs["null_seed"] = np.int64(1)
                c.attrs["dispersion_index"] = np.float64(m["dispersion"])
            fr = np.arange(65) * rate / 128
            psd = 1e-4 / (1 + (fr - m["dominant_hz"]) ** 2)
            s = f.create_group(f"spectra/{name}")
            s["freq_hz"] = fr
            s["psd"] = psd
            if legacy or m["significant"]:
                s.attrs["dominant_hz"] = np.array([m["dominant_hz"]])
            if not legacy:
                s["periodogram_freq_hz"] = np.arange(257) * rate / 512
                s["periodogram"] = 1e-4 / (1 + (s["periodogram_freq_hz"][()]
                                                - m["dominant_hz"]) ** 2)
                s.attrs["white_noise_psd"] = np.float64(2 * float(np.var(eps)) / rate)
                s.attrs["peak_hz"] = np.float64(m["dominant_hz"])
                s.attrs["peak_p"] = np.float64(1e-8 if m["significant"] else 0.4)
                s.attrs["periodogram_peak_hz"] = np.float64(m["dominant_hz"])
                s.attrs["periodogram_peak_p"] = np.float64(1e-6 if m["significant"] else 0.5)
                s.attrs["dominant_significant"] = np.int64(m["significant"])
                s.attrs["periodogram_dominant_significant"] = np.int64(m["significant"])
                if m["significant"]:
                    s.attrs["periodogram_dominant_hz"] = np.float64(m["dominant_hz"])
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
            if legacy:
                w.attrs["cluster_level"] = 3  # detail_3: 8-16 Hz at 128 Hz
                w.attrs["cluster_frequency_hz"] = np.array([m["wavelet_hz"]])
            else:
                var = np.array([float(np.var(w[f"detail_{j}"][()]))
                                for j in range(1, levels + 1)])
                white = np.full(levels, var.mean())
                sd = 0.1 * white
                p_level = np.ones(levels)
                if m["band"]:
                    p_level[2] = 1e-5
                sig = (p_level < 0.01).astype(float)
                w["level_variance"] = var
                w["white_noise_variance"] = white
                w["null_sd"] = sd
                w["level_p"] = p_level
                w["significant"] = sig
                w.attrs["cluster_level"] = np.int64(3 if m["band"] else 0)
                w.attrs["has_cluster_band"] = np.int64(1 if m["band"] else 0)
                if m["band"]:
                    w.attrs["cluster_frequency_hz"] = np.float64(m["wavelet_hz"])
                    w.attrs["cluster_band_hz"] = np.array([8.0, 16.0])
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
        if not legacy:
            # Binned on the DSMC's eps_s: 6 of the 12 bins filled, Eq. 32 at every probe.
            dcount = np.where(np.arange(nb) < 6, 50.0, 0.0)
            f["collisions_dsmc_eps/eps_s_bin"] = centres
            f["collisions_dsmc_eps/frequency"] = np.where(dcount > 0, 1.1e3 * centres, 0)
            f["collisions_dsmc_eps/frequency_g0_1"] = np.where(dcount > 0, 0.9e3 * centres, 0)
            f["collisions_dsmc_eps/ktgf"] = np.where(dcount > 0, 0.7e3 * centres, 0)
            f["collisions_dsmc_eps/theta"] = np.where(dcount > 0, 0.02, 0)
            f["collisions_dsmc_eps/count"] = dcount
            for name in METRICS:
                f[f"probes/{name}"].attrs["theta_eq32_m2_s2"] = np.float64(0.05)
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


# Columns of the metric table (report.md), by position.
COL_ORDER = ["probe", "x", "y", "noise", "count", "time_fraction", "null_tf", "frequency",
             "null_f", "duration", "mean_eps", "threshold", "parcels", "dispersion", "dominant",
             "wavelet", "band"]
COL = {k: i for i, k in enumerate(COL_ORDER)}


def read(path):
    with open(path, encoding="utf-8") as fh:
        return fh.read()


def import_report():
    sys.dont_write_bytecode = True
    sys.path.insert(0, os.path.dirname(SCRIPT))
    try:
        import riser_report
    finally:
        sys.path.pop(0)
    return riser_report


def figure_texts(result, out_dir):
    """Every text drawn on each figure (titles, axis labels, legend entries, annotations), one
    string per file name, from riser_report.main run in-process with savefig wrapped."""
    rr = import_report()
    texts = {}
    saved = rr.savefig

    def recording_savefig(fig, out, name):
        import matplotlib.text
        texts[name] = "\n".join(t.get_text() for t in fig.findobj(matplotlib.text.Text))
        return saved(fig, out, name)

    rr.savefig = recording_savefig
    try:
        rcs = [rr.main([result, "-o", out_dir]),
               rr.main([result, "-o", out_dir, "--wavelet-probe", "centre_y50"])]
    finally:
        rr.savefig = saved
    if rcs != [0, 0]:
        raise AssertionError(f"riser_report.main returned {rcs}")
    return texts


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
                keys = ["time_fraction", "frequency_hz", "mean_duration_s", "threshold",
                        "null_time_fraction", "null_frequency_hz", "mean_parcels", "dispersion"]
                keys += ["dominant_hz"] if m["significant"] else []
                keys += ["wavelet_hz"] if m["band"] else []
                for key in keys:
                    self.assertIn(fmt4(m[key]), text, f"{page}: {probe} {key}")
                if m["count"] > 0:
                    self.assertIn(fmt4(m["mean_eps_s_in_cluster"]), text, f"{page}: {probe}")
            # the seed exactly (not "1.045e+19"), and the command that repeats the run
            self.assertIn("10451216379200822465", text, page)
            self.assertIn("riser reproduce full.h5", text, page)
            # the wavelet band of the cluster level (detail_4 = 8-16 Hz at 128 Hz sampling)
            self.assertIn("8–16", text, page)
            self.assertIn("synthetic", text, page)

    def md_row(self, probe, out=None):
        md = self.page("report.md") if out is None else read(os.path.join(out, "report.md"))
        row = next(line for line in md.splitlines() if line.startswith(f"| {probe} |"))
        return [c.strip() for c in row.strip("|").split("|")]

    def test_table_rows_hold_the_values_in_order(self):
        self.assertEqual(self.md_row("wall_y10"),
                         ["wall_y10", "0.005", "0.1", "no", "8", "0.2188", "0.04688", "4",
                          "1.125", "0.05469", "0.3125", "0.1562", "31.25", "9.5", "2.25",
                          "4.375", "8–16"])
        cells = self.md_row("wall_y50")
        self.assertEqual(cells[COL["count"]], "0")
        self.assertEqual(cells[COL["mean_eps"]], "–")  # no cluster: no mean eps_s inside one

    def test_table_flags_noise_dominated_probes(self):
        for probe, m in METRICS.items():
            self.assertEqual(self.md_row(probe)[COL["noise"]], "yes" if m["noise"] else "no",
                             probe)
        html_text = self.page("index.html")
        self.assertIn('<tr class="noise"><td>centre_y50</td><td>', html_text)
        self.assertEqual(html_text.count('<tr class="noise">'), 1)
        for page in ("index.html", "report.md"):
            text = self.page(page)
            # the legend under the table, and the flagged probe's reason
            self.assertIn("noise = yes marks a noise-dominated probe (null model)", text, page)
            self.assertIn("Poisson counting floor", text, page)
            self.assertIn("docs/analysis.md", text, page)
            self.assertIn("Noise-dominated probes:", text, page)
            self.assertIn("centre_y50: counting noise: variance 1.3 x the Poisson floor (&lt; 2)"
                          if page == "index.html" else
                          "centre_y50: counting noise: variance 1.3 x the Poisson floor (< 2)",
                          text, page)

    def test_table_says_none_and_no_band(self):
        cells = self.md_row("centre_y50")  # PSD peak not significant: no dominant_hz
        self.assertEqual(cells[COL["dominant"]], "none (not significant)")
        self.assertEqual(cells[COL["wavelet"]], "1.875")
        self.assertEqual(cells[COL["band"]], "8–16")
        cells = self.md_row("wall_y50")  # no wavelet cluster band
        self.assertEqual(cells[COL["dominant"]], "0.5")
        self.assertEqual(cells[COL["wavelet"]], "no band")
        self.assertEqual(cells[COL["band"]], "–")
        html_text = self.page("index.html")
        self.assertIn("<td>none (not significant)</td>", html_text)
        self.assertIn("<td>no band</td>", html_text)

    def test_figures_mark_noise_dominated_probes(self):
        texts = figure_texts(self.full, os.path.join(self.tmp, "texts"))
        for name in ("fig15_cluster_time_fraction.png", "fig16_cluster_frequency.png",
                     "fig17_cluster_mean_eps.png"):
            self.assertIn("noise-dominated (null model)", texts[name], name)
        self.assertIn("noise-dominated (null model)", texts["fig07_eps_centre.png"])
        self.assertIn("centre_y50\ny=0.5 m\n(noise-dominated)", texts["fig07_eps_centre.png"])
        self.assertNotIn("noise-dominated", texts["fig06_eps_wall.png"])
        psd = texts["fig19_psd.png"]
        self.assertIn("centre_y50 (noise-dominated), no significant peak", psd)
        self.assertIn("wall_y10, dominant 2.25 Hz", psd)
        self.assertIn("dashed: white-noise level", psd)
        self.assertIn("no cluster band", texts["fig20_wavelet_wall_y50.png"])
        self.assertNotIn("(clusters)", texts["fig20_wavelet_wall_y50.png"])
        self.assertIn("p = 1e-05 *", texts["fig20_wavelet_centre_y50.png"])
        self.assertIn("(clusters)", texts["fig20_wavelet_centre_y50.png"])
        self.assertIn("centre_y50 (noise-dominated)", texts["fig20_wavelet_centre_y50.png"])
        md = self.page("report.md")
        self.assertIn("Hollow markers: noise-dominated probes (null model): centre_y50.", md)
        self.assertIn("no level is marked as the cluster band", md)  # Fig. 20 at wall_y50

    def test_legacy_file_without_null_model(self):
        legacy = os.path.join(self.tmp, "legacy.h5")
        write_synthetic(legacy, legacy=True)
        out = os.path.join(self.tmp, "legacy_out")
        p = run_report(legacy, out)
        self.assertEqual(p.returncode, 0, p.stderr + p.stdout)
        self.assertEqual(p.stderr, "")
        for name in EXPECTED_PNGS:
            self.assertTrue(os.path.isfile(os.path.join(out, name)), name)
        for page in ("index.html", "report.md"):
            text = read(os.path.join(out, page))
            self.assertNotIn("skipped", text.lower(), page)
            self.assertNotIn("Noise-dominated probes:", text, page)
            self.assertNotIn("Hollow markers", text, page)
            self.assertNotIn("none (not significant)", text, page)
            self.assertNotIn("no band", text, page)
            self.assertIn("10451216379200822465", text, page)  # the signed seed's bits
        for probe, m in METRICS.items():
            cells = self.md_row(probe, out)
            self.assertEqual(len(cells), len(COL_ORDER))
            self.assertEqual(cells[COL["noise"]], "", probe)  # unknown: blank
            for key in ("null_tf", "null_f", "parcels", "dispersion"):
                self.assertEqual(cells[COL[key]], "–", f"{probe} {key}")
            self.assertEqual(cells[COL["dominant"]], fmt4(m["dominant_hz"]), probe)
            self.assertEqual(cells[COL["wavelet"]], fmt4(m["wavelet_hz"]), probe)
            self.assertEqual(cells[COL["band"]], "8–16", probe)
        texts = figure_texts(legacy, os.path.join(self.tmp, "legacy_texts"))
        for name, text in texts.items():
            self.assertNotIn("noise-dominated", text, name)
        self.assertIn("(clusters)", texts["fig20_wavelet_wall_y50.png"])
        self.assertIn("wall_y50, dominant 0.5 Hz", texts["fig19_psd.png"])

    def test_zero_count_bins_left_out(self):
        md = self.page("report.md")
        self.assertIn("(8 non-empty bins)", md)  # Fig. 12 and 13 captions

    def test_fig12_has_the_point_temperature_and_fig13_the_dsmc_binning(self):
        md = self.page("report.md")
        self.assertIn(f"θ at {len(METRICS)} probes from the velocity histograms", md)
        self.assertIn("binned on the DSMC's own eps_s of each cell (6 non-empty bins)", md)

    def test_longest_track_is_drawn(self):
        self.assertIn("Tracked parcel 3 (40 samples)", self.page("report.md"))

    def test_main_in_process(self):
        riser_report = import_report()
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

    def axial_caption(self, out):
        md = read(os.path.join(out, "report.md"))
        head = "### Fig. 22: Axial gas pressure"
        self.assertIn(head, md)
        block = md.split(head, 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]
        self.assertIn("![Fig. 22](fig22_axial_pressure.png)", block)
        return block

    def test_axial_pressure_figure(self):
        path = os.path.join(self.out, "fig22_axial_pressure.png")
        self.assertTrue(os.path.isfile(path), self.proc.stdout)
        with open(path, "rb") as fh:
            self.assertEqual(fh.read(8), b"\x89PNG\r\n\x1a\n")
        cap = self.axial_caption(self.out)
        self.assertIn("Solid: /mean/p_axial, the lateral mean of the time-mean gas pressure", cap)
        self.assertIn("No /mean/p_axial_weight in the file", cap)
        self.assertNotIn("Dashed:", cap)
        self.assertIn("p(bottom row) - p(outlet): 540 Pa.", cap)
        self.assertIn("gas pressure -300 Pa/m.", cap)
        self.assertIn("Fig. 22: Axial gas pressure", self.page("index.html"))

    def test_axial_pressure_gradients_against_the_weight(self):
        import numpy as np
        path = os.path.join(self.tmp, "weight.h5")
        write_synthetic(path, weight=True)
        out = os.path.join(self.tmp, "weight_out")
        p = run_report(path, out)
        self.assertEqual(p.returncode, 0, p.stderr + p.stdout)
        self.assertEqual(p.stderr, "")
        self.assertTrue(os.path.isfile(os.path.join(out, "fig22_axial_pressure.png")))
        # the least-squares slopes over the rows at y >= H/2, computed here from the profiles
        height, ny = 1.0, 40
        y = (np.arange(ny) + 0.5) * height / ny
        up = y >= 0.5 * height

        def slope(v):
            ys, vs = y[up], v[up]
            return float(np.sum((ys - ys.mean()) * (vs - vs.mean()))
                         / np.sum((ys - ys.mean()) ** 2))

        g = slope(pressure_profile(y, height))
        gw = slope(weight_profile(y, height))
        self.assertAlmostEqual(g, -300.0, places=6)
        self.assertAlmostEqual(gw, -200.0, places=6)
        cap = self.axial_caption(out)
        self.assertIn("Dashed: /mean/p_axial_weight", cap)
        self.assertIn("dp/dy", cap)
        self.assertIn(f"over {int(up.sum())} rows", cap)
        self.assertIn(f"gas pressure {fmt4(g)} Pa/m, weight of gas + solids {fmt4(gw)} Pa/m",
                      cap)
        self.assertIn(f"{fmt4(g / gw)} times the carried weight's (difference "
                      f"{fmt4(g - gw)} Pa/m)", cap)
        self.assertIn("p(bottom row) - p(outlet): 540 Pa.", cap)
        texts = figure_texts(path, os.path.join(self.tmp, "weight_texts"))
        fig = texts["fig22_axial_pressure.png"]
        self.assertIn("weight of gas + solids (hydrostatic)", fig)
        self.assertIn("height y [m]", fig)
        self.assertIn("[Pa]", fig)

    def test_axial_pressure_skipped_without_profile(self):
        path = os.path.join(self.tmp, "nopressure.h5")
        write_synthetic(path, pressure=False)
        out = os.path.join(self.tmp, "nopressure_out")
        p = run_report(path, out)
        self.assertEqual(p.returncode, 0, p.stderr + p.stdout)
        self.assertEqual(p.stderr, "")
        self.assertFalse(os.path.exists(os.path.join(out, "fig22_axial_pressure.png")))
        for page in ("index.html", "report.md"):
            text = read(os.path.join(out, page))
            self.assertIn("Fig. 22 (Axial gas pressure) skipped: no /mean/p_axial in the file",
                          text, page)
        for name in EXPECTED_PNGS[:-1]:
            self.assertTrue(os.path.isfile(os.path.join(out, name)), name)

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
