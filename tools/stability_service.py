#!/usr/bin/python3
"""Stability charts from runs made through the riser service (docs/stability.md).

  stability_service.py run [--local-service DIR [--workers N] [--threads T]] [--bin-dir BUILD]
                           [--short] [--max-wait S] --out OUT
  stability_service.py plot OUT FIGDIR

`run` submits each sweep of the three time integrations that can fail (the drag step of Eq. 12,
the DSMC collision step, the explicit gas predictor) as one ensemble (`riser submit CASE --sweep
path=v1,v2,... --set ... --json`), with `models.unguarded_stability_study=true` so that the
validator and the solver's guards let the run go past its limit; the divergence checks then stop a
run that goes numerically wrong (FAILED, non-retryable, the reason in `riser runs --ensemble ens-N
--json`). One guarded sweep submits the same out-of-bounds settings without the switch, point by
point, and records that `riser submit` refuses them (exit 2, INVALID_ARGUMENT, naming the rule).
It waits with `riser watch`, downloads each succeeded run (`riser download run-N -o F`) and stores
under OUT/<sweep>/: runs.json, run-N.h5, validate.txt; OUT/guarded.json; OUT/manifest.json.
`plot` reads only these and writes FIGDIR/service_<sweep>.csv and FIGDIR/service_{drag,dsmc,gas}.png.

A running server is used when --local-service is not given (RISER_SERVER, RISER_TOKEN_FILE or
RISER_TOKEN, read by the `riser` CLI). The local service, the command runner and the JSON helpers
are those of tools/speed_accuracy.py (imported). Python standard library, numpy, h5py, matplotlib.
"""

import argparse
import csv
import datetime
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import speed_accuracy as sa  # noqa: E402

ROOT = sa.ROOT
CASES = os.path.join(ROOT, "cases")
STUDY = "models.unguarded_stability_study=true"


class StabilityError(Exception):
    """A failure the user can act on."""


def log(msg):
    print(f"{datetime.datetime.now().strftime('%H:%M:%S')} stability_service: {msg}", file=sys.stderr,
          flush=True)


# ------------------------------------------------------------------------------------- sweeps
#
# Drag (cases/single_parcel: the Table 1 particle, d = 0.1 mm, rho_s = 1700 kg/m3, settling from
# rest in still air). tau_p = rho_s d^2 / (18 mu) = 1700 x 1e-8 / (18 x 1.5e-5) = 0.062963 s.
# Linearised about the terminal slip w_t = 0.41812 m/s, explicit Euler multiplies the slip error by
# 1 - dt f'(w_t) / m per step, so it diverges beyond dt = 2 m / f'(w_t) = 1.1351 tau_p (docs/
# stability.md; `riser validate` prints the limit, 0.0714689 s); between 1.1351 and ~1.26 tau_p a
# run from rest can settle into a bounded two-step cycle instead. The exponential step solves the
# linearised drag exactly: its fixed point is w_t at any dt, so the settled error is ~0 (rounding
# and the 6 digits of w_t printed by `riser validate`: ~1e-6). The column is 100 m (the parcel
# starts at 50 m and settles 40 s x 0.418 m/s = 17 m), so a stable run never leaves it; a diverging
# run is stopped by the single-parcel speed bound 100 max(w_t, 1 m/s) = 100 m/s, checked after the
# move and before the outflow (scene_single_parcel.cpp).
TAU_P = 1700 * 1e-4 ** 2 / (18 * 1.5e-5)
DRAG_H = [0.25, 0.5, 0.75, 1.0, 1.1, 1.15, 1.2, 1.25, 1.3, 1.5, 2.0, 3.0, 5.0, 10.0, 15.0]  # dt <= 1 s
DRAG_H_SHORT = [0.5, 3.0]
DRAG_COMMON = ["geometry.height_m=100", "release.y_m=50", "time.end_s=40",
               "time.sample_rate_hz=0.5", "grid.nx=4", "grid.ny=10"]

# DSMC (cases/box_cooling made a smooth, 4 x 4-cell periodic box of 4 mm x 4 mm x 1 mm at
# theta0 = 1 m2/s2, e = 0.9, one parcel per particle, one sub-cell, a fixed dt = 1e-5 s, 20 steps).
# The in-plane rate per parcel is nu = n pi d^2 g0 sqrt(pi theta) (Eq. 2 with <|g|> = sqrt(pi
# theta), docs/dsmc.md) = 6 eps_s g0 sqrt(pi theta) / d: nu0 dt = 0.093 at eps_s = 0.05 (g0 = 1.75),
# 0.67 at 0.2, 3.0 at 0.4 and 7.2 at 0.5 (g0 = 13.5). With sub-cycling (the default) the count
# over a step is the kinetic one, N nu dt ln(1 + x) / x with x = (1 - e^2) nu dt / 4 (Haff cooling
# within a sub-cycled step); without it (the study switch) Nanbu collides a parcel at most once
# per step and the count is the kinetic one times erf(sqrt(pi) / (2 a)), a = N_c nu dt / (N_c - 1)
# (tests/dsmc_test_box.h): 0.79 at a = 1, ~1/a beyond. Haff's law theta = theta0 / (1 + t/tau)^2,
# tau = 4 / ((1 - e^2) nu0), for the cooling. Both expectations are averaged over the binomial
# cell counts (g0 of each cell's own eps_s, clamped at g0 = 100 as the DSMC does).
DSMC_EPS = [0.05, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.55, 0.6]
DSMC_EPS_SHORT = [0.05, 0.4]
DSMC_BOX = {"width": 0.004, "height": 0.004, "depth": 0.001, "nx": 4, "ny": 4, "d": 1e-4,
            "rpp": 1.0, "e": 0.9, "theta0": 1.0, "dt": 1e-5, "steps": 20, "eps_max": 0.63}
DSMC_COMMON = ["geometry.width_m=0.004", "geometry.height_m=0.004", "geometry.depth_m=0.001",
               "grid.nx=4", "grid.ny=4", "grid.subcells_x=1", "grid.subcells_y=1",
               "particles.restitution=0.9", "particles.friction=0",
               "particles.tangential_restitution=-1", "models.rotation=false",
               "parcels.real_per_parcel=1", "box.granular_temperature_m2_s2=1",
               "time.fixed_dt_s=1e-5", "time.end_s=2e-4", "time.sample_rate_hz=1e5"]

# Gas step (cases/gas_channel at U_g = 1 m/s, Re = 800: convection-dominated, the viscous number is
# 0.04 at Courant 1), from rest, fixed dt = c dy / (1.5 U_g) with c the Courant number of the
# Poiseuille peak (dy = 0.2 m / 128), to t = 0.4 s (two flow-through times; 1536 steps at c = 0.25,
# 128 at c = 3). Above c = 1 the donor-cell blend is full upwind, whose grid-scale amplification
# |1 - 2c| exceeds 1: the analytic boundary is c = 1 (the stability map measured 1.1-1.2, growth
# near 1 being slow). A diverging run is stopped by the gas velocity bound 100 max(U_g, 1 m/s).
# The validator's own estimate, 1.5 U_g dt / min(dx, dy) with dx = dy / 2.5, refuses from c = 0.4.
GAS_DY = 0.2 / 128
GAS_UG = 1.0
GAS_C = [0.25, 0.5, 0.75, 0.9, 1.0, 1.05, 1.1, 1.15, 1.2, 1.3, 1.5, 2.0, 3.0]
GAS_C_SHORT = [0.5, 2.0]
GAS_COMMON = ["gas.superficial_velocity_m_s=1", "time.end_s=0.4", "time.averaging_start_s=0",
              "time.sample_rate_hz=10"]

# The validator's rules for the guarded sweep: the message of each names its field and limit.
RULE_SIGNATURES = {
    "models.drag_integration.step": "models.drag_integration = EXPLICIT_EULER: needs the time step",
    "time.fixed_dt_s.cfl": ": gives a CFL number",
}


def fmt(v):
    return f"{v:.10g}"


def sweeps(short):
    """name -> (case file, overrides, swept path, [(x, value)], x name)."""
    dh = DRAG_H_SHORT if short else DRAG_H
    eps = DSMC_EPS_SHORT if short else DSMC_EPS
    cs = GAS_C_SHORT if short else GAS_C
    drag = [(h, fmt(h * TAU_P)) for h in dh]
    gas = [(c, fmt(c * GAS_DY / (1.5 * GAS_UG))) for c in cs]
    sp = os.path.join(CASES, "single_parcel.textproto")
    box = os.path.join(CASES, "box_cooling.textproto")
    ch = os.path.join(CASES, "gas_channel.textproto")
    return {
        "drag-euler": (sp, DRAG_COMMON + ["models.drag_integration=EXPLICIT_EULER", STUDY],
                       "time.fixed_dt_s", drag, "dt_over_tau_p"),
        "drag-exponential": (sp, DRAG_COMMON + ["models.drag_integration=EXPONENTIAL", STUDY],
                             "time.fixed_dt_s", drag, "dt_over_tau_p"),
        "dsmc-subcycled": (box, DSMC_COMMON, "box.eps_s", [(e, fmt(e)) for e in eps], "eps_s"),
        "dsmc-single-step": (box, DSMC_COMMON + [STUDY], "box.eps_s", [(e, fmt(e)) for e in eps],
                             "eps_s"),
        "gas": (ch, GAS_COMMON + [STUDY], "time.fixed_dt_s", gas, "cfl"),
    }


# The guarded sweep: the out-of-bounds points of drag-euler and gas without the switch.
def guarded_points(sw):
    out = []
    for name in ("drag-euler", "gas"):
        case, sets, path, pts, xname = sw[name]
        base = [s for s in sets if s != STUDY]
        for x, v in pts:
            out.append({"sweep": name, "x": x, "x_name": xname, "case": case,
                        "set": base + [f"{path}={v}"]})
    return out


# ------------------------------------------------------------------------------------- run

def watch(bins, ens, env, max_wait, log_path):
    """`riser watch ens-N`: exit 0 (all succeeded) or 3 (some FAILED) are both an end here; the
    ensemble must then be done."""
    args = [bins["riser"], "watch", ens, "--interval-ms", "1000"]
    if max_wait > 0:
        args += ["--max-wait", str(max_wait)]
    with open(log_path, "w") as f:
        p = subprocess.run(args, stdout=f, stderr=subprocess.PIPE, text=True, env=env)
    st = sa.parse_json(sa.run_cmd([bins["riser"], "status", ens, "--json"], f"status of {ens}",
                                  env=env), f"riser status {ens}")
    if not st.get("done"):
        raise StabilityError(f"{ens} is not done after `riser watch` (exit {p.returncode}): "
                             f"{p.stderr.strip()}")
    return st


def submit_guarded(bins, env, g):
    """Submits one guarded point; returns what `riser submit` said."""
    args = [bins["riser"], "submit", g["case"], "--label", f"guarded-{g['sweep']}", "--json"] + \
        sa.set_args(g["set"])
    p = subprocess.run(args, capture_output=True, text=True, env=env)
    rec = {"sweep": g["sweep"], "x": g["x"], "x_name": g["x_name"], "set": g["set"],
           "submit": sa.fmt_cmd(args), "exit": p.returncode, "rule": "", "message": ""}
    if p.returncode == 0:
        resp = sa.parse_json(p.stdout, "riser submit (guarded)")
        rec["ensemble_id"] = resp["ensemble_id"]
        rec["status"] = "accepted"
    else:
        err = p.stderr.strip()
        rec["status"] = "refused" if p.returncode == 2 and "INVALID_ARGUMENT" in err else "error"
        rec["message"] = sa.repo_relative(err)
        for rid, sig in RULE_SIGNATURES.items():
            if sig in err:
                rec["rule"] = rid
    return rec


def cmd_run(a):
    bins = sa.resolve_bins(a)
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    sw = sweeps(a.short)
    t_start = time.time()

    # 1. Each sweep's first point must be valid (with its step-limit warnings) before anything runs.
    for name, (case, sets, path, pts, _) in sw.items():
        d = os.path.join(out, name)
        os.makedirs(d, exist_ok=True)
        for old in os.listdir(d):
            os.remove(os.path.join(d, old))
        text = ""
        for _, v in pts:
            args = [bins["riser"], "validate", case] + sa.set_args(sets + [f"{path}={v}"])
            try:
                text += f"$ {sa.fmt_cmd(args)}\n" + sa.run_cmd(args, f"sweep {name} at {path}={v}")
            except sa.LadderError as e:
                raise StabilityError(str(e))
        with open(os.path.join(d, "validate.txt"), "w") as f:
            f.write(text)
    log(f"{len(sw)} sweeps valid ({'short' if a.short else 'full'})")

    manifest = {"tool": "tools/stability_service.py", "short": a.short,
                "started_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
                "tau_p_s": TAU_P, "gas_dy_m": GAS_DY, "gas_ug_m_s": GAS_UG, "dsmc_box": DSMC_BOX,
                "command": sa.fmt_cmd([sys.argv[0]] + sys.argv[1:]), "sweeps": {}}
    sa.write_json(os.path.join(out, "manifest.json"), manifest)

    service, env, ok = None, None, False
    submitted = []

    def on_signal(signum, _frame):
        raise StabilityError(f"stopped by signal {signum}")

    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        service, env, _ = sa.connect(a, bins)

        # 2. Every sweep as one ensemble, submitted up front.
        for name, (case, sets, path, pts, xname) in sw.items():
            args = [bins["riser"], "submit", case, "--label", f"stab-{name}", "--sweep",
                    f"{path}=" + ",".join(v for _, v in pts)] + sa.set_args(sets) + ["--json"]
            resp = sa.parse_json(sa.run_cmd(args, f"sweep {name}: submitting", env=env),
                                 f"sweep {name}: riser submit")
            submitted.append(resp["ensemble_id"])
            manifest["sweeps"][name] = {"ensemble_id": resp["ensemble_id"], "run_ids": resp["run_ids"],
                                        "case": os.path.relpath(case, ROOT), "set": sets,
                                        "path": path, "x_name": xname,
                                        "points": [{"x": x, "value": v} for x, v in pts],
                                        "submit": sa.fmt_cmd(args)}
            log(f"sweep {name}: {resp['ensemble_id']} ({len(resp['run_ids'])} runs)")

        # 3. The guarded sweep: the same settings without the switch, point by point.
        guarded = []
        for g in guarded_points(sw):
            rec = submit_guarded(bins, env, g)
            if rec.get("ensemble_id"):
                submitted.append(rec["ensemble_id"])
            guarded.append(rec)
        log(f"guarded: {sum(r['status'] == 'refused' for r in guarded)} of {len(guarded)} points "
            f"refused by riser submit")
        sa.write_json(os.path.join(out, "manifest.json"), manifest)

        # 4. Wait, list the runs (state, reason), download the succeeded ones.
        for name, info in manifest["sweeps"].items():
            ens, d = info["ensemble_id"], os.path.join(out, name)
            watch(bins, ens, env, a.max_wait, os.path.join(d, "watch.log"))
            if service:
                service.check_alive(f"sweep {name}")
            runs = sa.parse_json(sa.run_cmd([bins["riser"], "runs", "--ensemble", ens, "--json"],
                                            f"sweep {name}: listing runs", env=env), "riser runs")
            sa.write_json(os.path.join(d, "runs.json"), runs)
            for r in runs.get("runs", []):
                if r.get("state") == "SUCCEEDED":
                    sa.run_cmd([bins["riser"], "download", r["run_id"], "-o",
                                os.path.join(d, f"{r['run_id']}.h5")],
                               f"sweep {name}: downloading {r['run_id']}", env=env)
            failed = sum(r.get("state") == "FAILED" for r in runs.get("runs", []))
            log(f"sweep {name}: {ens} done, {failed} FAILED")
        for rec in guarded:
            if rec.get("ensemble_id"):
                watch(bins, rec["ensemble_id"], env, a.max_wait, os.devnull)
                runs = sa.parse_json(sa.run_cmd([bins["riser"], "runs", "--ensemble",
                                                 rec["ensemble_id"], "--json"], "guarded runs",
                                                env=env), "riser runs")
                r = runs["runs"][0]
                rec["run_state"] = r.get("state")
                rec["run_error"] = r.get("error", "")
        sa.write_json(os.path.join(out, "guarded.json"), {"points": guarded})
        ok = True
    except sa.LadderError as e:
        raise StabilityError(str(e))
    finally:
        if not ok and not a.local_service and env is not None:
            for ens in submitted:
                subprocess.run([bins["riser"], "cancel", ens], env=env, capture_output=True)
        if service:
            service.stop()
            log("local service stopped")
        for s, h in old_handlers.items():
            signal.signal(s, h)
        manifest["wall_s"] = time.time() - t_start
        manifest["complete"] = ok
        sa.write_json(os.path.join(out, "manifest.json"), manifest)
    log(f"stored results in {out} after {time.time() - t_start:.0f} s; next: {sys.argv[0]} plot "
        f"{a.out} docs/figures/stability")
    return 0


# ------------------------------------------------------------------------------------ analysis

DIVERGED_RE = re.compile(r"run diverged at step (\d+) \(t = ([0-9.eE+-]+) s\): (.*)", re.S)


def failure(run):
    """(step, reason) of a FAILED run from its error text, or (None, error)."""
    err = run.get("error", "") or ""
    m = DIVERGED_RE.search(err)
    if m:
        return int(m.group(1)), m.group(3).strip().splitlines()[0]
    return None, err.strip().splitlines()[0] if err.strip() else ""


def derived_value(text, label):
    """A derived quantity from `riser validate` text: the number after the label."""
    m = re.search(r"^\s*" + re.escape(label) + r"\s+([0-9.eE+-]+)", text, re.M)
    if not m:
        raise StabilityError(f"`riser validate` output has no '{label}'")
    return float(m.group(1))


def load_sweep(out, name):
    with open(os.path.join(out, "manifest.json")) as f:
        man = json.load(f)
    if name not in man.get("sweeps", {}):
        raise StabilityError(f"{out}: sweep {name} was not run")
    info = man["sweeps"][name]
    with open(os.path.join(out, name, "runs.json")) as f:
        runs = json.load(f)["runs"]
    rows = []
    for r in runs:
        p = int(r.get("sweep_point", 0))
        x = info["points"][p]["x"]
        rows.append((x, r, os.path.join(out, name, f"{r['run_id']}.h5")))
    rows.sort(key=lambda t: t[0])
    return man, info, rows


def analyse_drag(out):
    """Per scheme and dt/tau_p: the settled velocity error max |v + w_t| / w_t over the last 10
    steps, or the failure."""
    import h5py
    import numpy as np
    with open(os.path.join(out, "drag-euler", "validate.txt")) as f:
        text = f.read()
    wt = derived_value(text, "terminal velocity")
    limit = derived_value(text, "explicit Euler step limit 2 m / f'(w_t)")
    tau = derived_value(text, "particle relaxation time (Stokes)")
    rows = []
    for name, scheme in (("drag-euler", "EXPLICIT_EULER"), ("drag-exponential", "EXPONENTIAL")):
        man, info, runs = load_sweep(out, name)
        for x, r, path in runs:
            row = {"scheme": scheme, "dt_over_tau_p": x, "dt_s": x * man["tau_p_s"],
                   "run_id": r["run_id"], "state": r.get("state"),
                   "attempts_used": int(r.get("attempts_used", 0)), "steps": "",
                   "settled_error": "", "outcome": "", "failed_step": "", "reason": ""}
            if r.get("state") == "SUCCEEDED":
                with h5py.File(path, "r") as f:
                    t = np.asarray(f["tracks/0/t"])
                    vy = np.asarray(f["tracks/0/vy"])
                    end = float(re.search(r"end_s:\s*([0-9.eE+-]+)",
                                          f.attrs["case_textproto"].decode()
                                          if isinstance(f.attrs["case_textproto"], bytes)
                                          else str(f.attrs["case_textproto"])).group(1))
                row["steps"] = len(t) - 1
                err = float(np.max(np.abs(vy[-10:] + wt)) / wt)
                row["settled_error"] = err
                if t[-1] < end - 0.5 * row["dt_s"]:
                    row["outcome"] = "left the column"
                elif err < 1e-3:
                    row["outcome"] = "settled"
                else:
                    row["outcome"] = "bounded, wrong"
            else:
                step, reason = failure(r)
                row["outcome"] = "failed"
                row["failed_step"] = step if step is not None else ""
                row["reason"] = reason
            rows.append(row)
    return rows, {"w_t": wt, "euler_limit_s": limit, "tau_p_s": tau,
                  "euler_limit_over_tau_p": limit / tau}


def g0_eq3(eps, eps_max):
    return 1.0 / (1.0 - (eps / eps_max) ** (1.0 / 3.0))


def dsmc_expectation(eps_s, theta_steps, box):
    """Expected parcel collisions over the steps, (kinetic, single-step), averaged over binomial
    cell counts; theta_steps: theta at the start of each step."""
    import numpy as np
    vp = math.pi / 6 * box["d"] ** 3
    vol = box["width"] * box["height"] * box["depth"]
    m = int(round(eps_s * vol / (box["rpp"] * vp)))  # BoxParcelCount: nearest integer
    c = box["nx"] * box["ny"]
    vcell = vol / c
    k = np.arange(2, m + 1, dtype=float)
    lp = math.log(1.0 / c)
    lq = math.log1p(-1.0 / c)
    lg = np.array([math.lgamma(v + 1) for v in k])
    lpmf = math.lgamma(m + 1) - lg - np.array([math.lgamma(m - v + 1) for v in k]) + k * lp + \
        (m - k) * lq
    keep = lpmf > -700
    k, pmf = k[keep], np.exp(lpmf[keep])
    eps_c = k * box["rpp"] * vp / vcell
    clamp = box["eps_max"] * (1 - 1 / 100.0) ** 3
    g0 = g0_eq3(np.minimum(eps_c, clamp), box["eps_max"])
    n = eps_c / vp
    dt, e = box["dt"], box["e"]
    kinetic = single = 0.0
    for th in theta_steps:
        nu = n * (k - 1) / k * math.pi * box["d"] ** 2 * g0 * math.sqrt(math.pi * th)
        x = 0.25 * (1 - e * e) * nu * dt
        cool = np.where(x > 1e-12, np.log1p(x) / np.maximum(x, 1e-300), 1.0)
        a = nu * dt * k / (k - 1)
        frac = np.array([math.erf(math.sqrt(math.pi) / (2 * ai)) for ai in a])
        kinetic += float(np.sum(c * pmf * k * nu * dt * cool))
        single += float(np.sum(c * pmf * k * nu * dt * frac))
    nu0 = float(np.sum(pmf * k * n * (k - 1) / k * math.pi * box["d"] ** 2 * g0 *
                       math.sqrt(math.pi * box["theta0"]))) * c / m
    return kinetic, single, nu0, m


def analyse_dsmc(out):
    import h5py
    import numpy as np
    rows = []
    for name, sub in (("dsmc-subcycled", True), ("dsmc-single-step", False)):
        man, info, runs = load_sweep(out, name)
        box = man["dsmc_box"]
        for x, r, path in runs:
            row = {"subcycling": int(sub), "eps_s": x, "run_id": r["run_id"], "state": r.get("state"),
                   "nu0_dt": "", "parcels": "", "steps": "", "t_over_haff_tau": "", "collisions": "", "kinetic": "", "single_step": "",
                   "measured_over_kinetic": "", "single_step_over_kinetic": "",
                   "measured_over_single_step": "", "theta_over_haff": "",
                   "max_guard_probability": "", "subcycled_cell_steps": "", "reason": ""}
            if r.get("state") != "SUCCEEDED":
                row["reason"] = failure(r)[1]
                rows.append(row)
                continue
            with h5py.File(path, "r") as f:
                t = np.asarray(f["box/time"])
                th = np.asarray(f["box/theta"])
                coll = np.asarray(f["box/collisions"])
                row["max_guard_probability"] = float(f["box"].attrs["max_guard_probability"])
                row["subcycled_cell_steps"] = int(f["box"].attrs["subcycled_cell_steps"])
            if len(t) != box["steps"] + 1:
                raise StabilityError(f"{path}: {len(t)} samples, expected one per step "
                                     f"({box['steps'] + 1})")
            # As the stability map: the count over t <= max(tau_Haff, 10 dt). Beyond a few Haff
            # times the cells, whose g0 differs with their parcel count, have cooled to different
            # theta, and the box-wide theta does not give each cell's rate.
            _, _, nu0, m = dsmc_expectation(x, [box["theta0"]], box)
            tau = 4.0 / ((1 - box["e"] ** 2) * nu0)
            nw = min(len(t) - 1, max(10, math.ceil(tau / box["dt"] - 1e-9)))
            kin, single, nu0, m = dsmc_expectation(x, th[:nw], box)
            row.update({"nu0_dt": nu0 * box["dt"], "parcels": m, "steps": nw,
                        "t_over_haff_tau": t[nw] / tau, "collisions": float(coll[nw]),
                        "kinetic": kin, "single_step": single,
                        "measured_over_kinetic": coll[nw] / kin,
                        "single_step_over_kinetic": single / kin,
                        "measured_over_single_step": coll[nw] / single,
                        "theta_over_haff": th[nw] / (box["theta0"] / (1 + t[nw] / tau) ** 2)})
            rows.append(row)
    return rows


def analyse_gas(out):
    import h5py
    import numpy as np
    man, info, runs = load_sweep(out, "gas")
    rows = []
    for x, r, path in runs:
        row = {"cfl": x, "dt_s": x * man["gas_dy_m"] / (1.5 * man["gas_ug_m_s"]),
               "run_id": r["run_id"], "state": r.get("state"),
               "attempts_used": int(r.get("attempts_used", 0)), "steps": "",
               "max_outlet_v_over_ug": "", "outcome": "", "failed_step": "", "reason": ""}
        if r.get("state") == "SUCCEEDED":
            with h5py.File(path, "r") as f:
                v = np.asarray(f["channel/v_outlet"])
                row["steps"] = int(f.attrs["steps"])
            row["max_outlet_v_over_ug"] = float(np.max(np.abs(v)) / man["gas_ug_m_s"])
            row["outcome"] = "bounded"
        else:
            step, reason = failure(r)
            row["outcome"] = "failed"
            row["failed_step"] = step if step is not None else ""
            row["reason"] = reason
        rows.append(row)
    return rows


def load_guarded(out):
    with open(os.path.join(out, "guarded.json")) as f:
        pts = json.load(f)["points"]
    return [{"sweep": p["sweep"], "x_name": p["x_name"], "x": p["x"], "submit_exit": p["exit"],
             "status": p["status"], "rule": p["rule"], "run_state": p.get("run_state", ""),
             "message": " | ".join(p["message"].splitlines()) if p["message"] else
             p.get("run_error", "")} for p in pts]


def write_csv(path, rows):
    if not rows:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow(r)


def short_reason(reason):
    if "speed" in reason and "exceeds the bound" in reason:
        return "speed bound"
    if "gas velocity" in reason:
        return "velocity bound"
    if "non-finite" in reason:
        return "non-finite"
    return reason[:30]


def cmd_plot(a):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out, fig_dir = os.path.abspath(a.out), os.path.abspath(a.figdir)
    os.makedirs(fig_dir, exist_ok=True)
    drag, dconst = analyse_drag(out)
    dsmc = analyse_dsmc(out)
    gas = analyse_gas(out)
    guarded = load_guarded(out)
    write_csv(os.path.join(fig_dir, "service_drag.csv"), drag)
    write_csv(os.path.join(fig_dir, "service_dsmc.csv"), dsmc)
    write_csv(os.path.join(fig_dir, "service_gas.csv"), gas)
    write_csv(os.path.join(fig_dir, "service_guarded.csv"), guarded)

    # Drag: settled error against dt / tau_p; failed runs at the top with their step.
    fig, ax = plt.subplots(figsize=(7, 4.5))
    top = 3.0
    for scheme, col, mk in (("EXPLICIT_EULER", "tab:red", "o"), ("EXPONENTIAL", "tab:blue", "s")):
        ok = [r for r in drag if r["scheme"] == scheme and r["settled_error"] != ""]
        ax.plot([r["dt_over_tau_p"] for r in ok], [max(r["settled_error"], 1e-7) for r in ok],
                marker=mk, color=col, label=f"{scheme.lower()} (succeeded)")
        bad = [r for r in drag if r["scheme"] == scheme and r["outcome"] == "failed"]
        if bad:
            why = sorted({short_reason(r["reason"]) for r in bad})
            ax.plot([r["dt_over_tau_p"] for r in bad], [top] * len(bad), "x", color=col, ms=10,
                    mew=2, label=f"{scheme.lower()}: FAILED ({', '.join(why)}; the step it "
                                 f"stopped at)")
            for i, r in enumerate(bad):
                ax.annotate(f"{r['failed_step']}", (r["dt_over_tau_p"], top),
                            textcoords="offset points", xytext=(0, 8 + 9 * (i % 2)), ha="center",
                            fontsize=7, color=col)
    ax.axvline(dconst["euler_limit_over_tau_p"], color="k", ls="--", lw=1,
               label=f"analytic Euler limit {dconst['euler_limit_over_tau_p']:.4f} " + r"$\tau_p$")
    ref = [g for g in guarded if g["sweep"] == "drag-euler" and g["status"] == "refused"]
    if ref:
        ax.plot([g["x"] for g in ref], [1e-7] * len(ref), "v", color="gray", ms=7,
                label="without the switch: refused by riser submit\n(models.drag_integration.step)")
    acc = [g for g in guarded if g["sweep"] == "drag-euler" and g["status"] == "accepted"]
    if acc:
        ax.plot([g["x"] for g in acc], [1e-7] * len(acc), "^", color="tab:green", ms=7,
                label="without the switch: accepted")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(5e-8, 60)
    ax.set_xlabel(r"$\Delta t / \tau_p$")
    ax.set_ylabel(r"settled error max$|v + w_t| / w_t$ (last 10 steps)")
    ax.set_title("Drag step through the service (single_parcel, Table 1 particle)")
    ax.legend(fontsize=7, loc="center right")
    fig.tight_layout()
    fig.savefig(os.path.join(fig_dir, "service_drag.png"), dpi=110)
    plt.close(fig)

    # DSMC: measured collisions over kinetic theory against eps_s.
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for sub, col, lab in ((1, "tab:blue", "sub-cycled (default guard)"),
                          (0, "tab:red", "single step (unguarded_stability_study)")):
        ok = [r for r in dsmc if r["subcycling"] == sub and r["measured_over_kinetic"] != ""]
        ax.plot([r["eps_s"] for r in ok], [r["measured_over_kinetic"] for r in ok], "-", color=col)
        near = [r for r in ok if r["t_over_haff_tau"] <= 3]
        far = [r for r in ok if r["t_over_haff_tau"] > 3]
        ax.plot([r["eps_s"] for r in near], [r["measured_over_kinetic"] for r in near], "o",
                color=col, label=lab)
        if far:
            ax.plot([r["eps_s"] for r in far], [r["measured_over_kinetic"] for r in far], "o",
                    mfc="none", color=col,
                    label="window > 3 Haff times: box-wide theta misses the cells' rates" if sub
                    else None)
        if sub == 0:
            ax.plot([r["eps_s"] for r in ok], [r["single_step_over_kinetic"] for r in ok], ":",
                    color=col, label=r"predicted erf($\sqrt{\pi}/2a$) (one collision per step)")
        bad = [r for r in dsmc if r["subcycling"] == sub and r["state"] != "SUCCEEDED"]
        for r in bad:
            ax.plot([r["eps_s"]], [0.02], "x", color=col, ms=10, mew=2)
            ax.annotate(f"FAILED: {short_reason(r['reason'])}", (r["eps_s"], 0.02), fontsize=6)
    for r in dsmc:
        if r["subcycling"] == 1 and r["nu0_dt"] != "":
            ax.annotate(f"ν0Δt={r['nu0_dt']:.2g}", (r["eps_s"], 1.0), textcoords="offset points",
                        xytext=(0, 10), ha="center", fontsize=6)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylim(0, 1.25)
    ax.set_xlabel(r"$\epsilon_s$ of the box")
    ax.set_ylabel("parcel collisions / kinetic theory (Eq. 2)")
    ax.set_title("DSMC step through the service (box, fixed dt = 1e-5 s)")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(os.path.join(fig_dir, "service_dsmc.png"), dpi=110)
    plt.close(fig)

    # Gas: outcome against the Courant number.
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ok = [r for r in gas if r["outcome"] == "bounded"]
    ax.plot([r["cfl"] for r in ok], [r["max_outlet_v_over_ug"] for r in ok], "o-", color="tab:blue",
            label=r"succeeded: max $|v|$ at the outlet / $U_g$ at t = 0.4 s")
    bad = [r for r in gas if r["outcome"] == "failed"]
    if bad:
        why = sorted({short_reason(r["reason"]) for r in bad})
        ax.plot([r["cfl"] for r in bad], [100] * len(bad), "x", color="tab:red", ms=10, mew=2,
                label=f"FAILED ({', '.join(why)} 100 U_g; the step it stopped at)")
        for i, r in enumerate(bad):
            ax.annotate(f"{r['failed_step']}", (r["cfl"], 100), textcoords="offset points",
                        xytext=(0, -16 - 9 * (i % 2)), ha="center", fontsize=7, color="tab:red")
    ax.axvline(1.0, color="k", ls="--", lw=1, label="analytic boundary: Courant 1")
    ref = [g for g in guarded if g["sweep"] == "gas" and g["status"] == "refused"]
    if ref:
        ax.plot([g["x"] for g in ref], [0.7] * len(ref), "v", color="gray", ms=7,
                label="without the switch: refused by riser submit (time.fixed_dt_s.cfl)")
    acc = [g for g in guarded if g["sweep"] == "gas" and g["status"] == "accepted"]
    if acc:
        ax.plot([g["x"] for g in acc], [0.7] * len(acc), "^", color="tab:green", ms=7,
                label="without the switch: accepted")
    ax.set_yscale("log")
    ax.set_ylim(0.5, 300)
    ax.set_xlabel(r"Courant number $c = 1.5 U_g \Delta t / \Delta y$")
    ax.set_ylabel(r"max $|v| / U_g$")
    ax.set_title("Gas step through the service (gas_channel at U_g = 1 m/s)")
    ax.legend(fontsize=7, loc="center right")
    fig.tight_layout()
    fig.savefig(os.path.join(fig_dir, "service_gas.png"), dpi=110)
    plt.close(fig)

    # A summary table on stdout.
    print(f"w_t = {dconst['w_t']} m/s, tau_p = {dconst['tau_p_s']} s, explicit Euler limit "
          f"{dconst['euler_limit_over_tau_p']:.4f} tau_p (analytic)")
    for r in drag:
        e = f"{r['settled_error']:.3g}" if r["settled_error"] != "" else "-"
        print(f"drag {r['scheme']:<14} dt/tau_p {r['dt_over_tau_p']:<6g} {r['state']:<9} "
              f"error {e:<9} {r['outcome']} {r['reason'][:90]}")
    for r in dsmc:
        mk = f"{r['measured_over_kinetic']:.4f}" if r["measured_over_kinetic"] != "" else "-"
        ss = f"{r['single_step_over_kinetic']:.4f}" if r["single_step_over_kinetic"] != "" else "-"
        nd = f"{r['nu0_dt']:.3g}" if r["nu0_dt"] != "" else "-"
        th = f"{r['theta_over_haff']:.3g}" if r["theta_over_haff"] != "" else "-"
        print(f"dsmc subcycling={r['subcycling']} eps_s {r['eps_s']:<5g} nu0 dt {nd:<6} "
              f"measured/kinetic {mk} predicted single-step/kinetic {ss} theta/Haff {th}")
    for r in gas:
        v = f"{r['max_outlet_v_over_ug']:.3f}" if r["max_outlet_v_over_ug"] != "" else "-"
        print(f"gas cfl {r['cfl']:<5g} {r['state']:<9} max|v|/Ug {v:<7} step {r['failed_step']} "
              f"{r['reason'][:90]}")
    for g in guarded:
        print(f"guarded {g['sweep']:<10} {g['x_name']} {g['x']:<6g} submit exit {g['submit_exit']} "
              f"{g['status']} {g['rule']} {g['run_state']}")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the sweeps through the service")
    r.add_argument("--out", required=True, help="folder for the stored results")
    r.add_argument("--short", action="store_true", help="two points per sweep (CI, < 1 min)")
    sa.add_service_arguments(r, "an ensemble")
    p = sub.add_parser("plot", help="CSV files and charts from the stored results")
    p.add_argument("out")
    p.add_argument("figdir")
    a = ap.parse_args(argv)
    if a.cmd == "run" and a.workers < 1:
        ap.error(f"--workers {a.workers}: must be >= 1")
    try:
        return cmd_run(a) if a.cmd == "run" else cmd_plot(a)
    except (StabilityError, sa.LadderError) as e:
        print(f"stability_service: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"stability_service: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
