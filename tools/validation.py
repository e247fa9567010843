#!/usr/bin/python3
"""Validation of riser against the seed paper (the document is docs/validation.md).

  validation.py run [--case CASE] [--ug 4.0,4.9,8.0] [--seeds 3] [--set path=value]...
                    [--reading literal|as-written] [--local-service DIR [--workers N] [--threads T]]
                    [--bin-dir BUILD] [--max-wait S] --out OUT
  validation.py doc [COARSER...] OUT [--doc docs/validation.md] [--figures docs/figures/validation]

`run` writes OUT/case.textproto: the case (default cases/riser_table1.textproto) with the probe set
of the paper's figures in place of the case's own probes (nine heights at the centre and at the
wall, Figs. 15-17; up to eleven lateral positions at mid-height, Fig. 21), each with the window and
averaging of the case's probes (one cell when the case has none). It validates the case at every Ug
with `riser validate`, then submits ONE ensemble through the service: `riser submit --seeds N
--sweep gas.superficial_velocity_m_s=<ug list>` with the reading's overrides. It waits for it and
stores, under OUT/: run-N.h5 (every run's result), ensemble-K.h5 (the server's average of sweep
point K), metrics.json (`riser metrics`), ensemble.json (`riser ensemble`), runs.json and
manifest.json (the case, the overrides, the commands and the ids). A running server is used through
RISER_SERVER and RISER_TOKEN_FILE, or --local-service DIR starts riser-server and N workers on
127.0.0.1 the way tools/speed_accuracy.py does (its LocalService), and stops them at the end.

`doc` reads only what `run` stored: the figures (like the paper's Figs. 8, 10-13 and 15-21), the
convergence of the cluster statistics with the observation time (from the stored probe signals,
analysed with `riser analyze`, the same library the solver uses), the table against the paper
and the experiments it quotes with the noise null model beside every cluster statistic (is it
physics or counting noise?), and a table of what each probe measured. It writes the markdown
document and its figures. Validations stored at coarser settings (`run --set
parcels.real_per_parcel=100`, say), listed before OUT from the coarsest, give the table its column
'converged?': every number of a row compared along the settings with the criterion of
tools/convergence.py (the change within the root sum of squares of the 95% CI half-widths).

The reading of Table 1 (README, "how Table 1 is read"): `--reading literal` (the default) is
reading B, the one riser_demo uses: 1e6 *real* particles per second, 100 per parcel, the 2D
porosity of Eq. (28)-(29) (MONOLAYER), inlet particle velocity 0.5 m/s, collision sub-cells 1 x 2.
It is the only reading that shows the paper's core-annulus profile, and only at 100 real particles
per parcel (docs/riser.md, "Core–annulus").
`--reading as-written` runs the case file unchanged (riser_table1: the slab reading C).

Only the Python standard library, numpy, h5py and matplotlib (Debian packages) are used.
"""

import argparse
import datetime
import json
import math
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import speed_accuracy as sa  # noqa: E402  (LocalService, run_cmd, parse_json, write_json, ...)
import convergence as cv  # noqa: E402  (the pair criterion of the convergence ladders)

ROOT = sa.ROOT
DEFAULT_CASE = os.path.join(ROOT, "cases", "riser_table1.textproto")
UG_FIELD = "gas.superficial_velocity_m_s"

# Reading B of Table 1 (the literal one), as in cases/riser_demo.textproto.
READINGS = {
    "literal": ["geometry.depth_model=MONOLAYER", "geometry.depth_m=0",
                "parcels.inflow_counts=REAL_PARTICLES_PER_S", "parcels.inlet_velocity_m_s=0.5",
                "grid.subcells_x=1", "grid.subcells_y=2"],
    "as-written": [],
}

# Probe heights as fractions of the riser height (names: percent of the height; riser_table1 is
# 1 m high, so centre_y30 sits at 0.3 m).
HEIGHTS = [0.1 * i for i in range(1, 10)]
# Lateral positions at mid-height for Fig. 21, as fractions of the width (0.08 m in Table 1: the
# wall cells at 1 and 79 mm and points between, denser near the walls where the profile changes
# fastest). 0.5 and the wall cell are the centre_y50 and wall_y50 probes.
WIDTH_X = [0.003, 0.007, 0.013, 0.021, 0.031, 0.049, 0.059, 0.067, 0.073, 0.077, 0.079]


class ValidationError(Exception):
    pass


def log(msg):
    print(f"[validation] {msg}", file=sys.stderr, flush=True)


def probe_set(width, height, nx, window=None, ny=None):
    """(name, x, y) of the validation probes. Without a window each probe reads the cell that
    contains it, and the wall probe sits at the centre of the first cell (width / nx / 2), as the
    solver's default probes do. With a window (case_window) every window lies inside the riser:
    the wall probe's is flush with the wall, the others are moved in as far as needed, and lateral
    positions that then coincide with another probe's are left out (their names give the position
    reached, in mm of the 80 mm riser)."""
    hx, hy = window_half(width, height, nx, ny, window)
    out, seen = [], set()

    def put(name, x, y):
        x = round(min(max(x, hx), width - hx), 9)
        y = round(min(max(y, hy), height - hy), 9)
        if (x, y) in seen or any(n == name for n, _, _ in out):
            return
        seen.add((x, y))
        out.append((name, x, y))

    for f in HEIGHTS:
        h = int(round(f * 100))
        put(f"centre_y{h:02d}", 0.5 * width, f * height)
        put(f"wall_y{h:02d}", hx, f * height)
    for x in WIDTH_X:
        xm = min(max(x / 0.08 * width, hx), width - hx)
        put(f"width_x{int(round(xm / width * 80)):02d}_y50", xm, 0.5 * height)
    return out


def window_half(width, height, nx, ny, window):
    """Half the lateral and vertical extent of a probe's window: the cell's without a window (or
    for an unset side of a rectangle), as the solver takes it."""
    dx = width / nx
    dy = height / ny if ny else float("nan")
    if not window or not any(window.get(k, 0) > 0 for k in ("width_m", "height_m", "radius_m")):
        return 0.5 * dx, 0.5 * dy if ny else 0.0
    if window.get("radius_m", 0) > 0:
        return window["radius_m"], window["radius_m"]
    return (0.5 * (window["width_m"] if window.get("width_m", 0) > 0 else dx),
            0.5 * (window["height_m"] if window.get("height_m", 0) > 0 else dy))


PROBE_BLOCK = re.compile(r"^[ \t]*probes\s*\{([^{}]*)\}[^\n]*\n?", re.M)
WINDOW_FIELDS = ("width_m", "height_m", "radius_m")


def case_window(text):
    """The window of the case's own probes ({width_m, height_m, radius_m, averaging}; None when
    the case has no probes) and the text without them. The validation places its own probe set
    with that window, so that it measures with the instrument the case chose (docs/analysis.md,
    "Choosing a window"); probes with different windows are refused."""
    wins = set()
    for m in PROBE_BLOCK.finditer(text):
        body = m.group(1)
        vals = []
        for k in WINDOW_FIELDS:
            mm = re.search(r"\b" + k + r":\s*([0-9.eE+-]+)", body)
            vals.append(float(mm.group(1)) if mm else 0.0)
        mm = re.search(r"\baveraging:\s*([A-Z_]+)", body)
        vals.append(mm.group(1) if mm else "")
        wins.add(tuple(vals))
    if not wins:
        return None, text
    if len(wins) > 1:
        raise ValidationError("the case's probes have different windows; the validation places "
                              "its own probes with one window (give the case probes of one "
                              "window, or none)")
    w = wins.pop()
    return dict(zip(WINDOW_FIELDS + ("averaging",), w)), PROBE_BLOCK.sub("", text)


def window_text(window):
    """The case-format fields of a window (empty for the cell)."""
    if not window:
        return ""
    s = "".join(f" {k}: {window[k]:.9g}" for k in WINDOW_FIELDS if window[k] > 0)
    return s + (f" averaging: {window['averaging']}" if window["averaging"] else "")


def geometry_of(text, overrides, with_ny=False):
    """width_m, height_m and grid.nx (and grid.ny) of the case with its --set overrides applied."""
    keys = (("width", "width_m", "geometry.width_m"), ("height", "height_m", "geometry.height_m"),
            ("nx", "nx", "grid.nx"), ("ny", "ny", "grid.ny"))
    text = PROBE_BLOCK.sub("", text)  # probes have width_m and height_m fields too
    vals = {key: case_number(text, field) for key, field, _ in keys}
    for o in overrides:
        path, _, v = o.partition("=")
        for key, _, full in keys:
            if path.strip() == full:
                vals[key] = float(v)
    for key, v in vals.items():
        if (key != "ny" or with_ny) and (not math.isfinite(v) or v <= 0):
            raise ValidationError(f"the case has no positive {key} (geometry.width_m, "
                                  f"geometry.height_m, grid.nx, grid.ny)")
    g = (vals["width"], vals["height"], int(vals["nx"]))
    return g + (int(vals["ny"]),) if with_ny else g


def write_case(src, dst, overrides):
    """The case with the validation's probe set; the case's own probes, if any, give their window
    to the set and are replaced by it."""
    with open(src) as f:
        window, text = case_window(f.read())
    width, height, nx, ny = geometry_of(text, overrides, with_ny=True)
    wt = window_text(window)
    lines = [f'probes {{ name: "{n}" x_m: {x:.9g} y_m: {y:.9g}{wt} }}'
             for n, x, y in probe_set(width, height, nx, window, ny)]
    head = "\n# Probes of the validation (tools/validation.py): Figs. 15-17 and 21"
    head += (f"; the case's own probes replaced, their window ({wt.strip()}) kept.\n" if window
             else ", each reading one cell.\n")
    with open(dst, "w") as f:
        f.write(text.rstrip("\n") + head + "\n".join(lines) + "\n")
    return window


def parse_list(text, what):
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValidationError(f"{what}: '{text}' is not a comma-separated list of numbers")
    if not vals or any(not math.isfinite(v) or v <= 0 for v in vals):
        raise ValidationError(f"{what}: '{text}' must list positive numbers")
    return vals


def cmd_run(a):
    bins = sa.resolve_bins(a)
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    if a.seeds < 3 and not a.allow_few_seeds:
        raise ValidationError(f"--seeds {a.seeds}: the validation needs at least 3 seeds for a "
                              f"confidence interval (--allow-few-seeds for a smoke test)")
    ugs = parse_list(a.ug, "--ug")
    src = os.path.abspath(a.case)
    if not os.path.isfile(src):
        raise ValidationError(f"--case {src}: no such file")
    case = os.path.join(out, "case.textproto")
    overrides = READINGS[a.reading] + list(a.set or [])
    window = write_case(src, case, overrides)
    for ug in ugs:
        args = [bins["riser"], "validate", case] + sa.set_args(overrides + [f"{UG_FIELD}={ug:g}"])
        text = sa.run_cmd(args, f"Ug = {ug:g} m/s: the case with its overrides is not valid")
        with open(os.path.join(out, f"validate-ug{ug:g}.txt"), "w") as f:
            f.write(f"$ {sa.fmt_cmd(args)}\n{text}")
    log(f"case valid at Ug = {', '.join(f'{u:g}' for u in ugs)} m/s; reading {a.reading}: "
        f"{' '.join(overrides) or '(the case as written)'}")
    now = lambda: datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")  # noqa
    manifest = {"tool": "tools/validation.py", "started_utc": now(),
                "case": os.path.relpath(src, ROOT) if src.startswith(ROOT + os.sep) else src,
                "case_text": open(case).read(), "reading": a.reading, "overrides": overrides,
                "probe_window": window,
                "ug": ugs, "seeds": a.seeds, "nproc": os.cpu_count(),
                "service": "local" if a.local_service else "RISER_SERVER",
                "workers": a.workers if a.local_service else None,
                "threads": a.threads if a.local_service else None,
                "command": sa.fmt_cmd([sys.argv[0]] + sys.argv[1:])}
    sa.write_json(os.path.join(out, "manifest.json"), manifest)
    service, env, ens, ok = None, None, None, False
    try:
        service, env, manifest["server"] = sa.connect(a, bins)
        args = ([bins["riser"], "submit", case, "--seeds", str(a.seeds), "--label", "validation",
                 "--sweep", f"{UG_FIELD}=" + ",".join(f"{u:g}" for u in ugs)]
                + sa.set_args(overrides) + ["--json"])
        resp = sa.parse_json(sa.run_cmd(args, "submitting the validation ensemble", env=env),
                             "riser submit")
        ens = resp["ensemble_id"]
        manifest.update(ensemble_id=ens, run_ids=resp["run_ids"], submit=sa.fmt_cmd(args))
        sa.write_json(os.path.join(out, "manifest.json"), manifest)
        log(f"{ens}: {len(resp['run_ids'])} runs queued")
        t0 = time.time()
        watch = [bins["riser"], "watch", ens, "--interval-ms", "5000"]
        if a.max_wait > 0:
            watch += ["--max-wait", str(a.max_wait)]
        try:
            sa.run_cmd(watch, f"waiting for {ens}", env=env,
                       stdout_path=os.path.join(out, "watch.log"))
        except sa.LadderError as e:
            raise ValidationError(f"{e}\n{sa.failed_runs(bins, ens, env)}")
        if service:
            service.check_alive("the validation")
        manifest["wait_s"] = round(time.time() - t0, 1)
        log(f"{ens} done after {manifest['wait_s']:.0f} s")
        q = lambda *x: [bins["riser"]] + list(x)  # noqa: E731
        for k in range(len(ugs)):
            sa.run_cmd(q("download", ens, "--sweep-point", str(k), "-o",
                         os.path.join(out, f"ensemble-{k}.h5")),
                       f"downloading the average of sweep point {k}", env=env)
        runs = sa.parse_json(sa.run_cmd(q("runs", "--ensemble", ens, "--json"), "listing runs",
                                        env=env), "riser runs")
        sa.write_json(os.path.join(out, "runs.json"), runs)
        for run in runs.get("runs", []):
            sa.run_cmd(q("download", run["run_id"], "-o", os.path.join(out, f"{run['run_id']}.h5")),
                       f"downloading {run['run_id']}", env=env)
        for name, cmd in (("metrics", q("metrics", ens, "--json")),
                          ("ensemble", q("ensemble", ens, "--json"))):
            sa.write_json(os.path.join(out, f"{name}.json"),
                          sa.parse_json(sa.run_cmd(cmd, f"riser {name}", env=env), f"riser {name}"))
        ok = True
    except sa.LadderError as e:
        raise ValidationError(str(e))
    finally:
        if service:
            service.stop()
        manifest["finished_utc"] = now()
        manifest["complete"] = ok
        sa.write_json(os.path.join(out, "manifest.json"), manifest)
    log(f"stored in {out}; next: {sys.argv[0]} doc {a.out}")
    return 0



# ------------------------------------------------------------------------------------ the analysis

# Student t quantiles t(0.975, df), df = 1..30 (as the server's ensemble statistics use).
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060,
        2.056, 2.052, 2.048, 2.045, 2.042]
CLUSTER_KEYS = ("time_fraction", "frequency_hz", "mean_eps_s_in_cluster", "mean_duration_s",
                "count")
# Observation windows for the convergence of the cluster statistics [s after averaging start].
WINDOWS_FRACTIONS = (0.125, 0.25, 0.5, 0.75, 1.0)


def ci(vals):
    """(n, mean, half-width of the Student-t 95% CI of the mean, sample std) of finite values."""
    import numpy as np
    v = np.asarray([x for x in vals if x is not None and math.isfinite(x)], float)
    n = len(v)
    if n == 0:
        return 0, float("nan"), float("nan"), float("nan")
    m = float(v.mean())
    if n == 1:
        return 1, m, float("nan"), float("nan")
    sd = float(v.std(ddof=1))
    t = T975[n - 2] if n - 1 <= len(T975) else 1.96
    return n, m, t * sd / math.sqrt(n), sd


def averaged_values(per_run):
    """CI over runs of the per-run mean of a list of values."""
    return ci([sum(v) / len(v) if v else float("nan") for v in per_run])


def fmt_ci(c, scale=1.0, spec=".3g", unit=""):
    n, m, h, _ = c
    if n == 0 or not math.isfinite(m):
        return "n/a"
    s = f"{m * scale:{spec}}"
    if math.isfinite(h):
        # Seeds that agree to rounding (a quantity on the grid's cell centres) read ± 0.
        s += f" ± {h * scale:{spec}}" if h > 1e-9 * abs(m) else " ± 0"
    return s + unit


def attr_str(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def case_number(text, field):
    """A scalar of the case text by its field name (the names used here are unique in case.proto)."""
    m = re.search(r"\b" + field + r":\s*([0-9.eE+-]+)", text)
    return float(m.group(1)) if m else float("nan")


def load_run(path):
    import h5py
    r = {"path": path}
    with h5py.File(path, "r") as f:
        r["case"] = attr_str(f.attrs["case_textproto"])
        r["wall_time_s"] = float(f.attrs["wall_time_s"])
        r["steps"] = int(f.attrs["steps"])
        r["rate"] = case_number(r["case"], "sample_rate_hz")
        r["t"] = f["probes/time"][:]
        r["probes"], r["clusters"], r["spectra"], r["wavelet"] = {}, {}, {}, {}
        r["instrument"], r["noise_reason"] = {}, {}
        for name in f["probes"]:
            if name == "time":
                continue
            g = f["probes"][name]
            d = g["eps_s"]
            r["probes"][name] = (float(d.attrs["x"]), float(d.attrs["y"]), d[:])
            # The probe as an instrument: its window, averaging and parcels (absent in results
            # of solvers that had no probe windows).
            r["instrument"][name] = {k: attr_str(v) if isinstance(v, (bytes, str)) else float(v)
                                     for k, v in g.attrs.items()}
            c = f["clusters"][name]
            r["clusters"][name] = {k: float(v) for k, v in c.attrs.items()
                                   if not isinstance(v, (bytes, str))}
            r["noise_reason"][name] = attr_str(c.attrs.get("noise_reason", ""))
            r["spectra"][name] = load_spectrum(f["spectra"][name])
            r["wavelet"][name] = load_wavelet(f["wavelet"][name])
        r["hist"] = {k: (f["histograms"][k]["edges"][:], f["histograms"][k]["counts"][:],
                         float(f["histograms"][k].attrs["mean"]),
                         float(f["histograms"][k].attrs["sigma"])) for k in ("vp_x", "vp_y")}
        r["granular"] = {k: f["granular"][k][:] for k in ("eps_s_bin", "theta", "count")}
        # The bins on the DSMC's own eps_s and Eq. (32) at each probe (results of solvers before
        # them have neither: None, and the rows and curves that need them are left out).
        d = f.get("collisions_dsmc_eps")
        r["collisions_dsmc"] = {k: d[k][:] for k in ("eps_s_bin", "frequency", "frequency_g0_1",
                                                     "ktgf", "theta", "count")} if d else None
        r["theta_point"] = {n: float(f["probes"][n].attrs["theta_eq32_m2_s2"])
                            for n in f["probes"] if n != "time"
                            and "theta_eq32_m2_s2" in f["probes"][n].attrs} or None
        r["collisions"] = {k: f["collisions"][k][:] for k in
                           ("eps_s_bin", "frequency", "frequency_g0_1", "ktgf", "count")}
        r["mean"] = {k: f["mean"][k][:] for k in ("eps_s", "vp_y", "ug_y")}
        r["x"], r["y"] = f["grid/x"][:], f["grid/y"][:]
        r["mass"] = {k: float(v) for k, v in f["mass_balance"].attrs.items()}
    return r


def optional(attrs, key):
    """A float attribute, None when absent (dominant_hz and cluster_frequency_hz are stored only
    when significant)."""
    return float(attrs[key]) if key in attrs else None


def load_spectrum(s):
    """/spectra/NAME: the Welch PSD and the whole-record periodogram with their peaks; a dominant
    frequency is None unless its peak is significant against white noise (p < 0.01). Results
    written before the significance test have a dominant_hz always and no periodogram."""
    a = s.attrs
    old = "dominant_significant" not in a
    out = {"freq": s["freq_hz"][:], "psd": s["psd"][:], "dominant_hz": optional(a, "dominant_hz"),
           "peak_hz": optional(a, "peak_hz"), "peak_p": optional(a, "peak_p"),
           "white_noise_psd": optional(a, "white_noise_psd"), "tested": not old}
    if "periodogram" in s:
        out.update(pg_freq=s["periodogram_freq_hz"][:], pg=s["periodogram"][:],
                   pg_dominant_hz=optional(a, "periodogram_dominant_hz"),
                   pg_peak_hz=optional(a, "periodogram_peak_hz"),
                   pg_peak_p=optional(a, "periodogram_peak_p"))
    return out


def load_wavelet(w):
    """/wavelet/NAME: the cluster band (level 0 = none) and its frequency, None without a
    significant band."""
    import numpy as np
    a = w.attrs
    lvl = int(a["cluster_level"])
    has = bool(int(a["has_cluster_band"])) if "has_cluster_band" in a else lvl > 0
    band = w[f"detail_{lvl}"].attrs["band_hz"] if has and f"detail_{lvl}" in w else [np.nan] * 2
    return {"levels": int(a["levels"]), "level": lvl if has else 0, "has_band": has,
            "band": [float(band[0]), float(band[1])],
            "hz": optional(a, "cluster_frequency_hz") if has else None,
            "tested": "has_cluster_band" in a}


def load_results(out):
    man = json.load(open(os.path.join(out, "manifest.json")))
    if not man.get("complete"):
        raise ValidationError(f"{out}: the run is not complete (manifest.json complete = false); "
                              f"rerun `validation.py run`")
    runs = json.load(open(os.path.join(out, "runs.json"))).get("runs", [])
    points = {}
    for run in runs:
        if run.get("state") != "SUCCEEDED":
            raise ValidationError(f"{run['run_id']} is {run.get('state')}: {run.get('error', '')}")
        k = int(run.get("sweep_point", 0))
        ug = float(run["sweep"][0]["value"])
        r = load_run(os.path.join(out, f"{run['run_id']}.h5"))
        r["run_id"], r["seed_index"] = run["run_id"], int(run.get("seed_index", 0))
        points.setdefault(k, {"ug": ug, "runs": []})["runs"].append(r)
    for k, p in points.items():
        p["runs"].sort(key=lambda r: r["seed_index"])
        p["ensemble_h5"] = os.path.join(out, f"ensemble-{k}.h5")
    return man, [points[k] for k in sorted(points)]


def groups(run):
    """Probe names by role: centre and wall columns by height, the width row at y = 0.5."""
    c = sorted((n for n in run["probes"] if n.startswith("centre_y")), key=lambda n: run["probes"][n][1])
    w = sorted((n for n in run["probes"] if n.startswith("wall_y")), key=lambda n: run["probes"][n][1])
    width = [n for n in run["probes"] if n.startswith("width_") or n in ("centre_y50", "wall_y50")]
    # The right-hand wall cell is width_x79 (x = 79/80 of the width).
    width.sort(key=lambda n: run["probes"][n][0])
    return c, w, width


def probe_values(run, metric, names, source="clusters", skip_empty=False):
    """A run's values at the probes `names`: a /clusters metric, the stored dominant PSD
    frequency (source "dominant": Welch; "periodogram": the whole record) or the wavelet cluster
    frequency ("wavelet"). The last three exist only where the peak or band is significant; the
    probes without one are left out. With skip_empty, probes without a cluster are left out (the
    mean eps_s inside clusters is undefined there). A /clusters metric a run does not have (the
    null model's, in results written before it) is NaN."""
    if source in ("dominant", "periodogram", "wavelet"):
        vals = [spectral_value(run, n, source) for n in names]
        return [v for v in vals if v is not None]
    return [run["clusters"][n].get(metric, float("nan")) for n in names
            if not (skip_empty and run["clusters"][n]["count"] == 0)]


def spectral_value(run, name, source):
    """The dominant frequency ("dominant", "periodogram") or the wavelet cluster frequency
    ("wavelet") of a probe; None when not significant."""
    if source == "wavelet":
        return run["wavelet"][name]["hz"]
    s = run["spectra"][name]
    return s["dominant_hz"] if source == "dominant" else s.get("pg_dominant_hz")


def noise_flags(point, names, skip_empty=False, source=None):
    """noise_dominated (0/1) of the contributing probe-runs: the probes `names` in every run of the
    point; with skip_empty only those with a cluster, with a spectral source only those whose
    peak or band is significant. Probe-runs without a null model are left out. The list carries
    the stored noise_reason of each probe-run in .reasons."""
    out = Flags()
    for r in point["runs"]:
        for n in names:
            c = r["clusters"][n]
            if "noise_dominated" not in c or (skip_empty and c["count"] == 0):
                continue
            if source and spectral_value(r, n, source) is None:
                continue
            out.append(int(c["noise_dominated"]))
            out.reasons.append(r.get("noise_reason", {}).get(n, ""))
    return out


class Flags(list):
    """noise_dominated flags (0/1) with the reason of each (the stored noise_reason; "" where the
    results have none): which of the null model's two tests a noise-dominated probe-run fails."""

    def __init__(self, flags=(), reasons=None):
        super().__init__(flags)
        self.reasons = list(reasons) if reasons is not None else [""] * len(self)


def joined(flag_lists):
    """The Flags of several lists, reasons kept."""
    out = Flags()
    for f in flag_lists:
        out.extend(f)
        out.reasons.extend(getattr(f, "reasons", [""] * len(f)))
    return out


def physics_or_noise(flags):
    """The verdict of the null model on a statistic from the noise_dominated flags (0/1) of the
    probe-runs it comes from: counting noise when most (more than half) are noise-dominated."""
    n, k = len(flags), int(sum(flags))
    if n == 0:
        return "n/a (no null model in these results)"
    if 2 * k > n:
        # Which test the noise-dominated probe-runs fail: the counting floor (their variance is
        # that of independent parcels), or only the temporal one (their counts vary well above
        # the floor, but a sample carries no memory of the one before: the same statistic as
        # the samples in random order).
        reasons = [r for f, r in zip(flags, getattr(flags, "reasons", [""] * n)) if f]
        known = [r for r in reasons if r]
        counting = sum(r.startswith("counting noise") for r in known)
        if known and 2 * counting <= len(known):
            return (f"no temporal structure (null reproduces it: {k} of {n} probe-runs "
                    f"noise-dominated, {len(known) - counting} of them above the counting floor)")
        return f"counting noise (null reproduces it: {k} of {n} probe-runs noise-dominated)"
    return f"physics (distinguishable from the null in {n - k} of {n})"


def is_noise(verdict):
    """Whether a physics_or_noise verdict says the null model reproduces the statistic."""
    return verdict.startswith(("counting noise", "no temporal structure"))


def physics_or_noise_groups(groups_flags):
    """One verdict over [(label, flags), ...] when the groups agree (counting noise or physics),
    else the verdict of each group, labelled."""
    kinds = {is_noise(physics_or_noise(f)) for _, f in groups_flags}
    if len(kinds) == 1:
        return physics_or_noise(joined(f for _, f in groups_flags))
    return "; ".join(f"{lab}: {physics_or_noise(f)}" for lab, f in groups_flags)


def spectral_verdict(groups_flags):
    """As physics_or_noise_groups over the probe-runs whose peak or band is significant; "not
    significant" where there are none (in every group: the whole row)."""
    if all(not f for _, f in groups_flags):
        return "not significant"
    if len(groups_flags) > 1 and any(not f for _, f in groups_flags):
        return "; ".join(f"{lab}: " + (physics_or_noise(f) if f else "not significant")
                         for lab, f in groups_flags)
    return physics_or_noise_groups(groups_flags)


def significance_count(point, names, source):
    """(k, n): probe-runs of `names` with a significant peak or band, of all."""
    vals = [spectral_value(r, nm, source) for r in point["runs"] for nm in names]
    return sum(v is not None for v in vals), len(vals)


def null_eps_in_clusters(run, name):
    """The null model's mean eps_s inside clusters: the mean of the samples above the threshold.
    A permutation keeps the samples and so the threshold and the samples above it; only the
    clusters cut by the ends of the record (left out of the statistic) differ."""
    sig = run["probes"][name][2]
    above = sig[sig > run["clusters"][name]["threshold"]]
    return float(above.mean()) if len(above) else float("nan")


def per_probe(point, metric, names, source="clusters", skip_empty=False):
    """{name: ci over seeds} of a per-probe metric."""
    return {n: ci([v for r in point["runs"]
                   for v in probe_values(r, metric, [n], source, skip_empty)]) for n in names}


def averaged(point, metric, names, source="clusters", skip_empty=False):
    """CI over seeds of the per-run average of a metric over the probes `names`."""
    return averaged_values([probe_values(r, metric, names, source, skip_empty)
                            for r in point["runs"]])


def slope(point, metric, names):
    """CI over seeds of the least-squares slope of a metric against height [per m]."""
    import numpy as np
    vals = []
    for r in point["runs"]:
        y = np.array([r["probes"][n][1] for n in names])
        v = np.array([r["clusters"][n].get(metric, np.nan) for n in names])
        vals.append(float(np.polyfit(y, v, 1)[0]) if np.isfinite(v).all() else np.nan)
    return ci(vals)


def analyze_windows(riser, run, names, tmpdir):
    """Cluster statistics over growing windows from the averaging start, by `riser analyze` on the
    stored probe signals: {T: {name: clusters}}; also checks that the full window reproduces the
    run's stored /clusters."""
    import numpy as np
    n_all = len(run["t"])
    res = {}
    for frac in WINDOWS_FRACTIONS:
        n = int(round(frac * n_all))
        if n < 14 and frac < 1.0:
            continue  # too short for a cluster statistic (and one wavelet level of db4)
        path = os.path.join(tmpdir, f"{run['run_id']}-{n}.csv")
        cols = np.array([run["probes"][p][2][:n] for p in names]).T
        with open(path, "w") as f:
            f.write(",".join(names) + "\n")
            for row in cols:
                f.write(",".join(repr(float(v)) for v in row) + "\n")
        levels = max(1, min(7, int(math.floor(math.log2(n / 7.0)))))
        args = [riser, "analyze", path, "--rate", repr(run["rate"]), "--levels", str(levels)]
        p = subprocess.run(args + ["--json"], capture_output=True, text=True)
        if p.returncode != 0:
            raise ValidationError(f"{sa.fmt_cmd(args)}: exit {p.returncode}: {p.stderr.strip()}")
        d = json.loads(p.stdout)
        res[d["observation_s"]] = {c["name"]: c["clusters"] for c in d["columns"]}
        if frac == 1.0:
            # The whole signal as one periodogram (the paper's FFT, resolution 1 / T) beside the
            # stored Welch estimate (8 segments): the run stores it (/spectra/NAME periodogram);
            # results written before it get it from `riser analyze` of the same signal, whose
            # periodogram_dominant_hz is null unless the peak is significant.
            for c in d["columns"]:
                sp = run["spectra"][c["name"]]
                if "pg" not in sp:
                    sp["pg_dominant_hz"] = c["spectrum"].get("periodogram_dominant_hz")
                    sp["pg_peak_hz"] = c["spectrum"].get("periodogram_peak_hz")
            run["periodogram_resolution_hz"] = run["rate"] / n
        os.remove(path)
    full = res[max(res)]
    worst = 0.0
    for nme in names:
        # The null model too: the same permutations (the stored null_seed is analyze's default).
        stored = run["clusters"][nme]
        for k in ("time_fraction", "frequency_hz", "null_time_fraction", "null_frequency_hz",
                  "frequency_z"):
            if k not in stored:
                continue
            a, b = float(full[nme][k]), stored[k]
            worst = max(worst, abs(a - b) / max(abs(b), 1e-12) if b else abs(a))
        if "noise_dominated" in stored:
            # A CSV carries no parcel counts, so analyze judges the temporal structure alone; the
            # run adds the counting-noise test (dispersion index below 2, docs/analysis.md).
            disp = stored.get("dispersion_index", float("nan"))
            expect = bool(full[nme]["noise_dominated"]) or (math.isfinite(disp) and disp < 2.0)
            worst = max(worst, abs(float(expect) - stored["noise_dominated"]))
    return res, worst



# ------------------------------------------------------------------------------------- figures

def pyplot():
    """matplotlib.pyplot on the file-only Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, figdir, fname):
    """Writes fig as figdir/fname (110 dpi) and closes it; returns fname."""
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, fname), dpi=110)
    pyplot().close(fig)
    return fname


def fig_profiles(points, figdir):
    """Figs. 8 and 10: lateral profiles of the time-mean eps_s and axial particle velocity at three
    heights, ensemble mean with the 95% CI band (the server's ensemble HDF5), at every Ug."""
    import h5py
    plt = pyplot()
    files = []
    for field, label, fname in (("eps_s", r"time-mean $\varepsilon_s$", "fig08_eps_profile.png"),
                                ("vp_y", r"time-mean axial particle velocity [m/s]",
                                 "fig10_vp_profile.png")):
        fig, axes = plt.subplots(1, len(points), figsize=(4.2 * len(points), 3.6), squeeze=False)
        for ax, p in zip(axes[0], points):
            with h5py.File(p["ensemble_h5"], "r") as f:
                x, y = f["grid/x"][:] * 1000, f["grid/y"][:]
                m, lo, hi = f["mean"][field][:], f["ci95_low"][field][:], f["ci95_high"][field][:]
                n = int(f.attrs["n"])
            for h in (0.3, 0.5, 0.8):
                j = int(abs(y - h).argmin())
                line, = ax.plot(x, m[j], label=f"y = {y[j]:.2f} m")
                if n > 1:
                    ax.fill_between(x, lo[j], hi[j], color=line.get_color(), alpha=0.2, lw=0)
            ax.set_title(f"Ug = {p['ug']:g} m/s (n = {n}, 95% CI)")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        files.append(save(fig, figdir, fname))
    return files


def errbar(ax, xs, cis, label, scale=1.0, **kw):
    import numpy as np
    m = np.array([c[1] for c in cis]) * scale
    h = np.array([c[2] if math.isfinite(c[2]) else 0 for c in cis]) * scale
    return ax.errorbar(xs, m, yerr=h, capsize=3, marker="o", ms=4, label=label, **kw)


def fig_height(points, figdir):
    """Figs. 15-17: cluster time fraction, frequency and mean eps_s in clusters against height,
    centre and wall, every Ug (mean over seeds, 95% CI bars), with the null model's time fraction
    and frequency (dotted; its mean eps_s in clusters is riser's, the same samples)."""
    plt = pyplot()
    spec = (("time_fraction", "cluster time fraction [%]", 100, "fig15_time_fraction.png",
             (7, 11, 13, 18)),
            ("frequency_hz", "cluster frequency [Hz]", 1, "fig16_frequency.png", (3, 7, None, None)),
            ("mean_eps_s_in_cluster", r"mean $\varepsilon_s$ in clusters", 1,
             "fig17_eps_in_clusters.png", (0.05, 0.1, None, None)))
    files = []
    for metric, label, scale, fname, band in spec:
        fig, axes = plt.subplots(1, len(points), figsize=(4.2 * len(points), 3.6), squeeze=False,
                                 sharey=True)
        for ax, p in zip(axes[0], points):
            c, w, _ = groups(p["runs"][0])
            for names, lab in ((c, "centre"), (w, "wall")):
                hs = [p["runs"][0]["probes"][n][1] for n in names]
                pp = per_probe(p, metric, names,
                               skip_empty=metric == "mean_eps_s_in_cluster")
                eb = errbar(ax, hs, [pp[n] for n in names], lab, scale)
                if metric != "mean_eps_s_in_cluster":
                    # The null model: the probe's signal permuted (the same samples, no order).
                    nl = per_probe(p, "null_" + metric, names)
                    m = [nl[n][1] * scale for n in names]
                    if all(math.isfinite(v) for v in m):
                        ax.plot(hs, m, ls=":", marker="x", ms=4, color=eb[0].get_color(),
                                label=f"{lab}, null model")
            ax.axhspan(band[0], band[1], color="0.85", zorder=0, label="seed paper (centre)"
                       if band[2] else "seed paper")
            if band[2]:
                ax.axhspan(band[2], band[3], color="#f3d9c6", zorder=0, label="seed paper (wall)")
            ax.set_title(f"Ug = {p['ug']:g} m/s")
            ax.set_xlabel("height [m]")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        files.append(save(fig, figdir, fname))
    return files


def fig_ug(points, figdir):
    """Fig. 18: cluster frequency against Ug, Soong's criterion and the wavelet estimate."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ugs = [p["ug"] for p in points]
    for src, lab in (("clusters", "Soong 2σ, all probes"), ("wavelet", "wavelet band, all probes")):
        cis = [averaged(p, "frequency_hz", list(p["runs"][0]["probes"]), src) for p in points]
        errbar(ax, ugs, cis, lab)
    ax.axhspan(6, 9, color="0.85", zorder=0, label="Sharma et al. (exp.) 6-9 Hz")
    ax.axhspan(3, 7, color="#f3d9c6", zorder=0, alpha=0.6, label="seed paper 3-7 Hz")
    ax.set_xlabel("Ug [m/s]")
    ax.set_ylabel("cluster frequency [Hz]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return [save(fig, figdir, "fig18_frequency_ug.png")]


def fig_width(points, figdir):
    """Fig. 21: cluster frequency across the width at mid-height."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for p in points:
        _, _, wn = groups(p["runs"][0])
        xs = [p["runs"][0]["probes"][n][0] * 1000 for n in wn]
        errbar(ax, xs, [per_probe(p, "frequency_hz", [n])[n] for n in wn], f"Ug = {p['ug']:g}")
    ax.set_xlabel("x [mm] (y = 0.5 m)")
    ax.set_ylabel("cluster frequency [Hz]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return [save(fig, figdir, "fig21_frequency_width.png")]


def fig_spectra_wavelet(point, figdir):
    """Fig. 19: PSD at four probes (mean over seeds) with the white-noise level of the same
    variance; Fig. 20: wavelet MRA of run 1 at mid-height."""
    import h5py
    import numpy as np
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    white = True
    for n in ("centre_y20", "centre_y50", "wall_y50", "centre_y80"):
        f = point["runs"][0]["spectra"][n]["freq"]
        psd = np.mean([r["spectra"][n]["psd"] for r in point["runs"]], axis=0)
        k, tot = significance_count(point, [n], "dominant")
        line, = ax.loglog(f[1:], psd[1:], label=f"{n} (significant peak in {k} of {tot} runs)")
        wn = [r["spectra"][n]["white_noise_psd"] for r in point["runs"]]
        if all(v is not None for v in wn):
            # White noise of the signal's variance, the level the significance test starts from.
            ax.axhline(np.mean(wn), color=line.get_color(), ls=":", lw=0.8,
                       label="white noise of the same variance" if white else None)
            white = False
    ax.axvspan(0.1, 1.0, color="0.85", zorder=0, label="paper: dominant 0.1-1 Hz")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(r"PSD of $\varepsilon_s$ [1/Hz]")
    ax.set_title(f"Ug = {point['ug']:g} m/s, mean of {len(point['runs'])} seeds")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    save(fig, figdir, "fig19_psd.png")
    r = point["runs"][0]
    with h5py.File(r["path"], "r") as f:
        w = f["wavelet/centre_y50"]
        L = int(w.attrs["levels"])
        sets = [(f"detail_{j}", w[f"detail_{j}"][:], w[f"detail_{j}"].attrs["band_hz"])
                for j in range(1, L + 1)]
        sets.append((f"approx_{L}", w[f"approx_{L}"][:], w[f"approx_{L}"].attrs["band_hz"]))
        sig = f["probes/centre_y50/eps_s"][:]
        t = f["probes/time"][:]
    fig, axes = plt.subplots(len(sets) + 1, 1, figsize=(7, 1.1 * (len(sets) + 1)), sharex=True)
    axes[0].plot(t, sig, lw=0.6, color="k")
    axes[0].set_ylabel("signal", fontsize=7)
    for ax, (name, d, band) in zip(axes[1:], sets):
        ax.plot(t[:len(d)], d, lw=0.6)
        ax.set_ylabel(f"{name}\n{band[0]:.2g}-{band[1]:.3g} Hz", fontsize=6)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"db4 MRA of eps_s at centre_y50, Ug = {point['ug']:g} m/s, {r['run_id']}",
                      fontsize=8)
    save(fig, figdir, "fig20_wavelet.png")
    return ["fig19_psd.png", "fig20_wavelet.png"]


def pooled_hist(point, key):
    import numpy as np
    edges = point["runs"][0]["hist"][key][0]
    counts = np.sum([r["hist"][key][1] for r in point["runs"]], axis=0)
    return edges, counts


def hist_moments(edges, counts):
    c = 0.5 * (edges[1:] + edges[:-1])
    w = counts / counts.sum()
    m = float((w * c).sum())
    s = float(math.sqrt((w * (c - m) ** 2).sum()))
    skew = float((w * (c - m) ** 3).sum() / s ** 3)
    kurt = float((w * (c - m) ** 4).sum() / s ** 4 - 3)
    return m, s, skew, kurt


def fig_hist_theta_coll(point, figdir):
    """Figs. 11-13 at one Ug: velocity histograms with Gaussians of the same mean and sigma, the
    granular temperature and the collision frequency binned by eps_s (pooled over seeds)."""
    import numpy as np
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.4))
    for ax, key, lab in ((axes[0], "vp_x", "lateral"), (axes[1], "vp_y", "axial")):
        e, c = pooled_hist(point, key)
        m, s, _, _ = hist_moments(e, c)
        dens = c / (c.sum() * np.diff(e))
        ax.stairs(dens, e, label="riser")
        xs = np.linspace(e[0], e[-1], 400)
        ax.plot(xs, np.exp(-0.5 * ((xs - m) / s) ** 2) / (s * math.sqrt(2 * math.pi)), "--",
                label=f"Gaussian m = {m:.3g}, σ = {s:.3g}")
        ax.set_xlabel(f"{lab} particle velocity [m/s]")
        ax.set_ylabel("probability density [s/m]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Ug = {point['ug']:g} m/s, {len(point['runs'])} seeds pooled", fontsize=9)
    save(fig, figdir, "fig11_histograms.png")
    g = granular_pooled(point)
    fig, ax = plt.subplots(figsize=(5.4, 3.8))
    dsmc = all(r["collisions_dsmc"] is not None for r in point["runs"])
    ax.semilogx(g[0], g[1], "o-", ms=4, label="per cell, instantaneous (field eps_s)")
    if dsmc:
        gd = granular_pooled(point, group="collisions_dsmc")
        ax.semilogx(gd[0], gd[1], "^-", ms=4, label="per cell, instantaneous (DSMC eps_s)")
    pts = point_theta(point)
    if pts:
        for role, mk in (("centre", "s"), ("wall", "D"), ("width", "v")):
            xy = [(e, t) for rl, e, t in pts if rl == role]
            if xy:
                ax.semilogx(*zip(*xy), mk, ms=4, alpha=0.7, ls="none",
                            label=f"at a point over time, {role} probes (as the paper)")
    ax.set_xlabel(r"$\varepsilon_s$ (bin centre; a probe: its time mean)")
    ax.set_ylabel(r"granular temperature $\theta$ [m²/s²] (Eq. 32)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6)
    save(fig, figdir, "fig12_granular.png")
    pos = lambda v: np.where(v > 0, v, np.nan)  # noqa: E731  (a bin without collisions: no point)
    e, f1, f0, fk = (pos(v) for v in collisions_pooled(point))
    fig, ax = plt.subplots(figsize=(5.4, 3.8))
    light = dict(alpha=0.45, lw=0.8) if dsmc else {}
    ax.loglog(e, f1, "o-", ms=3, label="DSMC, Eq. 2 with g0 (field eps_s)", **light)
    ax.loglog(e, f0, "s-", ms=3, label="DSMC, Eq. 2 with g0 = 1 (field eps_s)", **light)
    ax.loglog(e, fk, "--", label="kinetic theory, Eq. 33 (field eps_s)", **light)
    if dsmc:
        e, f1, f0, fk = (pos(v) for v in collisions_pooled(point, group="collisions_dsmc"))
        ax.loglog(e, f1, "o-", ms=4, color="C0", label="DSMC with g0 (DSMC eps_s)")
        ax.loglog(e, f0, "s-", ms=4, color="C1", label="DSMC with g0 = 1 (DSMC eps_s)")
        ax.loglog(e, fk, "--", color="C2", lw=2, label="Eq. 33 (DSMC eps_s)")
    ax.set_xlabel(r"$\varepsilon_s$ (bin centre)")
    ax.set_ylabel("collision frequency per particle [1/s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    save(fig, figdir, "fig13_collisions.png")
    return ["fig11_histograms.png", "fig12_granular.png", "fig13_collisions.png"]


def granular_pooled(point, min_share=0.002, group="granular"):
    """(eps bin centres, theta, count) pooled over seeds, count-weighted; bins holding less than
    min_share of all samples are dropped (their theta is noise). group "collisions_dsmc": the
    per-cell theta binned on the DSMC's eps_s."""
    import numpy as np
    e = point["runs"][0][group]["eps_s_bin"]
    cnt = np.sum([r[group]["count"] for r in point["runs"]], axis=0)
    th = np.sum([r[group]["theta"] * r[group]["count"] for r in point["runs"]], axis=0)
    keep = cnt >= min_share * max(cnt.sum(), 1)
    return e[keep], th[keep] / cnt[keep], cnt[keep]


def point_theta(point):
    """[(role, time-mean eps_s of the probe signal, Eq. 32 at the probe over time)] of every
    probe-run that saw parcels; [] for results without the point temperature."""
    import numpy as np
    out = []
    for r in point["runs"]:
        if not r.get("theta_point"):
            return []
        c, w, width = groups(r)
        for n, th in r["theta_point"].items():
            role = "centre" if n in c else "wall" if n in w else "width" if n in width else None
            if role and th > 0:
                out.append((role, float(np.mean(r["probes"][n][2])), th))
    return out


def collisions_pooled(point, min_share=0.002, group="collisions"):
    """(eps bin centres, frequency with g0, with g0 = 1, Eq. 33) pooled over seeds as above;
    group "collisions_dsmc": binned on the DSMC's eps_s."""
    import numpy as np
    e = point["runs"][0][group]["eps_s_bin"]
    cnt = np.sum([r[group]["count"] for r in point["runs"]], axis=0)
    out = []
    for k in ("frequency", "frequency_g0_1", "ktgf"):
        out.append(np.sum([r[group][k] * r[group]["count"] for r in point["runs"]], axis=0))
    keep = cnt >= min_share * max(cnt.sum(), 1)
    return (e[keep],) + tuple(o[keep] / cnt[keep] for o in out)


def fig_convergence(conv, figdir):
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.4))
    for ax, metric, lab, scale in ((axes[0], "time_fraction", "cluster time fraction [%]", 100),
                                   (axes[1], "frequency_hz", "cluster frequency [Hz]", 1)):
        for ug, rows in conv.items():
            for grp, style in (("centre", "-"), ("wall", "--")):
                ts = sorted(rows)
                errbar(ax, ts, [rows[t][grp][metric] for t in ts], f"Ug {ug:g}, {grp}", scale,
                       ls=style)
        ax.set_xlabel("observation time [s]")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    return [save(fig, figdir, "convergence.png")]



# ------------------------------------------------------------------------------------ the document

def region_ratio(run, field):
    """Time mean of `field` over the outer 5% of the width on each side (the two wall columns of
    the 40-column grid) against the central 20% (its central eight columns), rows above a third
    of the height (the developed part; as riser_demo_test). The regions are in metres, so every
    grid measures the same ones."""
    m, y, x = run["mean"][field], run["y"], run["x"]
    rows = y > y[-1] / 3
    W = riser_width(x)
    wall = (x < 0.05 * W) | (x > 0.95 * W)
    wm, cm = m[rows][:, wall].mean(), m[rows][:, central(x)].mean()
    return float(wm / cm) if cm != 0 else float("nan")


def riser_width(x):
    """The riser width from its cell centres: the last centre plus half a cell."""
    return 1.5 * x[-1] - 0.5 * x[-2]


def central(x):
    """The cell centres in the central 20% of the width."""
    import numpy as np
    W = riser_width(x)
    return np.abs(x - W / 2) < 0.1 * W


def densest_off_centre(run):
    """(max / centre, distance of the max from the wall [m]) of the time-mean eps_s across the
    width, averaged over the rows above a third of the height and over the two halves (mirrored):
    where the solids are densest, whether at the wall or in a ring off it."""
    import numpy as np
    m, y, x = run["mean"]["eps_s"], run["y"], run["x"]
    prof = m[y > y[-1] / 3].mean(axis=0)
    prof = 0.5 * (prof + prof[::-1])
    centre = prof[central(x)].mean()
    half = x < riser_width(x) / 2
    k = int(np.argmax(np.where(half, prof, -np.inf)))
    return (float(prof[k] / centre) if centre else float("nan")), float(x[k])


def verdict(c, lo, hi, scale=1.0):
    n, m, h, _ = c
    if n == 0 or not math.isfinite(m):
        return "n/a"
    m *= scale
    h = (h if math.isfinite(h) else 0) * scale
    if m + h < lo:
        return "below"
    if m - h > hi:
        return "above"
    return "inside" if lo <= m <= hi else "overlaps"


def convergence(points, riser, tmpdir):
    """{ug: {T: {group: {metric: ci}}}} and the worst mismatch of riser analyze against /clusters."""
    conv, worst = {}, 0.0
    for p in points:
        c, w, _ = groups(p["runs"][0])
        per_run = []
        for r in p["runs"]:
            res, bad = analyze_windows(riser, r, c + w, tmpdir)
            worst = max(worst, bad)
            per_run.append(res)
        conv[p["ug"]] = {}
        for T in sorted(per_run[0]):
            row = {}
            for grp, names in (("centre", c), ("wall", w)):
                row[grp] = {m: ci([sum(res[T][n][m] for n in names) / len(names)
                                   for res in per_run])
                            for m in ("time_fraction", "frequency_hz")}
            conv[p["ug"]][T] = row
    return conv, worst


def band_mode(point):
    """The significant wavelet band carrying the cluster peaks, most often over probes and seeds:
    (level, lo, hi, probe-runs in it, probe-runs with a band, all probe-runs); level 0 and NaN
    limits when no probe-run has a band."""
    from collections import Counter
    cnt, tot = Counter(), 0
    for r in point["runs"]:
        for n, w in r["wavelet"].items():
            tot += 1
            if w["has_band"]:
                cnt[(w["level"], round(w["band"][0], 3), round(w["band"][1], 3))] += 1
    if not cnt:
        return 0, float("nan"), float("nan"), 0, 0, tot
    (lvl, lo, hi), k = cnt.most_common(1)[0]
    return lvl, lo, hi, k, sum(cnt.values()), tot


def edge_and_middle(run, names, width):
    """The probes of `names` whose window reaches within 5% of the width of a wall, and those
    centred in the central quarter (Fig. 21). Without window attributes (results written before
    them) the window is the cell containing the probe."""
    nx = case_number(run["case"], "nx")
    edge, mid = [], []
    for n in names:
        x = run["probes"][n][0]
        inst = run["instrument"].get(n, {})
        x0 = inst.get("window_x0_m", math.floor(x / width * nx) * width / nx)
        x1 = inst.get("window_x1_m", x0 + width / nx)
        if x0 < 0.05 * width or x1 > 0.95 * width:
            edge.append(n)
        elif 0.375 < x / width < 0.625:
            mid.append(n)
    return edge, mid


NULL_MODEL_TEXT = (
    "**The null model.** Every probe's cluster statistics come with those of its own signal "
    "permuted 200 times: the same samples in a random order, so the same amplitude distribution "
    "and no temporal structure. A probe's statistics are noise-dominated when its cluster "
    "frequency is within 3 sd of its permuted copies' or its variance is below twice its Poisson "
    "counting floor (docs/analysis.md). The column 'null model' gives the permuted copies' value, "
    "averaged as riser's (for the PSD and wavelet rows: in how many probe-runs a peak or band is "
    "significant, p < 0.01 against the permuted copies, corrected for the number of frequency "
    "bins or wavelet levels tested); 'physics or noise?' reads 'counting noise' when "
    "more than half of the probe-runs a row comes from are noise-dominated and most of those fail "
    "the counting-floor test, 'no temporal structure' when most of them pass it (their parcel "
    "counts vary more than independent parcels', but a sample carries no memory of the one "
    "before, so the statistic equals that of the samples in random order), 'physics' otherwise, "
    "and 'not significant' for a PSD or wavelet row in which no peak or band passed its test. "
    "Dominant and wavelet frequencies are averaged over the probe-runs where they are "
    "significant.")

AGREEMENT_WORDS = ("inside", "overlaps", "same band", "wall higher", "wall >", "falls at")


def null_sentences(rows, kinds):
    """One bullet per row the null model speaks to: what riser and the null model give and what
    that makes of the row's reading against the paper."""
    out = []
    for (q, _, _, v, null, vd, pn), kind in zip(rows, kinds):
        if not kind:
            continue
        agree = any(w in vd for w in AGREEMENT_WORDS)
        head = f"- **{q}**: riser {v}; null model {null}."
        if pn == "not significant":
            what = "peak" if "PSD" in q or "periodogram" in q else "band"
            out.append(f"{head} No {what} passed the significance test in any probe-run: there is "
                       f"no {'dominant frequency' if what == 'peak' else 'cluster band'} to "
                       f"compare with the paper's.")
        elif pn.startswith("counting noise"):
            out.append(f"{head} The null model reproduces it "
                       f"({pn[len('counting noise (null reproduces it: '):-1]}): "
                       f"it measures counting noise, not clusters"
                       + (f", so the table's '{vd}' is no agreement with the paper." if agree
                          else "."))
        elif pn.startswith("no temporal structure"):
            out.append(f"{head} The null model reproduces it "
                       f"({pn[len('no temporal structure (null reproduces it: '):-1]}): the "
                       f"parcel counts vary more than independent parcels' would, but one sample "
                       f"carries no memory of the one before, so the statistic is that of the "
                       f"samples' distribution in any order, not of structures lasting in time"
                       + (f"; the table's '{vd}' is no agreement with the paper." if agree
                          else "."))
        elif pn.startswith("physics"):
            out.append(f"{head} Distinguishable from the null model "
                       f"({pn[len('physics ('):-1]}): a statistic of the flow's structure"
                       + (f", and the table's '{vd}' stands." if vd else "."))
        elif pn.startswith("n/a"):
            out.append(f"{head} These results were written without the null model.")
        else:
            tail = "."
            if agree:
                tail = (f"; the table's '{vd}' holds only where it is physics." if "physics" in pn
                        else f"; so the table's '{vd}' is no agreement with the paper.")
            out.append(f"{head} By group: {pn}{tail}")
    return out


def window_desc(run, name):
    """A probe's window: shape and size [mm] from its /probes attributes (the cell containing it
    for results written before them)."""
    inst = run["instrument"].get(name, {})
    if "window_x0_m" not in inst:
        w, h, nx = geometry_of(run["case"], [])
        ny = case_number(PROBE_BLOCK.sub("", run["case"]), "ny")
        return f"cell {1000 * w / nx:.3g} x {1000 * h / ny:.3g} mm"
    if inst.get("window") == "disc":
        return f"disc r = {1000 * inst['radius_m']:.3g} mm"
    dx = 1000 * (inst["window_x1_m"] - inst["window_x0_m"])
    dy = 1000 * (inst["window_y1_m"] - inst["window_y0_m"])
    return f"{inst.get('window', 'cell')} {dx:.3g} x {dy:.3g} mm"


def averaging_desc(inst):
    a = inst.get("averaging")
    if a == "SAMPLE_INTERVAL":
        return f"box-car over the sample interval ({1000 * inst.get('averaging_s', 0):.3g} ms)"
    if a == "INSTANTANEOUS":
        return "instantaneous"
    return "instantaneous (results without an averaging attribute)"


def probe_table(points):
    """The per-probe rows: probe, window, averaging, then per Ug (seed means, ' / ' between the
    Ugs) the mean parcels per sample, the effective parcels, the dispersion index and the share of
    the runs in which the probe is noise-dominated."""
    import numpy as np
    r0 = points[0]["runs"][0]
    c, w, wn = groups(r0)
    names = c + w + [n for n in wn if n not in c + w]

    def per_ug(name, key):
        vals = []
        for p in points:
            v = [r["instrument"].get(name, {}).get(key) for r in p["runs"]]
            v = [x for x in v if isinstance(x, float)]
            vals.append(f"{np.mean(v):.3g}" if v else "n/a")
        return " / ".join(vals)

    rows = []
    for n in names:
        nd = " / ".join(f"{100 * np.mean(f):.0f}%" if f else "n/a"
                        for f in (noise_flags(p, [n]) for p in points))
        rows.append((n, window_desc(r0, n), averaging_desc(r0["instrument"].get(n, {})),
                     per_ug(n, "mean_parcels"), per_ug(n, "effective_parcels"),
                     per_ug(n, "dispersion_index"), nd))
    return rows


def table_rows(points):
    """The rows of the table against the paper, from one validation's sweep points: (rows, kinds,
    nums). rows: (quantity, paper, experiments, riser, null model, reads, physics or noise?);
    kinds: "cluster" | "spectral" | None, the rows the null model speaks to; nums: per row the
    CIs (ci() tuples) of the numbers the riser column states, which the convergence column
    compares across settings (empty where the row's number has no CI: a pooled histogram, a
    modal wavelet level)."""
    import numpy as np
    by_ug = {p["ug"]: p for p in points}
    p49 = by_ug.get(4.9, points[len(points) // 2])
    p8 = by_ug.get(8.0, points[-1])
    nums = []
    rows = []  # (quantity, paper, experiments, riser, null model, verdict, physics or noise?)
    kinds = []  # "cluster" | "spectral" | None per row: the rows the null model speaks to

    def add(q, paper, exp, value, v="", null="-", pon="-", kind=None, n=()):
        rows.append((q, paper, exp, value, null, v, pon))
        kinds.append(kind)
        nums.append(list(n))

    def pct(c):
        return fmt_ci(c, 100, ".2f", "%")

    c8, w8, _ = groups(p8["runs"][0])
    cell = all(r["instrument"].get(n, {}).get("window", "cell") == "cell"
               for p in points for r in p["runs"] for n in r["probes"])
    wall_label = "wall cell" if cell else "wall window"
    tf_c, tf_w = averaged(p8, "time_fraction", c8), averaged(p8, "time_fraction", w8)
    add(f"cluster time fraction, centre, heights 0.1-0.9 m (Ug {p8['ug']:g}, Fig. 15)", "7-11%",
        "Manyele: 0-10% (Ug 5.5-10); Sharma: 15-20% (Ug 4.0-6.6)", pct(tf_c),
        verdict(tf_c, 7, 11, 100), pct(averaged(p8, "null_time_fraction", c8)),
        physics_or_noise(noise_flags(p8, c8)), "cluster", [tf_c])
    add(f"cluster time fraction, {wall_label} (Ug {p8['ug']:g}, Fig. 15)", "13-18%",
        "Manyele: 15-20%", pct(tf_w), verdict(tf_w, 13, 18, 100),
        pct(averaged(p8, "null_time_fraction", w8)), physics_or_noise(noise_flags(p8, w8)),
        "cluster", [tf_w])
    for p in points:
        if p is p8:
            continue
        c, w, _ = groups(p["runs"][0])
        a1, a2 = averaged(p, "time_fraction", c), averaged(p, "time_fraction", w)
        add(f"cluster time fraction, centre / wall (Ug {p['ug']:g})", "7-11% / 13-18% (at 8.0)",
            "as above", f"{pct(a1)} / {pct(a2)}",
            f"{verdict(a1, 7, 11, 100)} / {verdict(a2, 13, 18, 100)}",
            f"{pct(averaged(p, 'null_time_fraction', c))} / "
            f"{pct(averaged(p, 'null_time_fraction', w))}",
            physics_or_noise_groups([("centre", noise_flags(p, c)), ("wall", noise_flags(p, w))]),
            "cluster", [a1, a2])
    sc, sw = slope(p8, "time_fraction", c8), slope(p8, "time_fraction", w8)
    add(f"time fraction against height: slope, centre / wall (Ug {p8['ug']:g}, Fig. 15)",
        "falls with height at the centre; about constant at the wall", "-",
        f"{fmt_ci(sc, 100, '.2f')} / {fmt_ci(sw, 100, '.2f')} %/m",
        ("falls" if sc[1] + (sc[2] if math.isfinite(sc[2]) else 0) < 0 else
         "does not fall") + " at the centre",
        f"{fmt_ci(slope(p8, 'null_time_fraction', c8), 100, '.2f')} / "
        f"{fmt_ci(slope(p8, 'null_time_fraction', w8), 100, '.2f')} %/m",
        physics_or_noise_groups([("centre", noise_flags(p8, c8)), ("wall", noise_flags(p8, w8))]),
        "cluster", [sc, sw])
    fc, fw = averaged(p8, "frequency_hz", c8), averaged(p8, "frequency_hz", w8)
    nfc, nfw = averaged(p8, "null_frequency_hz", c8), averaged(p8, "null_frequency_hz", w8)
    add(f"cluster frequency, centre / wall (Ug {p8['ug']:g}, Fig. 16)", "3-7 Hz, wall > centre",
        "Manyele: 0-10 Hz centre, 5-20 Hz wall; 6-12 Hz in the riser",
        f"{fmt_ci(fc, 1, '.2f')} / {fmt_ci(fw, 1, '.2f')} Hz",
        f"{verdict(fc, 3, 7)} / {verdict(fw, 3, 7)}; wall {'>' if fw[1] > fc[1] else '<='} centre",
        f"{fmt_ci(nfc, 1, '.2f')} / {fmt_ci(nfw, 1, '.2f')} Hz",
        physics_or_noise_groups([("centre", noise_flags(p8, c8)), ("wall", noise_flags(p8, w8))]),
        "cluster", [fc, fw])
    dc = averaged(p8, "mean_duration_s", c8, skip_empty=True)
    dw = averaged(p8, "mean_duration_s", w8, skip_empty=True)
    ndc = averaged(p8, "null_mean_duration_s", c8, skip_empty=True)
    ndw = averaged(p8, "null_mean_duration_s", w8, skip_empty=True)
    add(f"mean cluster duration (Eq. 34), centre / wall (Ug {p8['ug']:g}); the probe sample "
        f"interval is {1000 / p8['runs'][0]['rate']:.2g} ms",
        "not stated; time fraction / frequency implies 10-60 ms (7-18% at 3-7 Hz)", "-",
        f"{fmt_ci(dc, 1000, '.3g')} / {fmt_ci(dw, 1000, '.3g')} ms",
        verdict(dc, 0.010, 0.060) + " / " + verdict(dw, 0.010, 0.060),
        f"{fmt_ci(ndc, 1000, '.3g')} / {fmt_ci(ndw, 1000, '.3g')} ms",
        physics_or_noise_groups([("centre", noise_flags(p8, c8, True)),
                                 ("wall", noise_flags(p8, w8, True))]), "cluster", [dc, dw])
    f01 = per_probe(p8, 'frequency_hz', c8[:1])[c8[0]]
    add(f"cluster frequency at 0.1 m against the mean over heights, centre (Ug {p8['ug']:g}, "
        f"Fig. 16)", "rises at the bottom", "-",
        f"{fmt_ci(f01, 1, '.2f')} against "
        f"{fmt_ci(fc, 1, '.2f')} Hz", "",
        f"{fmt_ci(per_probe(p8, 'null_frequency_hz', c8[:1])[c8[0]], 1, '.2f')} against "
        f"{fmt_ci(nfc, 1, '.2f')} Hz",
        physics_or_noise_groups([(c8[0], noise_flags(p8, c8[:1])),
                                 ("all heights", noise_flags(p8, c8))]), "cluster", [f01])
    allp = lambda p: list(p["runs"][0]["probes"])  # noqa
    vals = "; ".join(f"{p['ug']:g}: {fmt_ci(averaged(p, 'frequency_hz', allp(p)), 1, '.2f')}"
                     for p in points)
    nvals = "; ".join(f"{p['ug']:g}: {fmt_ci(averaged(p, 'null_frequency_hz', allp(p)), 1, '.2f')}"
                      for p in points)
    add("cluster frequency against Ug, all probes, Soong (Fig. 18) [Hz]",
        "below the experiments, same trend", "Sharma: 6-9 Hz; (Helland, 2D DPM: 7-12 Hz)", vals, "",
        nvals, physics_or_noise_groups([(f"Ug {p['ug']:g}", noise_flags(p, allp(p)))
                                        for p in points]), "cluster",
        [averaged(p, 'frequency_hz', allp(p)) for p in points])

    def significant_values(p, names, source, scale=1.0, spec=".3g"):
        """The CI over runs of the per-run mean over the probes with a significant peak or band,
        the median over those probe-runs and how many they are; "none significant in n of n" when
        there are none."""
        v = [x for r in p["runs"] for x in probe_values(r, "", names, source)]
        k, n = significance_count(p, names, source)
        if not v:
            return f"none significant in {n} of {n} probe-runs"
        return (f"{fmt_ci(averaged(p, '', names, source), scale, spec)}; median "
                f"{np.median(v) * scale:{spec}}; significant in {k} of {n} probe-runs")

    def sig_null(p, names, source, what):
        k, n = significance_count(p, names, source)
        return f"significant {what} in {k} of {n} probe-runs"

    wv = "; ".join(f"{p['ug']:g}: {significant_values(p, allp(p), 'wavelet', spec='.2f')}"
                   for p in points)
    add("cluster frequency against Ug, all probes, wavelet (Fig. 18) [Hz]",
        "agrees with the experiments", "Sharma: 6-9 Hz", wv,
        "; ".join(f"{p['ug']:g}: {verdict(averaged(p, '', allp(p), 'wavelet'), 6, 9)}"
                  for p in points),
        "; ".join(f"{p['ug']:g}: {sig_null(p, allp(p), 'wavelet', 'band')}" for p in points),
        spectral_verdict([(f"Ug {p['ug']:g}", noise_flags(p, allp(p), source="wavelet"))
                          for p in points]), "spectral",
        [averaged(p, '', allp(p), 'wavelet') for p in points])
    _, _, wn = groups(p49["runs"][0])
    W = geometry_of(p49["runs"][0]["case"], [])[0]
    edge, mid = edge_and_middle(p49["runs"][0], wn, W)
    fe, fm = averaged(p49, "frequency_hz", edge), averaged(p49, "frequency_hz", mid)
    nfe, nfm = averaged(p49, "null_frequency_hz", edge), averaged(p49, "null_frequency_hz", mid)
    add(f"cluster frequency across the width at mid-height, windows within 5% of the width from "
        f"a wall / central quarter "
        f"(Ug {p49['ug']:g}, Fig. 21)", "higher near the walls", "-",
        f"{fmt_ci(fe, 1, '.2f')} / {fmt_ci(fm, 1, '.2f')} Hz",
        "wall higher" if fe[1] > fm[1] else "wall not higher",
        f"{fmt_ci(nfe, 1, '.2f')} / {fmt_ci(nfm, 1, '.2f')} Hz",
        physics_or_noise_groups([("walls", noise_flags(p49, edge)),
                                 ("centre", noise_flags(p49, mid))]), "cluster", [fe, fm])
    ec = averaged(p8, "mean_eps_s_in_cluster", c8, skip_empty=True)
    ew = averaged(p8, "mean_eps_s_in_cluster", w8, skip_empty=True)
    nec = averaged_values([[null_eps_in_clusters(r, n) for n in c8 if r["clusters"][n]["count"]]
                           for r in p8["runs"]])
    new = averaged_values([[null_eps_in_clusters(r, n) for n in w8 if r["clusters"][n]["count"]]
                           for r in p8["runs"]])
    add(f"mean eps_s inside clusters, centre / wall (Ug {p8['ug']:g}, Fig. 17)",
        "0.05-0.1, wall > centre", "consistent with Manyele",
        f"{fmt_ci(ec, 1, '.3f')} / {fmt_ci(ew, 1, '.3f')}",
        f"{verdict(ec, 0.05, 0.1)} / {verdict(ew, 0.05, 0.1)}",
        f"{fmt_ci(nec, 1, '.3f')} / {fmt_ci(new, 1, '.3f')} (the samples above the threshold, "
        f"which a permutation keeps)",
        physics_or_noise_groups([("centre", noise_flags(p8, c8, True)),
                                 ("wall", noise_flags(p8, w8, True))]), "cluster", [ec, ew])
    c49, w49, _ = groups(p49["runs"][0])

    def in_band_share(p, names, source):
        v = [x for r in p["runs"] for x in probe_values(r, "", names, source)]
        return f"; {100 * np.mean([0.1 <= x <= 1.0 for x in v]):.0f}% of them in 0.1-1.0 Hz" if v \
            else ""

    dom = averaged(p49, "", allp(p49), "dominant")
    add(f"dominant PSD frequency, Welch (8 segments, as stored), all probes (Ug {p49['ug']:g}, "
        f"Fig. 19)", "0.1-1.0 Hz", "-",
        significant_values(p49, allp(p49), "dominant") + in_band_share(p49, allp(p49), "dominant"),
        verdict(dom, 0.1, 1.0), sig_null(p49, allp(p49), "dominant", "peak"),
        spectral_verdict([("", noise_flags(p49, allp(p49), source="dominant"))]), "spectral",
        [dom])
    pgc = averaged(p49, "", c49 + w49, "periodogram")
    add(f"dominant frequency of the whole-signal periodogram (the paper's FFT; resolution "
        f"{p49['runs'][0]['periodogram_resolution_hz']:.2g} Hz), centre and wall probes (Ug "
        f"{p49['ug']:g}, Fig. 19)", "0.1-1.0 Hz", "-",
        significant_values(p49, c49 + w49, "periodogram")
        + in_band_share(p49, c49 + w49, "periodogram"),
        verdict(pgc, 0.1, 1.0), sig_null(p49, c49 + w49, "periodogram", "peak"),
        spectral_verdict([("", noise_flags(p49, c49 + w49, source="periodogram"))]), "spectral",
        [pgc])
    lvl, lo, hi, k, kb, tot = band_mode(p49)
    add(f"wavelet band carrying the cluster peaks (Ug {p49['ug']:g}, Fig. 20)",
        "0.52-1.04 Hz (level 7 of 7)", "-",
        f"level {lvl}: {lo:.3g}-{hi:.3g} Hz at {k} of the {kb} probe signals with a band"
        if kb else f"none significant in {tot} of {tot} probe-runs",
        ("same band" if abs(lo - 0.52) < 0.01 and abs(hi - 1.04) < 0.01 else "other band")
        if kb else "n/a", f"significant band in {kb} of {tot} probe-runs",
        spectral_verdict([("", noise_flags(p49, allp(p49), source="wavelet"))]), "spectral")
    for p in points:
        ca = ci([region_ratio(r, "eps_s") for r in p["runs"]])
        va = ci([region_ratio(r, "vp_y") for r in p["runs"]])
        add(f"core-annulus: time-mean eps_s, outer 5% of the width / central 20%, upper 2/3 (Ug "
            f"{p['ug']:g}, Fig. 8)", "denser near the walls (> 1)", "-", fmt_ci(ca, 1, ".3g"),
            "annulus" if ca[1] - (ca[2] if math.isfinite(ca[2]) else 0) > 1 else "no annulus",
            n=[ca])
        dm = [densest_off_centre(r) for r in p["runs"]]
        dr, dx = ci([d[0] for d in dm]), ci([d[1] for d in dm])
        h = dr[2] if math.isfinite(dr[2]) else 0
        add(f"core-annulus: the densest time-mean eps_s across the width (upper 2/3, halves "
            f"mirrored) / the central 20%, and its distance from the wall (Ug {p['ug']:g}, Fig. 8)",
            "densest at the walls", "-",
            f"{fmt_ci(dr, 1, '.3g')} at {fmt_ci(dx, 1000, '.2g')} mm (a cell centre)",
            (f"a denser ring {dx[1] * 1000:.2g} mm from the wall" if dx[1] > 0.05 * riser_width(p["runs"][0]["x"])
             else "densest at the wall") if dr[1] - h > 1 else "no denser region",
            # The position is a cell centre: seeds agree on it exactly, so its CI says nothing
            # and only the ratio is compared across settings.
            n=[dr])
        add(f"axial particle velocity, wall / centre, same regions (Ug {p['ug']:g}, Fig. 10)",
            "lower near the walls (< 1)", "-", fmt_ci(va, 1, ".3g"),
            "lower at the wall" if va[1] + (va[2] if math.isfinite(va[2]) else 0) < 1 else
            "not lower", n=[va])
    sx = ci([r["hist"]["vp_x"][3] for r in p49["runs"]])
    sy = ci([r["hist"]["vp_y"][3] for r in p49["runs"]])
    mx = hist_moments(*pooled_hist(p49, "vp_x"))
    my = hist_moments(*pooled_hist(p49, "vp_y"))
    add(f"velocity histograms: sigma lateral / axial (Ug {p49['ug']:g}, Fig. 11)",
        "Gaussian; axial sigma > lateral", "Gidaspow & Huilin: anisotropic",
        f"{fmt_ci(sx, 1, '.3g')} / {fmt_ci(sy, 1, '.3g')} m/s; skewness {mx[2]:.2f} / {my[2]:.2f},"
        f" excess kurtosis {mx[3]:.2f} / {my[3]:.2f}",
        "axial > lateral" if sy[1] > sx[1] else "axial <= lateral", n=[sx, sy])
    ge, gt, gc = granular_pooled(p49)
    j = int(np.argmax(gt)) if len(gt) else 0
    rises_falls = len(gt) > 2 and 0 < j < len(gt) - 1
    add(f"granular temperature against eps_s (Ug {p49['ug']:g}, Fig. 12)",
        "rises, peaks, falls towards packing", "Neri & Gidaspow, Huilin (TFM): same trend",
        (f"peak {gt[j]:.3g} m²/s² at eps_s {ge[j]:.3g}; {gt[0]:.3g} at {ge[0]:.3g}, {gt[-1]:.3g} "
         f"at {ge[-1]:.3g}") if len(gt) else "n/a", "rises then falls" if rises_falls else
        "no interior peak")
    ce, f1, f0, fk = collisions_pooled(p49)
    # A bin without collisions (a short run's most dilute bins) has no ratio.
    hit = f0 > 0
    ce, f1, f0, fk = ce[hit], f1[hit], f0[hit], fk[hit]
    if len(ce):
        low = ce <= 0.02
        add(f"collision frequency: with g0 / with g0 = 1 at the densest bin (Ug {p49['ug']:g}, "
            f"Fig. 13)", "g0 above g0 = 1, the gap grows with eps_s", "-",
            f"{f1[-1] / f0[-1]:.3g} at eps_s {ce[-1]:.3g}; {f1[0] / f0[0]:.3g} at {ce[0]:.3g} "
            f"(Eq. 3 there: {g0_eq3(ce[0]):.3g})",
            "above" if f1[-1] > f0[-1] else "not above")
        ratio = f1[low] / fk[low] if low.any() else np.array([np.nan])
        add(f"collision frequency against Eq. 33, bins with eps_s <= 0.02 of the gas field's eps_s "
            f"(Ug {p49['ug']:g}, Fig. 13)", "close at low eps_s", "-",
            f"DSMC / Eq. 33 = {np.nanmin(ratio):.3g} to {np.nanmax(ratio):.3g}", "")
    point_rows(p49, add)
    return rows, kinds, nums


def loglog_slope(run):
    """Least-squares slope of log theta on log eps_s over the probes of a run with both > 0."""
    import numpy as np
    xy = [(math.log(float(np.mean(run["probes"][n][2]))), math.log(t))
          for n, t in (run.get("theta_point") or {}).items()
          if t > 0 and np.mean(run["probes"][n][2]) > 0]
    if len(xy) < 3:
        return float("nan")
    x, y = np.array(xy).T
    return float(np.polyfit(x, y, 1)[0])


def dsmc_eq33_ratio(run, eps_hi=None):
    """Count-weighted mean over the bins on the DSMC's eps_s (up to eps_hi) of DSMC / Eq. 33."""
    import numpy as np
    d = run["collisions_dsmc"]
    m = (d["count"] > 0) & (d["ktgf"] > 0) & (d["frequency"] > 0)
    if eps_hi is not None:
        m &= d["eps_s_bin"] <= eps_hi
    if not m.any():
        return float("nan")
    return float(np.sum(d["count"][m] * d["frequency"][m] / d["ktgf"][m]) / np.sum(d["count"][m]))


def point_rows(p49, add):
    """The rows of Eq. (32) at a point over time and of Eq. (33) on the DSMC's eps_s, where the
    results have them (solvers before them wrote neither)."""
    import numpy as np
    runs = p49["runs"]
    c49, w49, _ = groups(runs[0])
    if all(r.get("theta_point") for r in runs):
        mean_eps = lambda r, names: float(np.mean([np.mean(r["probes"][n][2]) for n in names]))  # noqa
        tc = ci([np.mean([r["theta_point"][n] for n in c49]) for r in runs])
        tw = ci([np.mean([r["theta_point"][n] for n in w49]) for r in runs])
        ec = np.mean([mean_eps(r, c49) for r in runs])
        ew = np.mean([mean_eps(r, w49) for r in runs])
        ge, gt, _ = granular_pooled(p49)
        cell = lambda e: float(np.exp(np.interp(np.log(e), np.log(ge), np.log(np.maximum(gt, 1e-30)))))  # noqa
        add(f"granular temperature at a point over time (Eq. 32 from the velocity histograms of "
            f"each probe window over the record, the paper's reading), centre / wall (Ug "
            f"{p49['ug']:g}, Fig. 12)", "from the histograms at a point (its Fig. 11)",
            "Gidaspow & Huilin: from histograms at a point",
            f"{fmt_ci(tc, 1, '.3g')} / {fmt_ci(tw, 1, '.3g')} m²/s² at time-mean eps_s "
            f"{ec:.2g} / {ew:.2g}",
            f"{tc[1] / cell(ec):.2g} / {tw[1] / cell(ew):.2g} times the per-cell theta at the same "
            f"eps_s" if len(ge) else "", n=[tc, tw])
        sl = ci([loglog_slope(r) for r in runs])
        lo = min(float(np.mean(r["probes"][n][2])) for r in runs for n in r["theta_point"])
        hi = max(float(np.mean(r["probes"][n][2])) for r in runs for n in r["theta_point"])
        h = sl[2] if math.isfinite(sl[2]) else 0.0
        add(f"granular temperature at a point over time against eps_s: slope of log theta on log "
            f"eps_s over all probes (Ug {p49['ug']:g}, Fig. 12)",
            "rises, peaks, falls towards packing", "Neri & Gidaspow, Huilin (TFM): same trend",
            f"{fmt_ci(sl, 1, '.2f')} over time-mean eps_s {lo:.2g}-{hi:.2g}",
            "falls with eps_s" if sl[1] + h < 0 else "rises with eps_s" if sl[1] - h > 0
            else "no trend", n=[sl])
    if all(r.get("collisions_dsmc") is not None for r in runs):
        low = ci([dsmc_eq33_ratio(r, 0.02) for r in runs])
        every = ci([dsmc_eq33_ratio(r) for r in runs])
        add(f"collision frequency against Eq. 33 on the DSMC's own eps_s (the cell's parcel count, "
            f"which Eq. 2-3 were evaluated with), bins with eps_s <= 0.02 / all bins (Ug "
            f"{p49['ug']:g}, Fig. 13)", "close at low eps_s", "-",
            f"DSMC / Eq. 33 = {fmt_ci(low, 1, '.3g')} / {fmt_ci(every, 1, '.3g')} (bin ratios, "
            f"count-weighted)",
            # Eq. (2) summed over partners with in-plane (2D) Maxwellian velocities of variance
            # theta per component: n pi d^2 g0 <|g|> with <|g|> = sqrt(pi theta), i.e.
            # 6 sqrt(pi) (eps_s / d) g0 sqrt(theta) per particle; Eq. (33)'s 6.77 = 12 / sqrt(pi)
            # is that times 2 / pi. So DSMC / Eq. 33 = pi / 2 = 1.571 is agreement.
            f"{low[1] / (math.pi / 2):.2f} times pi/2, the ratio of Eq. 2's in-plane Maxwellian "
            f"rate to Eq. 33", n=[low, every])


SETTINGS_TEXT = """**Converged?** Each number of a row is compared along the settings run, coarse to fine, \
with the criterion of the convergence ladders (docs/convergence.md): two consecutive settings \
agree when the change of the seed mean is within the root sum of squares of their 95% CI \
half-widths, and a number is converged from the coarsest setting from which every consecutive \
pair agrees. A row reads 'converged from S' when every number it states is, 'not converged' \
(with the number at each setting) when one of them changes at the finest pair, and \
'undetermined' when a number has no CI (a histogram pooled over the runs, a modal wavelet band) \
or a setting lacks the row. {grid} A row that is converged but noise (counting noise, or no \
temporal structure) is converged noise; the column 'physics or noise?' says which."""


def grid_note(labels, grid_labels=()):
    """What the settings did not refine, in a sentence."""
    grids = {lab.split(", ")[1] for lab in labels}
    weights = {lab.split(", ")[0] for lab in labels}
    if grid_labels:
        return (f"Two ladders were run: the parcel weight ({'; '.join(labels)}) and the grid "
                f"({'; '.join(grid_labels)}); a row's verdict names both, and it is converged "
                f"only when it is converged in each. The table's numbers come from the finest "
                f"weight on the coarsest grid, so where the grid ladder moves a number, the "
                f"table's value is not the converged one either.")
    if len(labels) < 2:
        return "Only one setting was run, so no row is shown to be converged."
    if len(grids) == 1:
        return (f"Only the parcel weight was refined; every setting has the grid "
                f"{next(iter(grids))}, so 'converged' here is converged in the parcel weight at "
                f"this grid, not in the grid (the grid ladder of docs/convergence.md).")
    if len(weights) == 1:
        return (f"Only the grid was refined; every setting has {next(iter(weights))}, so "
                f"'converged' here is converged in the grid at this weight.")
    return "The settings change both the parcel weight and the grid."


def portable_manifest(man, out):
    """The manifest kept beside the figures, with the folders the runs were stored in (OUT may be
    a link to them) and the service folder named as the rebuild commands name them."""
    rel = os.path.relpath(out, ROOT) if out.startswith(ROOT + os.sep) else out
    swaps = [(os.path.realpath(out), rel), (out, rel)]
    m = re.search(r"--local-service (\S+)", man.get("command", ""))
    if m:
        swaps.insert(0, (m.group(1), rel + "-service"))

    def fix(v):
        if isinstance(v, str):
            for a, b in swaps:
                v = v.replace(a, b)
            return v
        if isinstance(v, list):
            return [fix(x) for x in v]
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        return v

    return fix(man)


def cells_of(label):
    """The cell count of a setting label ("10 per parcel, 40 x 150, ...")."""
    nx, ny = label.split(", ")[1].split(" x ")
    return float(nx) * float(ny)


def join_verdicts(weight, grid):
    """A row's verdict over the weight ladder and the grid ladder: converged when both are, not
    converged when one is not, else undetermined; the text names both."""
    st = ("converged" if weight[0] == grid[0] == "converged" else
          "not converged" if "not converged" in (weight[0], grid[0]) else "undetermined")
    return st, f"weight: {weight[1]}; grid: {grid[1]}"


def setting_label(run):
    """A run's numerical setting as the ladders name it: real particles per parcel and cells."""
    text = run["case"]
    w = case_number(text, "real_per_parcel")
    nx, ny = case_number(text, "nx"), case_number(text, "ny")
    dt = case_number(text, "dt_max_s")
    return (f"{w:g} per parcel, {nx:g} x {ny:g}" + (f", dt_max {dt:g} s" if dt else ""))


def settings_verdicts(tables, labels):
    """Per row of the finest table (the last), the convergence verdict over the settings (coarse to
    fine) with convergence.py's criterion, applied to each number of the row: 'converged' when
    every number is converged, else 'not converged' when a number's finest pair differs, else
    'undetermined'. Rows are matched by their quantity text. Returns [(status, text)]."""
    rows_f, _, nums_f = tables[-1]
    index = [{r[0]: k for k, r in enumerate(t[0])} for t in tables]
    out = []
    for k, row in enumerate(rows_f):
        if len(tables) < 2:
            out.append(("undetermined", "one setting: not refined"))
            continue
        ks = [ix.get(row[0]) for ix in index]
        if any(j is None for j in ks):
            out.append(("undetermined", "the row is missing at a coarser setting"))
            continue
        series = [t[2][j] for t, j in zip(tables, ks)]
        if not nums_f[k] or any(len(s) != len(nums_f[k]) for s in series):
            out.append(("undetermined", "no CI (pooled over the runs, or a modal band)"))
            continue
        verdicts = []
        for i in range(len(nums_f[k])):
            cis = [{"mean": s[i][1], "half": s[i][2]} for s in series]
            verdicts.append((cv.converged_at(cis, labels), [s[i][1] for s in series]))
        stats = [v["status"] for v, _ in verdicts]
        if all(x == "converged" for x in stats):
            rung = max((labels.index(v["rung"]) for v, _ in verdicts))
            # Weak as in the ladders: a CI wider than half the value agrees with almost anything.
            weak = any(abs(s[-1][2]) > cv.WEAK_RELATIVE_CI * abs(s[-1][1]) for s in
                       ([x[i] for x in series] for i in range(len(nums_f[k]))))
            out.append(("converged", f"converged from {labels[rung]}"
                        + ("; weak: a CI wider than half the value" if weak else "")))
        elif "not converged" in stats:
            moves = "; ".join(" -> ".join(f"{m:.3g}" for m in ms) for v, ms in verdicts
                              if v["status"] == "not converged")
            out.append(("not converged", f"not converged: {moves}"))
        else:
            out.append(("undetermined", "a setting without a finite CI"))
    return out


def cmd_doc(a):
    import numpy as np
    outs = [os.path.abspath(o) for o in a.out]
    out = outs[-1]
    riser = a.riser or os.path.join(os.path.abspath(a.bin_dir), "client", "riser")
    if not os.access(riser, os.X_OK):
        raise ValidationError(f"riser: {riser} is not an executable (build it, or give --bin-dir)")
    doc = os.path.abspath(a.doc)
    figdir = os.path.abspath(a.figures or os.path.join(os.path.dirname(doc), "figures", "validation"))
    os.makedirs(figdir, exist_ok=True)
    man, points = load_results(out)
    by_ug = {p["ug"]: p for p in points}
    p49 = by_ug.get(4.9, points[len(points) // 2])
    p8 = by_ug.get(8.0, points[-1])
    tmp = os.path.join(out, "tmp-analyze")
    os.makedirs(tmp, exist_ok=True)
    conv, worst = convergence(points, riser, tmp)
    os.rmdir(tmp)

    figs = fig_profiles(points, figdir) + fig_height(points, figdir) + fig_ug(points, figdir)
    figs += fig_width(points, figdir) + fig_spectra_wavelet(p49, figdir)
    figs += fig_hist_theta_coll(p49, figdir) + fig_convergence(conv, figdir)
    rel = os.path.relpath(figdir, os.path.dirname(doc))

    r0 = points[0]["runs"][0]
    end_s = case_number(r0["case"], "end_s")
    avg_s = case_number(r0["case"], "averaging_start_s")
    obs_s = float(r0["t"][-1] - r0["t"][0]) if len(r0["t"]) > 1 else 0.0
    seeds = min(len(p["runs"]) for p in points)
    rows, kinds, nums = table_rows(points)
    # The same table at every coarser setting given before OUT, for the convergence column.
    tables, labels, settings_men = [], [], []

    def load_other(o):
        m_o, pts_o = load_results(o)
        # The same analysis as OUT's (it adds the whole-signal periodogram the table reads).
        tmp_o = os.path.join(o, "tmp-analyze")
        os.makedirs(tmp_o, exist_ok=True)
        convergence(pts_o, riser, tmp_o)
        os.rmdir(tmp_o)
        settings_men.append((o, m_o, pts_o))
        return table_rows(pts_o), setting_label(pts_o[0]["runs"][0])

    for o in outs[:-1]:
        t, lab = load_other(o)
        tables.append(t)
        labels.append(lab)
    tables.append((rows, kinds, nums))
    labels.append(setting_label(r0))
    if len(set(labels)) != len(labels):
        raise ValidationError(f"the settings {labels} repeat: give each OUT at another setting, "
                              f"coarse to fine")
    settings = settings_verdicts(tables, labels)
    # The grid ladder: the weight ladder's setting of the grid rungs' weight, then the rungs by
    # cell count; its verdicts join the weight's row by row.
    grid_labels = []
    if a.grid:
        rungs = sorted((load_other(os.path.abspath(o)) for o in a.grid),
                       key=lambda tl: cells_of(tl[1]))
        weights = {lab.split(", ")[0] for _, lab in rungs}
        base = [k for k, lab in enumerate(labels) if lab.split(", ")[0] in weights]
        if len(weights) != 1 or not base:
            raise ValidationError(f"--grid: the rungs {[lab for _, lab in rungs]} must share one "
                                  f"parcel weight that a setting of the weight ladder {labels} has")
        gt = [tables[base[0]]] + [t for t, _ in rungs]
        grid_labels = [labels[base[0]]] + [lab for _, lab in rungs]
        if len({cells_of(lab) for lab in grid_labels}) != len(grid_labels):
            raise ValidationError(f"--grid: the grids of {grid_labels} repeat")
        gv = dict(zip([r[0] for r in gt[-1][0]], settings_verdicts(gt, grid_labels)))
        settings = [join_verdicts(wv, gv.get(r[0], ("undetermined", "the row is missing on a finer "
                                                    "grid")))
                    for r, wv in zip(rows, settings)]
    # Convergence: change of the seed mean from 3/4 of the observation to all of it.
    conv_lines = []
    for ug, rowsT in conv.items():
        ts = sorted(rowsT)
        for grp in ("centre", "wall"):
            for m, scale, unit in (("time_fraction", 100, "%"), ("frequency_hz", 1, " Hz")):
                seq = ", ".join(f"{t:.2g} s: {rowsT[t][grp][m][1] * scale:.3g}" for t in ts)
                a3, a4 = rowsT[ts[-2]][grp][m][1], rowsT[ts[-1]][grp][m][1]
                chg = abs(a4 - a3) / abs(a4) if a4 else float("nan")
                conv_lines.append(f"| {ug:g} | {grp} | {m} | {seq} | {100 * chg:.1f}% |")

    walls = [r["wall_time_s"] for p in points for r in p["runs"]]
    steps = [r["steps"] for p in points for r in p["runs"]]
    mass = max(abs(r["mass"]["mass_in_kg"] - r["mass"]["mass_out_top_kg"]
                   - r["mass"]["mass_out_bottom_kg"] - r["mass"]["mass_in_domain_kg"])
               / r["mass"]["mass_in_kg"] for p in points for r in p["runs"])
    notes_path = os.path.join(ROOT, "tools", "validation_notes.md")
    notes = open(notes_path).read().strip() if os.path.exists(notes_path) else ""
    L = []
    L.append("# Validation against the seed paper\n")
    L.append("<!-- Generated by tools/validation.py doc from stored results; do not edit by hand. "
             "The discussion comes from tools/validation_notes.md. -->\n")
    rel_out = lambda o: os.path.relpath(o, ROOT) if o.startswith(ROOT + os.sep) else o  # noqa
    L.append(f"Generated from `{rel_out(out)}` "
             f"(ensemble {man.get('ensemble_id')}, run through the service: "
             f"{man.get('service')}, {man.get('workers')} worker(s) × {man.get('threads')} "
             f"thread(s) on a {man.get('nproc')}-core machine)"
             + (", with the same validation at other settings from "
                + ", ".join(f"`{rel_out(o)}`" for o, _, _ in settings_men) if settings_men else "")
             + ".\n")
    L.append("Rebuild the runs and this document:\n")
    cmds = []
    for o, m_o, pts_o in settings_men + [(out, man, points)]:
        extra = [x for x in m_o.get("overrides", []) if x not in READINGS.get(m_o.get("reading"), [])]
        wall = sum(r["wall_time_s"] for p in pts_o for r in p["runs"]) / max(1, m_o.get("workers") or 1)
        cmds.append(f"/usr/bin/python3 tools/validation.py run "
                    + "".join(f"--set {x} " for x in extra)
                    + f"--local-service {rel_out(o)}-service --out {rel_out(o)}"
                    + f"      # about {wall / 60:.0f} min on {m_o.get('workers')} workers")
    cmds.append("/usr/bin/python3 tools/validation.py doc " + " ".join(rel_out(o) for o in outs)
                + "".join(f" --grid {rel_out(os.path.abspath(g))}" for g in (a.grid or [])))
    L.append("```sh\n" + "\n".join(cmds) + "\n```\n")
    L.append("## What was run\n")
    L.append(f"- Case: `{man.get('case')}` at Ug = {', '.join(f'{u:g}' for u in man['ug'])} m/s "
             f"(`--sweep {UG_FIELD}`), {seeds} seeds each (run seeds derived from the case's "
             f"seed, `casespec/run_seed.h`).")
    L.append(f"- Reading of Table 1: **{man.get('reading')}**; overrides: "
             f"`{' '.join(man.get('overrides', [])) or '(none)'}`.")
    L.append(f"- Numerical setting of the table and the figures: **{labels[-1]}**"
             + (f", the finest of the settings run ({'; '.join(labels)}, coarse to fine); the "
                f"column 'converged?' compares them." if len(labels) > 1 else
                "; no other setting was run, so the column 'converged?' has nothing to compare."))
    if settings_men:
        costs = []
        for _, m_o, pts_o in settings_men + [(out, man, points)]:
            rr = [r for p in pts_o for r in p["runs"]]
            e_o = case_number(rr[0]["case"], "end_s")
            costs.append((cells_of(setting_label(rr[0])), -case_number(rr[0]["case"],
                                                                      "real_per_parcel"),
                          f"{setting_label(rr[0])}: {np.mean([r['wall_time_s'] for r in rr]) / e_o:.1f}"))
        L.append("- Cost of every setting, wall-clock seconds per simulated second of a run (mean "
                 "over its runs, one thread each, the other core running another run of the "
                 "same ensemble): " + "; ".join(c for _, _, c in sorted(costs)) + ".")
    L.append(f"- Simulated time {end_s:g} s per run; statistics from {avg_s:g} s on "
             f"({obs_s:.2f} s of probe signal at {r0['rate']:g} Hz, "
             f"{len(r0['t'])} samples per probe).")
    c0, w0, wn0 = groups(r0)
    hs = [r0["probes"][n][1] for n in c0]
    L.append(f"- {len(r0['probes'])} probes: the centre and the wall at {len(c0)} heights "
             f"({min(hs):g}-{max(hs):g} m), and {len(wn0)} lateral positions at y = "
             f"{r0['probes'][wn0[0]][1]:g} m, each a {window_desc(r0, c0[0])} window, "
             f"{averaging_desc(r0['instrument'].get(c0[0], {}))} (the probes table below).")
    L.append(f"- Cost: {np.mean(walls):.0f} s of wall time per run on one thread (range "
             f"{min(walls):.0f}-{max(walls):.0f} s), {np.mean(steps):.0f} steps per run; the "
             f"largest relative solids mass-balance error is {mass:.2e}.")
    L.append(f"- Each run's stored /clusters, its null model included, equals `riser analyze` on "
             f"its stored probe signal (largest relative difference {worst:.1e}), so the "
             f"convergence study below uses the same analysis as the solver.\n")
    L.append("Values are the mean over seeds with the half-width of the Student-t 95% confidence "
             "interval of the mean (n = number of seeds). Averages over probes are taken per run "
             "first. 'inside' means the mean lies in the paper's range; 'overlaps' that the CI "
             "reaches into it; 'below'/'above' that the whole CI lies outside.\n")
    L.append(NULL_MODEL_TEXT + "\n")
    L.append(SETTINGS_TEXT.format(grid=grid_note(labels, grid_labels)) + "\n")
    L.append("## Table\n")
    L.append("| quantity | seed paper (simulation) | experiments quoted | riser | null model "
             "| reads | physics or noise? | converged? |")
    L.append("|---|---|---|---|---|---|---|---|")
    for (q, pp, e, v, nm, vd, pn), (_, cs) in zip(rows, settings):
        L.append(f"| {q} | {pp} | {e} | {v} | {nm} | {vd} | {pn} | {cs} |")
    L.append("")
    L.append("## Physics or counting noise\n")
    L.append("What the null model says of each cluster statistic of the table, from these runs. "
             "Where the discussion at the end was written for other runs and differs, this "
             "section holds.\n")
    L.extend(null_sentences(rows, kinds))
    L.append("")
    L.append("## The probes as instruments\n")
    ugs_s = " / ".join(f"{p['ug']:g}" for p in points)
    L.append(f"What each probe measured: its window and averaging, the mean parcel count of a "
             f"sample, the effective number of independent parcels a sample rests on (mean^2 / "
             f"counting variance), the dispersion index (the parcel count's variance against its "
             f"Poisson counting floor; about 1 for independent parcels) and the share of the runs "
             f"in which the probe's statistics are noise-dominated. Per Ug ({ugs_s} m/s), the "
             f"mean over the seeds.\n")
    L.append("| probe | window | averaging | mean parcels per sample | effective parcels | "
             "dispersion index | noise-dominated runs |")
    L.append("|---|---|---|---|---|---|---|")
    for row in probe_table(points):
        L.append("| " + " | ".join(row) + " |")
    L.append("")
    L.append("## Convergence with observation time\n")
    L.append("The cluster statistics of the stored probe signals over the first T seconds after "
             "the averaging start (seed mean of the per-run average over the nine heights). The "
             "last column is the change from 3/4 of the signal to all of it.\n")
    L.append(f"![convergence]({rel}/convergence.png)\n")
    L.append("| Ug | probes | metric | mean at T | change, last quarter |")
    L.append("|---|---|---|---|---|")
    L.extend(conv_lines)
    L.append("")
    L.append("## Figures\n")
    captions = {
        "fig08_eps_profile.png": "Fig. 8: lateral profiles of the time-mean solids fraction",
        "fig10_vp_profile.png": "Fig. 10: lateral profiles of the time-mean axial particle velocity",
        "fig15_time_fraction.png": "Fig. 15: cluster time fraction against height",
        "fig16_frequency.png": "Fig. 16: cluster frequency against height",
        "fig17_eps_in_clusters.png": "Fig. 17: mean solids fraction inside clusters",
        "fig18_frequency_ug.png": "Fig. 18: cluster frequency against Ug",
        "fig21_frequency_width.png": "Fig. 21: cluster frequency across the width",
        "fig19_psd.png": "Fig. 19: power spectral density of eps_s",
        "fig20_wavelet.png": "Fig. 20: db4 multi-resolution analysis",
        "fig11_histograms.png": "Fig. 11: particle velocity histograms",
        "fig12_granular.png": "Fig. 12: granular temperature against eps_s",
        "fig13_collisions.png": "Fig. 13: collision frequency against eps_s",
    }
    for fname in figs:
        if fname in captions:
            L.append(f"**{captions[fname]}**\n\n![{fname}]({rel}/{fname})\n")
    if notes:
        L.append(notes + "\n")
    text = "\n".join(L)
    tmpdoc = doc + ".partial"
    with open(tmpdoc, "w") as f:
        f.write(text)
    os.replace(tmpdoc, doc)
    # The table as data, in OUT and, with what was run, beside the figures (small, so it can be
    # kept with the document as its provenance).
    table = [dict(zip(("quantity", "paper", "experiments", "riser", "null_model", "reads",
                       "physics_or_noise"), r), converged=st, converged_text=cs)
             for r, (st, cs) in zip(rows, settings)]
    for folder in (out, figdir):
        sa.write_json(os.path.join(folder, "table.json"), table)
    sa.write_json(os.path.join(figdir, "manifest.json"), portable_manifest(man, out))
    sa.write_json(os.path.join(out, "summary.json"), {
        "doc": doc, "figures": [os.path.join(figdir, f) for f in figs], "seeds": seeds,
        "ug": [p["ug"] for p in points], "analyze_mismatch": worst, "end_s": end_s,
        "observation_s": obs_s, "rows": len(rows),
        "noise_rows": {r[0]: r[6] for r, k in zip(rows, kinds) if k},
        "convergence": {f"{ug:g}": {f"{t:.6g}": {g: {m: c[1] for m, c in v.items()}
                                                  for g, v in row.items()}
                                     for t, row in rowsT.items()}
                        for ug, rowsT in conv.items()}})
    log(f"wrote {doc} and {len(figs)} figures in {figdir}")
    return 0


def g0_eq3(eps, eps_max=0.63):
    """Radial distribution function of Eq. (3), as solver/radial_distribution.h."""
    return 1.0 / (1.0 - (eps / eps_max) ** (1.0 / 3.0))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the validation ensemble through the service, store results")
    r.add_argument("--case", default=DEFAULT_CASE)
    r.add_argument("--ug", default="4.0,4.9,8.0", help="superficial gas velocities [m/s]")
    r.add_argument("--seeds", type=int, default=3)
    r.add_argument("--allow-few-seeds", action="store_true", help=argparse.SUPPRESS)
    r.add_argument("--reading", choices=sorted(READINGS), default="literal")
    r.add_argument("--set", action="append", help="extra override path=value (repeatable)")
    sa.add_service_arguments(r, "the ensemble")
    r.add_argument("--out", required=True)
    d = sub.add_parser("doc", help="figures, convergence and the table from OUT; writes the doc")
    d.add_argument("out", nargs="+",
                   help="stored validations, coarse to fine: the table and figures come from the "
                        "last; the others, the same validation at coarser settings, give the "
                        "convergence column")
    d.add_argument("--grid", action="append", metavar="DIR",
                   help="the same validation on a finer grid at the weight of one of the OUT "
                        "settings (repeatable): the grid ladder of the convergence column")
    d.add_argument("--doc", default=os.path.join(ROOT, "docs", "validation.md"))
    d.add_argument("--figures", default=None, help="default: docs/figures/validation beside --doc")
    d.add_argument("--bin-dir", default=os.path.join(ROOT, "build"))
    d.add_argument("--riser", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    try:
        return cmd_run(a) if a.cmd == "run" else cmd_doc(a)
    except (ValidationError, sa.LadderError) as e:
        print(f"validation.py {a.cmd}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
