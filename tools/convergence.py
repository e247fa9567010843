#!/usr/bin/python3
"""Convergence ladders of riser's statistics (docs/convergence.md).

A statistic agrees with the paper or an experiment only when it does not change as the numerics
are refined. This tool runs a case at ladders of refinement through the riser service, each rung an
ensemble over seeds, and per quantity says whether the ladder has converged, where, and at what
cost:

  convergence.py run [--ladders weight,grid,dt,window,slab] [--case CASE] [--seeds 3]
                     [--grid-weight W] [--set path=value]... [--local-service DIR [--workers N]
                     [--threads T]] [--bin-dir BUILD] [--max-wait S] --out OUT
  convergence.py analyze OUT          # OUT/convergence.json, OUT/convergence.md, OUT/figures/
  convergence.py ladders              # prints the built-in ladders as JSON

The ladders (every rung the base case, default cases/riser_demo.textproto, with overrides):
  weight  parcels.real_per_parcel = 100, 30, 10, 3, 1 (the case's parcels.inflow_counts =
          REAL_PARTICLES_PER_S keeps the real flux; a rung of weight w holds 100/w times the
          parcels of the 100 rung)
  grid    40 x 150, 60 x 225, 80 x 300, 120 x 450 cells at --grid-weight real particles per parcel
  dt      time.adaptive.dt_max_s = 4e-4, 2e-4, 1e-4
  window  the probes at the centre and the wall at 30, 50 and 70% of the height, each with four
          windows in the same runs: one cell, 3 x 1 cells, 5 x 3 cells and a 5 mm disc (one
          ensemble: the flow is the same, only the instrument changes)
  slab    the slab reading C of Table 1 (cases/riser_table1.textproto as written) at its own
          weight: one rung, whose statistics are computed as for every other rung
A ladder's rungs are ordered from the coarsest (cheapest) to the finest.

Each rung reports, with the Student-t 95% CI over its seeds: the solids hold-up, the lateral
eps_s profile over the upper two thirds (16 stations) and the annulus ratio (eps_s in the outer
10% of each side over that in the central 50%), the slip velocity in the core (parcel-weighted
u_g - v_p, central 50%, upper two thirds), the axial pressure profile (10 heights) and the pressure
drop, and per probe the cluster time fraction, frequency, duration and eps_s in clusters (each
with its noise-null value and the share of probe-runs the null model reproduces), the dominant
frequency and the wavelet cluster frequency (where significant), and the wall time per simulated
second.

The convergence criterion (per quantity, along a ladder): rungs r and f (the next finer) agree
when |Q_r - Q_f| <= sqrt(h_r^2 + h_f^2), h the CI half-widths (for a profile: the L2 norm of the
difference against the root sum of squares of the stations' h). A quantity is converged at the
coarsest rung from which every consecutive pair up to the finest agrees; "not converged" when
the finest pair differs; "undetermined" when a rung has fewer than two seeds. Agreement within
the CI is only as strong as the CI is narrow: the table gives the CI beside every value.

`run` stores under OUT/<ladder>/<rung>/ what speed_accuracy.py stores per rung (case.textproto,
validate.txt, runs.json, run-N.h5, metrics.json, ensemble.json, ensemble.h5) and
OUT/manifest.json; `analyze` reads only those.

Only the Python standard library, numpy, h5py and matplotlib (Debian packages) are used.
"""

import argparse
import datetime
import json
import math
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import speed_accuracy as sa  # noqa: E402  (LocalService, run_cmd, parse_json, write_json, ...)
import validation as va  # noqa: E402  (ci, case_number, PROBE_BLOCK, geometry_of)

ROOT = sa.ROOT
DEFAULT_CASE = os.path.join(ROOT, "cases", "riser_demo.textproto")
SLAB_CASE = os.path.join(ROOT, "cases", "riser_table1.textproto")
LADDER_NAMES = ("weight", "grid", "dt", "window", "slab")

PROFILE_STATIONS = 16   # lateral eps_s profile, at (k + 1/2) / 16 of the width
PRESSURE_STATIONS = 10  # axial pressure profile, at (k + 1/2) / 10 of the height
CLUSTER_STATS = ("time_fraction", "frequency_hz", "mean_duration_s", "mean_eps_s_in_cluster")
NULL_OF = {"time_fraction": "null_time_fraction", "frequency_hz": "null_frequency_hz",
           "mean_duration_s": "null_mean_duration_s"}
WINDOW_SITES = (("centre", 0.5, 0.3), ("centre", 0.5, 0.5), ("centre", 0.5, 0.7),
                ("wall", None, 0.3), ("wall", None, 0.5), ("wall", None, 0.7))


class ConvergenceError(Exception):
    pass


def log(msg):
    sys.stderr.write(f"convergence: {msg}\n")
    sys.stderr.flush()


# ------------------------------------------------------------------------------------ the ladders

def builtin_ladders(grid_weight):
    """{name: {axis, log_axis, case, fixed, rungs: [{name, set, x}]}}, rungs coarse to fine."""
    w = f"parcels.real_per_parcel={grid_weight:g}"
    return {
        "weight": {"axis": "real particles per parcel", "log_axis": True, "case": None,
                   "fixed": [],
                   "rungs": [{"name": f"rpp{v:g}", "set": [f"parcels.real_per_parcel={v:g}"],
                              "x": float(v)} for v in (100, 30, 10, 3, 1)]},
        "grid": {"axis": "cell width dx [mm]", "log_axis": False, "case": None, "fixed": [w],
                 "rungs": [{"name": f"{nx}x{ny}", "set": [f"grid.nx={nx}", f"grid.ny={ny}"],
                            "x": 80.0 / nx} for nx, ny in ((40, 150), (60, 225), (80, 300),
                                                           (120, 450))]},
        "dt": {"axis": "largest step dt_max [s]", "log_axis": True, "case": None, "fixed": [],
               "rungs": [{"name": f"dt{v:g}", "set": [f"time.adaptive.dt_max_s={v:g}"], "x": v}
                         for v in (4e-4, 2e-4, 1e-4)]},
        "window": {"axis": "probe window", "log_axis": False, "case": None, "fixed": [],
                   "shared": True,
                   "rungs": [{"name": n, "set": [], "x": float(k)} for k, n in
                             enumerate(("disc5mm", "5x3", "3x1", "cell"))]},
        "slab": {"axis": "reading", "log_axis": False, "case": SLAB_CASE, "fixed": [],
                 "rungs": [{"name": "slab-C", "set": [], "x": 0.0}]},
    }


def window_fields(name, dx, dy):
    """The probe-window fields of a window rung on cells dx x dy [m] (empty: the cell)."""
    return {"cell": "", "3x1": f" width_m: {3 * dx:.9g} height_m: {dy:.9g}",
            "5x3": f" width_m: {5 * dx:.9g} height_m: {3 * dy:.9g}",
            "disc5mm": " radius_m: 0.0025"}[name]


def window_case_text(text, overrides, names):
    """The case with its probes replaced by the window ladder's: every site of WINDOW_SITES with
    every window of `names`, named <site>_<window>. Wall windows are flush with the wall."""
    width, height, nx, ny = va.geometry_of(text, overrides, with_ny=True)
    dx, dy = width / nx, height / ny
    lines = []
    for site, xf, yf in WINDOW_SITES:
        for n in names:
            f = window_fields(n, dx, dy)
            half = {"cell": 0.5 * dx, "3x1": 1.5 * dx, "5x3": 2.5 * dx, "disc5mm": 0.0025}[n]
            x = 0.5 * width if xf is not None else half
            lines.append(f'probes {{ name: "{site}_y{int(round(yf * 100)):02d}_{n}" '
                         f'x_m: {x:.9g} y_m: {yf * height:.9g}{f} }}')
    body = va.PROBE_BLOCK.sub("", text).rstrip("\n")
    return body + "\n# Probes of the window ladder (tools/convergence.py)\n" + "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------ run

def rung_dirs(out, lad):
    return os.path.join(out, lad)


def prepare(a, bins, ladders, out):
    """Writes and validates every rung's case; returns [(ladder, rung, case_path, overrides)]
    with one entry per ensemble to submit (the window ladder: one for all its rungs)."""
    jobs = []
    for lname in ladders:
        lad = ladders[lname]
        src = lad["case"] or os.path.abspath(a.case)
        if not os.path.isfile(src):
            raise ConvergenceError(f"--case {src}: no such file")
        with open(src) as f:
            text = f.read()
        common = list(a.set or []) + list(lad["fixed"])
        if lad.get("shared"):
            # The window ladder places its own probes: overrides of the case's probes would land
            # on them by index.
            common = [o for o in common if not o.strip().startswith("probes[")]
        entries = ([{"name": "all", "set": []}] if lad.get("shared") else lad["rungs"])
        for r in entries:
            rdir = os.path.join(out, lname, r["name"])
            os.makedirs(rdir, exist_ok=True)
            for old in os.listdir(rdir):
                os.remove(os.path.join(rdir, old))
            overrides = common + r["set"]
            case_text = (window_case_text(text, overrides, [x["name"] for x in lad["rungs"]])
                         if lad.get("shared") else text)
            case = os.path.join(rdir, "case.textproto")
            with open(case, "w") as f:
                f.write(case_text)
            args = [bins["riser"], "validate", case] + sa.set_args(overrides)
            txt = sa.run_cmd(args, f"{lname} rung {r['name']}: the case with its overrides is "
                                   f"not valid")
            with open(os.path.join(rdir, "validate.txt"), "w") as f:
                f.write(f"$ {sa.fmt_cmd(args)}\n{txt}")
            jobs.append((lname, r["name"], case, overrides))
    return jobs


def store_ensemble(bins, env, ens, rdir, what):
    q = lambda *x: [bins["riser"]] + list(x)  # noqa: E731
    sa.run_cmd(q("download", ens, "-o", os.path.join(rdir, "ensemble.h5")),
               f"{what}: downloading the ensemble average", env=env)
    runs = sa.parse_json(sa.run_cmd(q("runs", "--ensemble", ens, "--json"), f"{what}: runs",
                                    env=env), f"{what}: riser runs")
    sa.write_json(os.path.join(rdir, "runs.json"), runs)
    for run in runs.get("runs", []):
        sa.run_cmd(q("download", run["run_id"], "-o", os.path.join(rdir, f"{run['run_id']}.h5")),
                   f"{what}: downloading {run['run_id']}", env=env)
    for name in ("metrics", "ensemble"):
        sa.write_json(os.path.join(rdir, f"{name}.json"),
                      sa.parse_json(sa.run_cmd(q(name, ens, "--json"), f"{what}: riser {name}",
                                               env=env), f"{what}: riser {name}"))


def cmd_run(a):
    names = [n.strip() for n in a.ladders.split(",") if n.strip()]
    for n in names:
        if n not in LADDER_NAMES:
            raise ConvergenceError(f"--ladders: unknown ladder '{n}' (known: "
                                   f"{', '.join(LADDER_NAMES)})")
    if a.seeds < 2 and not a.allow_one_seed:
        raise ConvergenceError(f"--seeds {a.seeds}: a confidence interval needs at least 2 seeds "
                               f"(3 or more for the ladders of docs/convergence.md)")
    if not (a.grid_weight > 0):
        raise ConvergenceError(f"--grid-weight {a.grid_weight}: must be > 0 (real particles per "
                               f"parcel of the grid ladder)")
    all_ladders = builtin_ladders(a.grid_weight)
    ladders = {n: all_ladders[n] for n in names}
    if a.rungs:
        keep = {x.strip() for x in a.rungs.split(",") if x.strip()}
        for n, lad in ladders.items():
            lad["rungs"] = [r for r in lad["rungs"] if r["name"] in keep]
            if not lad["rungs"]:
                raise ConvergenceError(f"--rungs {a.rungs}: no rung of ladder {n} is named there")
        unknown = keep - {r["name"] for lad in ladders.values() for r in lad["rungs"]}
        if unknown:
            raise ConvergenceError(f"--rungs: {', '.join(sorted(unknown))} is no rung of "
                                   f"{', '.join(names)}")
    bins = sa.resolve_bins(a)
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    jobs = prepare(a, bins, ladders, out)
    log(f"{len(jobs)} ensembles valid: {', '.join(f'{l}/{r}' for l, r, _, _ in jobs)}")
    now = lambda: datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")  # noqa
    manifest = {"tool": "tools/convergence.py", "started_utc": now(), "seeds": a.seeds,
                "case": os.path.relpath(os.path.abspath(a.case), ROOT), "set": a.set or [],
                "grid_weight": a.grid_weight, "ladders": ladders, "nproc": os.cpu_count(),
                "service": "local" if a.local_service else "RISER_SERVER",
                "workers": a.workers if a.local_service else None,
                "threads": a.threads if a.local_service else None,
                "command": sa.fmt_cmd([sys.argv[0]] + sys.argv[1:]), "ensembles": {}}
    sa.write_json(os.path.join(out, "manifest.json"), manifest)
    service, env, ok, submitted = None, None, False, []
    try:
        service, env, manifest["server"] = sa.connect(a, bins)
        for lname, rname, case, overrides in jobs:  # all up front: no idle workers between rungs
            args = ([bins["riser"], "submit", case, "--seeds", str(a.seeds), "--label",
                     f"cv-{lname}-{rname}"] + sa.set_args(overrides) + ["--json"])
            resp = sa.parse_json(sa.run_cmd(args, f"{lname}/{rname}: submitting", env=env),
                                 f"{lname}/{rname}: riser submit")
            submitted.append(resp["ensemble_id"])
            manifest["ensembles"][f"{lname}/{rname}"] = {
                "ensemble_id": resp["ensemble_id"], "run_ids": resp["run_ids"],
                "submit": sa.fmt_cmd(args), "state": "submitted"}
        sa.write_json(os.path.join(out, "manifest.json"), manifest)
        for lname, rname, _, _ in jobs:
            info = manifest["ensembles"][f"{lname}/{rname}"]
            ens, rdir = info["ensemble_id"], os.path.join(out, lname, rname)
            watch = [bins["riser"], "watch", ens, "--interval-ms", "2000"]
            if a.max_wait > 0:
                watch += ["--max-wait", str(a.max_wait)]
            t0 = time.time()
            try:
                sa.run_cmd(watch, f"{lname}/{rname}: waiting for {ens}", env=env,
                           stdout_path=os.path.join(rdir, "watch.log"))
            except sa.LadderError as e:
                raise ConvergenceError(f"{e}\n{sa.failed_runs(bins, ens, env)}")
            if service:
                service.check_alive(f"{lname}/{rname}")
            store_ensemble(bins, env, ens, rdir, f"{lname}/{rname}")
            info["state"] = "done"
            log(f"{lname}/{rname}: {ens} done after {time.time() - t0:.0f} s of waiting")
            sa.write_json(os.path.join(out, "manifest.json"), manifest)
        ok = True
    except sa.LadderError as e:
        raise ConvergenceError(str(e))
    finally:
        if not ok and not a.local_service and env is not None:
            for ens in submitted:  # a shared server: give the queue back
                subprocess.run([bins["riser"], "cancel", ens], env=env, capture_output=True)
        if service:
            service.stop()
        manifest["finished_utc"] = now()
        manifest["complete"] = ok
        sa.write_json(os.path.join(out, "manifest.json"), manifest)
    log(f"stored in {out}; next: {sys.argv[0]} analyze {a.out}")
    return 0


# ---------------------------------------------------------------------------- rung quantities

def _interp_profile(coords, values, stations):
    import numpy as np
    return np.interp(stations, coords, values)


def field_quantities(x, y, width, height, eps, vp_y, ug_y, parcels, p_axial):
    """The field quantities of one run from its time-mean fields (rows = y, columns = x, cell
    centres x, y): holdup, profile (PROFILE_STATIONS), annulus_ratio, slip_core [m/s],
    pressure_profile (PRESSURE_STATIONS, Pa relative to the outlet) and pressure_drop [Pa]."""
    import numpy as np
    x, y = np.asarray(x, float), np.asarray(y, float)
    eps = np.asarray(eps, float)
    upper = y >= height / 3.0
    prof = eps[upper].mean(axis=0)
    xs = (np.arange(PROFILE_STATIONS) + 0.5) / PROFILE_STATIONS * width
    q = {"holdup": float(eps.mean()), "profile": _interp_profile(x, prof, xs).tolist()}
    wall = (x < 0.1 * width) | (x > 0.9 * width)
    core = np.abs(x - 0.5 * width) <= 0.25 * width
    core_eps = float(prof[core].mean())
    q["annulus_ratio"] = float(prof[wall].mean()) / core_eps if core_eps > 0 else float("nan")
    w = np.asarray(parcels, float)[upper][:, core]
    slip = (np.asarray(ug_y, float) - np.asarray(vp_y, float))[upper][:, core]
    slip = np.where(w > 0, slip, 0.0)  # a cell no parcel visited has no particle velocity
    q["slip_core"] = float((w * slip).sum() / w.sum()) if w.sum() > 0 else float("nan")
    ys = (np.arange(PRESSURE_STATIONS) + 0.5) / PRESSURE_STATIONS * height
    p = np.asarray(p_axial, float)
    q["pressure_profile"] = _interp_profile(y, p, ys).tolist()
    q["pressure_drop"] = float(p[0] - p[-1])
    return q


def run_quantities(path):
    """{fields: field_quantities, probes: {name: {stat: value, null_<stat>: value,
    noise_dominated: 0/1, dominant_hz, wavelet_hz}}, wall_per_sim_s} of a result file."""
    import h5py
    with h5py.File(path, "r") as f:
        case = va.attr_str(f.attrs["case_textproto"])
        width = va.case_number(va.PROBE_BLOCK.sub("", case), "width_m")
        height = va.case_number(va.PROBE_BLOCK.sub("", case), "height_m")
        m = f["mean"]
        q = {"fields": field_quantities(f["grid/x"][:], f["grid/y"][:], width, height,
                                        m["eps_s"][:], m["vp_y"][:], m["ug_y"][:],
                                        m["parcels"][:], m["p_axial"][:])}
        end_s = va.case_number(case, "end_s")
        q["wall_per_sim_s"] = float(f.attrs["wall_time_s"]) / end_s if end_s > 0 else float("nan")
        q["probes"] = {}
        for name in f["clusters"]:
            c = f["clusters"][name].attrs
            d = {k: float(c[k]) for k in CLUSTER_STATS if k in c}
            if int(c.get("count", 0)) == 0:
                d["mean_eps_s_in_cluster"] = float("nan")  # undefined without a cluster
            for k, nk in NULL_OF.items():
                if nk in c:
                    d["null_" + k] = float(c[nk])
            if "noise_dominated" in c:
                d["noise_dominated"] = int(c["noise_dominated"])
            s = f["spectra"][name].attrs if name in f["spectra"] else {}
            d["dominant_hz"] = float(s["dominant_hz"]) if "dominant_hz" in s else float("nan")
            wv = f["wavelet"][name].attrs if name in f["wavelet"] else {}
            has = (bool(int(wv["has_cluster_band"])) if "has_cluster_band" in wv
                   else int(wv.get("cluster_level", 0)) > 0)
            d["wavelet_hz"] = (float(wv["cluster_frequency_hz"])
                               if has and "cluster_frequency_hz" in wv else float("nan"))
            q["probes"][name] = d
    return q


def ci_of(vals):
    n, mean, half, sd = va.ci(vals)
    return {"n": n, "mean": mean, "half": half, "sd": sd}


def vector_ci(rows):
    """Per-station CIs of equal-length vectors."""
    return [ci_of([r[k] for r in rows]) for k in range(len(rows[0]))] if rows else []


def rung_summary(runs, probe_filter=None):
    """The CIs over seeds of every quantity of a rung from its runs' run_quantities; probes
    renamed by probe_filter(name) -> new name or None (the window ladder's per-window view)."""
    s = {"seeds": len(runs), "fields": {}, "probes": {}}
    if not runs:
        return s
    for k in runs[0]["fields"]:
        vals = [r["fields"][k] for r in runs]
        s["fields"][k] = vector_ci(vals) if isinstance(vals[0], list) else ci_of(vals)
    s["wall_per_sim_s"] = ci_of([r["wall_per_sim_s"] for r in runs])
    for name in runs[0]["probes"]:
        new = probe_filter(name) if probe_filter else name
        if new is None:
            continue
        per = [r["probes"][name] for r in runs if name in r["probes"]]
        d = {}
        for k in CLUSTER_STATS + ("dominant_hz", "wavelet_hz"):
            d[k] = ci_of([p.get(k, float("nan")) for p in per])
        for k in NULL_OF:
            d["null_" + k] = ci_of([p.get("null_" + k, float("nan")) for p in per])
        flags = [p["noise_dominated"] for p in per if "noise_dominated" in p]
        d["noise_share"] = (sum(flags) / len(flags)) if flags else float("nan")
        s["probes"][new] = d
    return s


# ------------------------------------------------------------------------ convergence criterion

def pair_agrees(c, f):
    """(agrees, difference, allowed) of two rungs' CIs ({mean, half}) or per-station CI lists: the
    difference within the combined half-width sqrt(h_c^2 + h_f^2) (a profile: L2 norms).
    agrees is None when a half-width or a mean is not finite (fewer than two seeds)."""
    if isinstance(c, list):
        if len(c) != len(f) or not c:
            return None, float("nan"), float("nan")
        d2 = sum((a["mean"] - b["mean"]) ** 2 for a, b in zip(c, f))
        h2 = sum(a["half"] ** 2 + b["half"] ** 2 for a, b in zip(c, f))
        diff, allowed = math.sqrt(d2), math.sqrt(h2)
    else:
        diff = abs(c["mean"] - f["mean"])
        allowed = math.sqrt(c["half"] ** 2 + f["half"] ** 2)
    if not (math.isfinite(diff) and math.isfinite(allowed)):
        return None, diff, allowed
    return diff <= allowed, diff, allowed


def converged_at(cis, names):
    """The verdict of a quantity along a ladder from its rungs' CIs (coarse to fine):
    {status: converged|not converged|undetermined, rung, pairs: [(coarse, fine, agrees, diff,
    allowed)]}. converged: the coarsest rung from which every consecutive pair to the finest
    agrees. A ladder of one rung is undetermined."""
    pairs = []
    for i in range(len(cis) - 1):
        ok, d, h = pair_agrees(cis[i], cis[i + 1])
        pairs.append({"coarse": names[i], "fine": names[i + 1], "agrees": ok, "diff": d,
                      "allowed": h})
    if not pairs:
        return {"status": "undetermined", "rung": None, "pairs": pairs,
                "why": "one rung: nothing to compare"}
    if any(p["agrees"] is None for p in pairs):
        return {"status": "undetermined", "rung": None, "pairs": pairs,
                "why": "a rung without a finite CI (fewer than 2 seeds, or the quantity undefined)"}
    if not pairs[-1]["agrees"]:
        return {"status": "not converged", "rung": names[-1], "pairs": pairs,
                "why": f"the finest pair ({names[-2]} -> {names[-1]}) differs by "
                       f"{pairs[-1]['diff']:.3g}, more than its CI {pairs[-1]['allowed']:.3g}; "
                       f"the finest rung is named"}
    k = len(pairs)
    while k > 0 and pairs[k - 1]["agrees"]:
        k -= 1
    return {"status": "converged", "rung": names[k], "pairs": pairs,
            "why": f"every change from {names[k]} to {names[-1]} is within its CI"}


# ------------------------------------------------------------------------------------- analyze

def window_filter(window):
    suffix = "_" + window

    def f(name):
        return name[: -len(suffix)] if name.endswith(suffix) else None
    return f


def load_ladder_results(out, lname, lad):
    """[(rung name, x, summary)] of a stored ladder, coarse to fine."""
    res = []
    if lad.get("shared"):
        rdir = os.path.join(out, lname, "all")
        runs = load_runs(rdir)
        for r in lad["rungs"]:
            res.append((r["name"], r["x"], rung_summary(runs, window_filter(r["name"]))))
        return res
    for r in lad["rungs"]:
        res.append((r["name"], r["x"], rung_summary(load_runs(os.path.join(out, lname,
                                                                           r["name"])))))
    return res


def load_runs(rdir):
    path = os.path.join(rdir, "runs.json")
    if not os.path.exists(path):
        raise ConvergenceError(f"{rdir}: no runs.json (the rung was not run to the end)")
    with open(path) as f:
        runs = json.load(f).get("runs", [])
    out = []
    for run in runs:
        if run.get("state") != "SUCCEEDED":
            raise ConvergenceError(f"{rdir}: {run['run_id']} is {run.get('state')}: "
                                   f"{run.get('error', '')}")
        out.append(run_quantities(os.path.join(rdir, f"{run['run_id']}.h5")))
    return out


SCALAR_FIELDS = ("holdup", "annulus_ratio", "slip_core", "pressure_drop")
VECTOR_FIELDS = ("profile", "pressure_profile")


WEAK_RELATIVE_CI = 0.5  # a converged verdict whose rung's CI exceeds half its value is "weak"


def qualify(verdict, ci_at_rung, noise_share=None):
    """Adds to a verdict whether its rung's CI is too wide to mean much (weak: half-width above
    WEAK_RELATIVE_CI of |mean|) and, for a cluster statistic, whether the noise null reproduces it
    there (noise: more than half of the probe-runs noise-dominated)."""
    c = ci_at_rung
    verdict["weak"] = bool(c and isinstance(c, dict) and math.isfinite(c.get("half", math.nan))
                           and c["half"] > WEAK_RELATIVE_CI * abs(c["mean"]))
    if noise_share is not None:
        verdict["noise"] = bool(math.isfinite(noise_share) and noise_share > 0.5)
    return verdict


def ladder_verdicts(results, fields=True):
    """{quantity key: verdict} for the fields (unless fields=False: the window ladder, whose rungs
    share their runs) and every probe statistic of a ladder."""
    names = [n for n, _, _ in results]
    index = {n: i for i, n in enumerate(names)}
    v = {}
    for k in (SCALAR_FIELDS + VECTOR_FIELDS) if fields else ():
        cis = [s["fields"][k] for _, _, s in results]
        ver = converged_at(cis, names)
        v[f"fields/{k}"] = qualify(ver, cis[index[ver["rung"]]] if ver["rung"] else None)
    probes = sorted(set.intersection(*[set(s["probes"]) for _, _, s in results])) if results else []
    for p in probes:
        for k in CLUSTER_STATS + ("dominant_hz", "wavelet_hz"):
            cis = [s["probes"][p][k] for _, _, s in results]
            ver = converged_at(cis, names)
            at = index[ver["rung"]] if ver["rung"] else None
            v[f"probes/{p}/{k}"] = qualify(ver, cis[at] if at is not None else None,
                                           results[at][2]["probes"][p]["noise_share"]
                                           if at is not None else None)
    return v


def fmt_ci(c, spec=".3g"):
    if not c or c["n"] == 0 or not math.isfinite(c["mean"]):
        return "n/a"
    return f"{c['mean']:{spec}}" + (f" ± {c['half']:{spec}}" if math.isfinite(c["half"]) else "")


def write_markdown(path, man, table, pts=()):
    lines = ["# Convergence ladders", "",
             f"Seeds per rung: {man['seeds']}; base case {man['case']}; overrides "
             f"{' '.join(man.get('set') or []) or '(none)'}; {man.get('workers')} worker(s) x "
             f"{man.get('threads')} thread(s) on {man.get('nproc')} cores.", "",
             "Criterion: consecutive rungs agree when their difference is within "
             "sqrt(h_c^2 + h_f^2) (95% CI half-widths); converged at the coarsest rung from which "
             "every change to the finest agrees.", ""]
    for lname, lad in table.items():
        res, ver = lad["results"], lad["verdicts"]
        lines += [f"## {lname} ({lad['axis']})", "",
                  "| rung | seeds | wall s per simulated s | hold-up | annulus ratio | "
                  "slip, core [m/s] | pressure drop [Pa] |", "|---|---|---|---|---|---|---|"]
        for n, _, s in res:
            f = s["fields"]
            lines.append(f"| {n} | {s['seeds']} | {fmt_ci(s.get('wall_per_sim_s'))} | "
                         f"{fmt_ci(f.get('holdup'))} | {fmt_ci(f.get('annulus_ratio'))} | "
                         f"{fmt_ci(f.get('slip_core'))} | {fmt_ci(f.get('pressure_drop'))} |")
        lines += ["", "| quantity | verdict | rung | CI | null model | why |",
                  "|---|---|---|---|---|---|"]
        for k, v in ver.items():
            ci_note = "wide (weak)" if v.get("weak") else "–"
            null = ("reproduces it (noise-dominated)" if v.get("noise") else
                    "does not reproduce it" if "noise" in v else "–")
            lines.append(f"| {k} | {v['status']} | {v['rung'] or '–'} | {ci_note} | {null} | "
                         f"{v['why']} |")
        probes = sorted({p for _, _, s in res for p in s["probes"]})
        if probes:
            lines += ["", "| probe | rung | time fraction (null) | frequency [Hz] (null) | "
                          "duration [s] | eps_s in clusters | null reproduces |",
                      "|---|---|---|---|---|---|---|"]
            for p in probes:
                for n, _, s in res:
                    d = s["probes"].get(p)
                    if not d:
                        continue
                    share = d["noise_share"]
                    lines.append(
                        f"| {p} | {n} | {fmt_ci(d['time_fraction'])} "
                        f"({fmt_ci(d['null_time_fraction'])}) | {fmt_ci(d['frequency_hz'])} "
                        f"({fmt_ci(d['null_frequency_hz'])}) | {fmt_ci(d['mean_duration_s'])} | "
                        f"{fmt_ci(d['mean_eps_s_in_cluster'])} | "
                        f"{'n/a' if not math.isfinite(share) else f'{100 * share:.0f}%'} |")
        lines.append("")
    if pts:
        lines += ["## Cost against accuracy", "",
                  "The lateral profile of every rung against its ladder's finest rung (named with "
                  "the profile's verdict: a reference that has not converged is the finest run, "
                  "not the answer): relative L2 distance, beside the reference's own 95% CI (the "
                  "noise floor).", "",
                  "| ladder | rung | wall s per simulated s | distance | reference | its CI |",
                  "|---|---|---|---|---|---|"]
        for lname, n, cost, err, floor, ref in pts:
            lines.append(f"| {lname} | {n} | {cost:.3g} | {err:.3g} | {ref} | {floor:.3g} |")
        lines.append("")
    with open(path, "w") as f:
        f.write("\n".join(lines))


def draw(figdir, table):
    """Per ladder: the scalar fields and each probe's time fraction and frequency against the
    ladder's axis, CI bars, the null model's value dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(figdir, exist_ok=True)
    written = []
    for lname, lad in table.items():
        res = lad["results"]
        if len(res) < 2:
            continue
        xs = [x for _, x, _ in res]
        labels = [n for n, _, _ in res]
        panels = ([] if lad["shared"] else
                  [(k, [s["fields"][k] for _, _, s in res], None) for k in SCALAR_FIELDS])
        probes = sorted(set.intersection(*[set(s["probes"]) for _, _, s in res]))
        for p in probes:
            for k in ("time_fraction", "frequency_hz"):
                panels.append((f"{p} {k}", [s["probes"][p][k] for _, _, s in res],
                               [s["probes"][p]["null_" + k] for _, _, s in res]))
        cols = 4
        rows = (len(panels) + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
        for ax, (title, cis, nulls) in zip(axes.flat, panels):
            ms = [c["mean"] for c in cis]
            hs = [c["half"] if math.isfinite(c["half"]) else 0.0 for c in cis]
            ax.errorbar(xs, ms, yerr=hs, marker="o", capsize=3, label="riser (95% CI)")
            if nulls:
                ax.plot(xs, [c["mean"] for c in nulls], "k--", lw=1, label="noise null")
            if lad["log_axis"]:
                ax.set_xscale("log")
            if lname in ("window", "slab"):
                ax.set_xticks(xs)
                ax.set_xticklabels(labels)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel(lad["axis"], fontsize=8)
        for ax in list(axes.flat)[len(panels):]:
            ax.axis("off")
        axes.flat[0].legend(fontsize=7)
        fig.tight_layout()
        path = os.path.join(figdir, f"{lname}.png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def profile_error(c, ref):
    """Relative L2 distance of a rung's mean lateral profile from the reference rung's, and the
    reference's own relative CI (the root sum of squares of its stations' half-widths): the noise
    floor below which the distance means nothing."""
    d = math.sqrt(sum((a["mean"] - b["mean"]) ** 2 for a, b in zip(c, ref)))
    norm = math.sqrt(sum(b["mean"] ** 2 for b in ref))
    floor = math.sqrt(sum(b["half"] ** 2 for b in ref if math.isfinite(b["half"])))
    return (d / norm, floor / norm) if norm > 0 else (float("nan"), float("nan"))


def speed_accuracy_points(table):
    """[(ladder, rung, cost, error, floor, reference)]: every rung of the ladders that change the
    numerics (not the window or slab ones) against its ladder's finest rung; the reference is
    named with the profile's verdict ("rpp1, converged" or "rpp1, not converged")."""
    pts = []
    for lname, t in table.items():
        if t["shared"] or len(t["results"]) < 2:
            continue
        ver = t["verdicts"].get("fields/profile", {})
        ref_name, _, ref_summary = t["results"][-1]
        ref = ref_summary["fields"]["profile"]
        label = f"{ref_name}, {ver.get('status', 'undetermined')}"
        for n, _, s in t["results"]:
            err, floor = profile_error(s["fields"]["profile"], ref)
            pts.append((lname, n, s["wall_per_sim_s"]["mean"], err, floor, label))
    return pts


def draw_speed_accuracy(path, pts):
    """Cost per simulated second against the profile's distance from its ladder's reference."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if not pts:
        return None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for lname in sorted({p[0] for p in pts}):
        # The reference itself (distance 0) has no place on a log axis: it names the line.
        mine = [p for p in pts if p[0] == lname and p[3] > 0]
        if not mine:
            continue
        line = ax.plot([p[2] for p in mine], [p[3] for p in mine], "o-",
                       label=f"{lname} (reference {mine[0][5]})")
        for p in mine:
            ax.annotate(p[1], (p[2], p[3]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.axhline(mine[0][4], color=line[0].get_color(), ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall-clock s per simulated s")
    ax.set_ylabel("lateral eps_s profile: relative L2 distance from the reference")
    ax.set_title("cost against accuracy (dotted: the reference's own 95% CI)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def to_json(o):
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: to_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [to_json(v) for v in o]
    return o


def cmd_analyze(a):
    out = os.path.abspath(a.out)
    try:
        with open(os.path.join(out, "manifest.json")) as f:
            man = json.load(f)
    except OSError as e:
        raise ConvergenceError(f"{out}: no manifest.json ({e.strerror}); run `convergence.py run`")
    if not man.get("complete"):
        raise ConvergenceError(f"{out}: the run is not complete (manifest.json complete = false)")
    table = {}
    for lname, lad in man["ladders"].items():
        res = load_ladder_results(out, lname, lad)
        table[lname] = {"axis": lad["axis"], "log_axis": lad["log_axis"], "results": res,
                        "shared": bool(lad.get("shared")),
                        "verdicts": ladder_verdicts(res, fields=not lad.get("shared"))}
    sa.write_json(os.path.join(out, "convergence.json"), to_json(
        {ln: {"axis": t["axis"], "rungs": [{"name": n, "x": x, "summary": s}
                                           for n, x, s in t["results"]],
              "verdicts": t["verdicts"]} for ln, t in table.items()}))
    pts = speed_accuracy_points(table)
    write_markdown(os.path.join(out, "convergence.md"), man, table, pts)
    figs = draw(os.path.join(out, "figures"), table)
    sa_fig = draw_speed_accuracy(os.path.join(out, "figures", "speed_accuracy.png"), pts)
    if sa_fig:
        figs.append(sa_fig)
    for ln, t in table.items():
        conv = sum(v["status"] == "converged" for v in t["verdicts"].values())
        log(f"{ln}: {conv} of {len(t['verdicts'])} quantities converged")
    log(f"wrote {os.path.join(out, 'convergence.md')}, convergence.json and {len(figs)} figure(s)")
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the ladders through the service")
    r.add_argument("--ladders", default="weight,grid,dt,window,slab")
    r.add_argument("--case", default=DEFAULT_CASE, help="base case (default riser_demo)")
    r.add_argument("--seeds", type=int, default=3)
    r.add_argument("--allow-one-seed", action="store_true", help=argparse.SUPPRESS)
    r.add_argument("--rungs", help="only these rungs of the chosen ladders (comma-separated names, "
                                   "e.g. rpp100,rpp30 for a quick look)")
    r.add_argument("--grid-weight", type=float, default=10.0,
                   help="real particles per parcel of the grid ladder (default 10)")
    r.add_argument("--set", action="append", metavar="PATH=VALUE",
                   help="an override for every rung (e.g. time.end_s=12)")
    r.add_argument("--out", required=True)
    sa.add_service_arguments(r, "a rung")
    an = sub.add_parser("analyze", help="verdicts, tables and figures from stored results")
    an.add_argument("out")
    sub.add_parser("ladders", help="print the built-in ladders as JSON")
    a = p.parse_args(argv)
    try:
        if a.cmd == "run":
            return cmd_run(a)
        if a.cmd == "analyze":
            return cmd_analyze(a)
        print(json.dumps(builtin_ladders(10.0), indent=1))
        return 0
    except (ConvergenceError, sa.LadderError, va.ValidationError) as e:
        log(f"error: {e}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
