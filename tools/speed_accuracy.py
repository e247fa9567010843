#!/usr/bin/python3
"""The speed-accuracy ladder (docs/speed_accuracy.md).

Runs one case at a ladder of costs through the riser service and compares every rung with a
high-fidelity reference rung of the same case: the error of the time-averaged eps_s field, of
its lateral profile over the upper two thirds, of the solids loading and of the cluster metrics,
each next to the seed-to-seed noise floor, against the cost (wall time per run). Draws error against cost with the
Pareto front and writes a table.

  speed_accuracy.py run [--case CASE] [--ladder LADDER.json] [--set path=value]... [--seeds N]
                        [--local-service DIR [--workers N] [--threads T]] [--bin-dir BUILD]
                        [--max-wait S] --out OUT
  speed_accuracy.py analyze OUT [--baseline RUNG] [--quick-max-error E] [--study-noise-factor F]
  speed_accuracy.py ladder            # prints the built-in ladder as JSON (a starting point)

`run` validates every rung with `riser validate`, then either uses a running server (RISER_SERVER,
RISER_TOKEN_FILE or RISER_TOKEN, read by the `riser` CLI itself) or, with --local-service DIR,
starts its own riser-server on 127.0.0.1:0 and N riser-workers as deploy/run-demo.sh does, and
stops them at the end (also on failure or SIGTERM/SIGINT). Per rung it submits the case with the
common and the rung's overrides as one ensemble (`riser submit --seeds N --label sa-<rung>`),
waits (`riser watch`), and stores under OUT/rungs/<rung>/: ensemble.h5 (the ensemble average,
`riser download ens-N`), run-N.h5 (each seed's result), metrics.json (`riser metrics ens-N`),
ensemble.json (`riser ensemble ens-N`), runs.json, validate.txt; OUT/manifest.json records the
case, the ladder, the commands and the ids. `analyze` reads only these stored results.

Only the Python standard library, numpy, h5py and matplotlib (Debian packages) are used.
"""

import argparse
import csv
import datetime
import json
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import textwrap
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_CASE = os.path.join(ROOT, "cases", "riser_demo.textproto")
NAME_RE = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
CLUSTER_METRICS = ("time_fraction", "frequency_hz")  # the cluster error combines these two
EXTRA_METRICS = ("mean_eps_s_in_cluster",)           # reported per rung, not in the error

# The built-in ladder, for the demo riser (40 x 150 cells, cfl 0.5, dt_max 2e-4 s, modified Nanbu
# with g0, rotation, LES, two-way coupling, 100 real particles per parcel). The reference refines
# the grid 1.5x in each direction and halves dt_max; every other rung is one step cheaper than the
# case as written (or the case itself), so each sub-model's cost and effect read off one rung.
DEFAULT_LADDER = {
    "reference": "reference",
    "common": [],
    "rungs": [
        {"name": "reference", "set": ["grid.nx=60", "grid.ny=225", "time.adaptive.dt_max_s=1e-4"],
         "note": "finer grid (1.33 x 4.4 mm cells), half the largest step"},
        {"name": "default", "set": [], "note": "the case as written"},
        {"name": "coarse-grid", "set": ["grid.nx=20", "grid.ny=75"],
         "note": "half the cells in each direction"},
        {"name": "large-step", "set": ["time.adaptive.cfl=0.9", "time.adaptive.dt_max_s=4e-4"],
         "note": "CFL 0.9 and twice the largest step"},
        {"name": "heavy-parcels", "set": ["parcels.real_per_parcel=200"],
         "note": "twice the real particles per parcel (half the parcels)"},
        {"name": "ntc", "set": ["models.collisions=NTC"], "note": "Bird's NTC instead of modified Nanbu"},
        {"name": "no-collisions", "set": ["models.collisions=COLLISIONS_NONE"], "note": "no DSMC"},
        {"name": "no-g0", "set": ["models.radial_distribution=false"], "note": "g0 = 1"},
        {"name": "no-rotation", "set": ["models.rotation=false"], "note": "no particle rotation"},
        {"name": "no-les", "set": ["models.les=false"], "note": "no subgrid viscosity"},
        {"name": "one-way", "set": ["models.two_way_coupling=false"],
         "note": "no drag reaction on the gas"},
    ],
}


class LadderError(Exception):
    """A failure the user can act on; the message names the rung, the command and its output."""


def log(msg):
    print(f"{datetime.datetime.now().strftime('%H:%M:%S')} speed_accuracy: {msg}", file=sys.stderr,
          flush=True)


# ------------------------------------------------------------------------------------- the ladder

def load_ladder(path):
    """The ladder from a JSON file: {"reference": NAME, "common": [...], "rungs": [{"name", "set",
    "note"}]}, or a bare list of rungs (the reference is then the rung named "reference", else the
    first). Checks names and overrides."""
    if path is None:
        lad = json.loads(json.dumps(DEFAULT_LADDER))
    else:
        try:
            with open(path) as f:
                lad = json.load(f)
        except (OSError, ValueError) as e:
            raise LadderError(f"ladder {path}: cannot read it as JSON: {e}")
    if isinstance(lad, list):
        lad = {"rungs": lad}
    if not isinstance(lad, dict) or not isinstance(lad.get("rungs"), list) or not lad["rungs"]:
        raise LadderError(f"ladder {path}: needs a non-empty list 'rungs'")
    names = []
    for i, r in enumerate(lad["rungs"]):
        if not isinstance(r, dict) or "name" not in r:
            raise LadderError(f"ladder {path}: rung {i} has no 'name'")
        if not NAME_RE.match(str(r["name"])):
            raise LadderError(f"ladder {path}: rung name {r['name']!r} must match {NAME_RE.pattern}")
        r.setdefault("set", [])
        r.setdefault("note", "")
        for s in r["set"]:
            if not isinstance(s, str) or "=" not in s:
                raise LadderError(f"ladder {path}: rung {r['name']}: override {s!r} is not path=value")
        names.append(r["name"])
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise LadderError(f"ladder {path}: rung names repeat: {', '.join(dup)}")
    ref = lad.get("reference") or ("reference" if "reference" in names else names[0])
    if ref not in names:
        raise LadderError(f"ladder {path}: reference {ref!r} is not one of the rungs ({', '.join(names)})")
    lad["reference"] = ref
    lad.setdefault("common", [])
    return lad


# ---------------------------------------------------------------------------- running commands

def fmt_cmd(args):
    """The command as a shell line, with paths inside the repository relative to its root (a
    record that names this machine's checkout would not hold on the reader's)."""
    return " ".join(shlex.quote(repo_relative(str(a))) for a in args)


def repo_relative(text):
    return text.replace(ROOT + os.sep, "")


def run_cmd(args, what, env=None, timeout=None, stdout_path=None):
    """Runs args; returns stdout. Raises LadderError naming `what`, the command, its exit code and
    stderr when it fails."""
    try:
        if stdout_path:
            with open(stdout_path, "w") as out:
                p = subprocess.run(args, stdout=out, stderr=subprocess.PIPE, text=True, env=env,
                                   timeout=timeout)
            stdout = ""
        else:
            p = subprocess.run(args, capture_output=True, text=True, env=env, timeout=timeout)
            stdout = p.stdout
    except subprocess.TimeoutExpired:
        raise LadderError(f"{what}: `{fmt_cmd(args)}` did not finish in {timeout} s")
    except OSError as e:
        raise LadderError(f"{what}: cannot start `{fmt_cmd(args)}`: {e}")
    if p.returncode != 0:
        detail = (p.stderr or "").strip() or (stdout or "").strip()
        raise LadderError(f"{what}: `{fmt_cmd(args)}` exited {p.returncode}:\n{detail}")
    return stdout


def parse_json(text, what):
    try:
        return json.loads(text)
    except ValueError as e:
        raise LadderError(f"{what}: the output is not JSON ({e}): {text[:300]!r}")


def set_args(overrides):
    out = []
    for s in overrides:
        out += ["--set", s]
    return out


# ----------------------------------------------------------------------- the local service

class LocalService:
    """riser-server on 127.0.0.1:0 and N riser-workers, as deploy/run-demo.sh starts them. The pids
    go to DIR/pids (one per line) as they start, so a supervisor can clean up after a SIGKILL."""

    def __init__(self, folder, server_bin, worker_bin, workers, threads):
        self.dir = os.path.abspath(folder)
        self.server_bin, self.worker_bin = server_bin, worker_bin
        self.workers, self.threads = workers, threads
        self.procs = []
        self.address = None
        self.client_token = os.path.join(self.dir, "tokens", "client.token")

    def _token(self, path):
        old = os.umask(0o077)
        try:
            tok = run_cmd(["openssl", "rand", "-hex", "24"], "making a token").strip()
            with open(path, "w") as f:
                f.write(tok + "\n")
        finally:
            os.umask(old)

    def _spawn(self, args, logname):
        logf = open(os.path.join(self.dir, "logs", logname), "w")
        p = subprocess.Popen(args, stdout=logf, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True)
        logf.close()
        self.procs.append((p, logname))
        with open(os.path.join(self.dir, "pids"), "a") as f:
            f.write(f"{p.pid}\n")
        return p

    MARKER = "speed_accuracy.service"

    def start(self):
        marker = os.path.join(self.dir, self.MARKER)
        if os.path.isdir(self.dir) and os.listdir(self.dir):
            if not os.path.exists(marker):
                raise LadderError(f"--local-service {self.dir}: the folder is not empty and was not "
                                  f"made by this tool; give an empty or new folder")
            # An earlier local service of this tool: its queue and results are not reused.
            for sub in os.listdir(self.dir):
                path = os.path.join(self.dir, sub)
                shutil.rmtree(path) if os.path.isdir(path) else os.remove(path)
        os.makedirs(self.dir, exist_ok=True)
        with open(marker, "w") as f:
            f.write("a local riser service of tools/speed_accuracy.py; the tool may empty this folder\n")
        for sub in ("tokens", "logs"):
            os.makedirs(os.path.join(self.dir, sub), exist_ok=True)
        for f in ("pids", "server.port"):
            if os.path.exists(os.path.join(self.dir, f)):
                os.remove(os.path.join(self.dir, f))
        self._token(self.client_token)
        worker_token = os.path.join(self.dir, "tokens", "worker.token")
        self._token(worker_token)
        port_file = os.path.join(self.dir, "server.port")
        server = self._spawn([self.server_bin, "--listen", "127.0.0.1:0", "--port-file", port_file,
                              "--data", os.path.join(self.dir, "server-data"),
                              "--client-token-file", self.client_token,
                              "--worker-token-file", worker_token], "server.log")
        deadline = time.time() + 20
        while time.time() < deadline:
            if os.path.exists(port_file) and os.path.getsize(port_file) > 0:
                break
            if server.poll() is not None:
                break
            time.sleep(0.1)
        if not (os.path.exists(port_file) and os.path.getsize(port_file) > 0):
            tail = self._log_tail("server.log")
            raise LadderError(f"riser-server did not start (`{self.server_bin} --listen 127.0.0.1:0 ...`);"
                              f" {os.path.join(self.dir, 'logs', 'server.log')}:\n{tail}")
        with open(port_file) as f:
            self.address = f"127.0.0.1:{f.read().strip()}"
        for w in range(1, self.workers + 1):
            self._spawn([self.worker_bin, "--server", self.address, "--token-file", worker_token,
                         "--threads", str(self.threads), "--worker-id", f"sa-worker-{w}",
                         "--work-dir", os.path.join(self.dir, f"worker-{w}"), "--quiet"],
                        f"worker-{w}.log")
        log(f"local service on {self.address} with {self.workers} worker(s), "
            f"{self.threads} solver thread(s) each; logs in {os.path.join(self.dir, 'logs')}")

    def _log_tail(self, name, n=20):
        try:
            with open(os.path.join(self.dir, "logs", name)) as f:
                return "".join(f.readlines()[-n:])
        except OSError:
            return "(no log)"

    def check_alive(self, what):
        for p, name in self.procs:
            if p.poll() is not None:
                raise LadderError(f"{what}: {name[:-4]} exited with {p.returncode}; "
                                  f"its log:\n{self._log_tail(name)}")

    def env(self):
        env = {k: v for k, v in os.environ.items() if k not in ("RISER_TOKEN",)}
        env["RISER_SERVER"] = self.address
        env["RISER_TOKEN_FILE"] = self.client_token
        return env

    def stop(self):
        """SIGTERM to workers first (they release their leases), then the server; SIGKILL whatever
        is left after 10 s. Only the processes started here are signalled, by pid."""
        workers = [p for p, n in self.procs if n != "server.log"]
        servers = [p for p, n in self.procs if n == "server.log"]
        for group in (workers, servers):
            for p in group:
                if p.poll() is None:
                    try:
                        p.send_signal(signal.SIGTERM)
                    except ProcessLookupError:
                        pass
            deadline = time.time() + 10
            for p in group:
                try:
                    p.wait(timeout=max(0.1, deadline - time.time()))
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        self.procs = []


# ------------------------------------------------------------------------------------- run

def add_service_arguments(parser, what):
    """The options that resolve_bins() and connect() read, for every tool that runs through the
    service (speed_accuracy, validation, stability_service); `what` names what --max-wait bounds."""
    parser.add_argument("--local-service", metavar="DIR",
                        help="start riser-server and workers here (an empty or new folder; else "
                             "use RISER_SERVER/RISER_TOKEN_FILE)")
    parser.add_argument("--workers", type=int, default=2, help="local workers (default 2)")
    parser.add_argument("--threads", type=int, default=1,
                        help="solver threads per local worker (default 1)")
    parser.add_argument("--bin-dir", default=os.path.join(ROOT, "build"),
                        help="build folder holding client/riser, server/riser-server, "
                             "worker/riser-worker")
    parser.add_argument("--riser", help="path of the riser CLI (overrides --bin-dir)")
    parser.add_argument("--server-bin", help="path of riser-server (overrides --bin-dir)")
    parser.add_argument("--worker-bin", help="path of riser-worker (overrides --bin-dir)")
    parser.add_argument("--max-wait", type=float, default=0,
                        help=f"give up on {what} after this many seconds of waiting (0: no limit)")


def connect(a, bins):
    """(service, env, address) for the `riser` CLI calls of a tool: with a.local_service a started
    LocalService (a.workers workers x a.threads threads; the caller stops it), otherwise the
    running server named by RISER_SERVER with RISER_TOKEN_FILE or RISER_TOKEN (service None)."""
    if a.local_service:
        service = LocalService(a.local_service, bins["riser-server"], bins["riser-worker"],
                               a.workers, a.threads)
        service.start()
        return service, service.env(), service.address
    if not os.environ.get("RISER_TOKEN") and not os.environ.get("RISER_TOKEN_FILE"):
        raise LadderError("no server to use: give --local-service DIR, or set RISER_SERVER "
                          "and RISER_TOKEN_FILE (or RISER_TOKEN) for a running riser-server")
    return None, dict(os.environ), os.environ.get("RISER_SERVER", "127.0.0.1:50051")


def end_time_from_case(case_text):
    """time.end_s of a resolved case in protobuf text format (the server's canonical text)."""
    m = re.search(r"time\s*\{[^{}]*?\bend_s:\s*([0-9.eE+-]+)", case_text, re.S)
    return float(m.group(1)) if m else float("nan")


def cmd_run(a):
    lad = load_ladder(a.ladder)
    common = list(lad["common"]) + list(a.set or [])
    case = os.path.abspath(a.case)
    if not os.path.isfile(case):
        raise LadderError(f"--case {case}: no such file")
    bins = resolve_bins(a)
    out = os.path.abspath(a.out)
    os.makedirs(os.path.join(out, "rungs"), exist_ok=True)
    if a.seeds < 1:
        raise LadderError("--seeds must be >= 1 (2 or more give the noise floor)")

    # 1. Every rung must be a valid case before anything is queued.
    for r in lad["rungs"]:
        rdir = os.path.join(out, "rungs", r["name"])
        os.makedirs(rdir, exist_ok=True)
        for old in os.listdir(rdir):
            os.remove(os.path.join(rdir, old))
        args = [bins["riser"], "validate", case] + set_args(common + r["set"])
        text = run_cmd(args, f"rung {r['name']}: the case with its overrides is not valid")
        with open(os.path.join(rdir, "validate.txt"), "w") as f:
            f.write(f"$ {fmt_cmd(args)}\n{text}")
    log(f"{len(lad['rungs'])} rungs valid; common overrides: {' '.join(common) or '(none)'}")

    manifest = {
        "tool": "tools/speed_accuracy.py",
        "started_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "case": os.path.relpath(case, ROOT) if case.startswith(ROOT + os.sep) else case,
        "case_text": open(case).read(),
        "common": common,
        "seeds": a.seeds,
        "reference": lad["reference"],
        "ladder": lad["rungs"],
        "service": "local" if a.local_service else "RISER_SERVER",
        "workers": a.workers if a.local_service else None,
        "threads": a.threads if a.local_service else None,
        "nproc": os.cpu_count(),
        "command": fmt_cmd([sys.argv[0]] + sys.argv[1:]),
        "rungs": {},
    }
    write_json(os.path.join(out, "manifest.json"), manifest)

    service = None
    submitted = []
    env = None

    def on_signal(signum, _frame):
        raise LadderError(f"stopped by signal {signum}")

    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    ok = False
    try:
        service, env, manifest["server"] = connect(a, bins)

        # 2. Submit every rung up front, so the workers never idle between rungs.
        for r in lad["rungs"]:
            args = [bins["riser"], "submit", case, "--seeds", str(a.seeds), "--label",
                    f"sa-{r['name']}"] + set_args(common + r["set"]) + ["--json"]
            resp = parse_json(run_cmd(args, f"rung {r['name']}: submitting", env=env),
                              f"rung {r['name']}: riser submit")
            ens = resp["ensemble_id"]
            submitted.append(ens)
            manifest["rungs"][r["name"]] = {"ensemble_id": ens, "run_ids": resp["run_ids"],
                                           "submit": fmt_cmd(args), "state": "submitted"}
            log(f"rung {r['name']}: {ens} ({len(resp['run_ids'])} runs)")
        write_json(os.path.join(out, "manifest.json"), manifest)

        # 3. Wait for each, then store its results.
        for r in lad["rungs"]:
            name, info = r["name"], manifest["rungs"][r["name"]]
            ens, rdir = info["ensemble_id"], os.path.join(out, "rungs", r["name"])
            t0 = time.time()
            args = [bins["riser"], "watch", ens, "--interval-ms", "2000"]
            if a.max_wait > 0:
                args += ["--max-wait", str(a.max_wait)]
            try:
                run_cmd(args, f"rung {name}: waiting for {ens}", env=env,
                        stdout_path=os.path.join(rdir, "watch.log"))
            except LadderError as e:
                raise LadderError(f"{e}\n{failed_runs(bins, ens, env)}"
                                  + (service_note(service) if service else ""))
            if service:
                service.check_alive(f"rung {name}")
            log(f"rung {name}: {ens} done after {time.time() - t0:.0f} s of waiting")
            q = lambda *x: [bins["riser"]] + list(x)  # noqa: E731
            run_cmd(q("download", ens, "-o", os.path.join(rdir, "ensemble.h5")),
                    f"rung {name}: downloading the ensemble average", env=env)
            runs = parse_json(run_cmd(q("runs", "--ensemble", ens, "--json"),
                                      f"rung {name}: listing runs", env=env), f"rung {name}: runs")
            write_json(os.path.join(rdir, "runs.json"), runs)
            for run in runs.get("runs", []):
                rid = run["run_id"]
                run_cmd(q("download", rid, "-o", os.path.join(rdir, f"{rid}.h5")),
                        f"rung {name}: downloading {rid}", env=env)
            metrics = parse_json(run_cmd(q("metrics", ens, "--json"), f"rung {name}: metrics",
                                         env=env), f"rung {name}: riser metrics")
            write_json(os.path.join(rdir, "metrics.json"), metrics)
            stats = parse_json(run_cmd(q("ensemble", ens, "--json"), f"rung {name}: ensemble stats",
                                       env=env), f"rung {name}: riser ensemble")
            write_json(os.path.join(rdir, "ensemble.json"), stats)
            info["state"] = "done"
            info["end_s"] = end_time_from_case(stats.get("ensemble", {}).get("case_textproto", ""))
            write_json(os.path.join(out, "manifest.json"), manifest)
        ok = True
    except LadderError:
        if not a.local_service and env is not None:  # a shared server: give the queue back
            for ens in submitted:
                subprocess.run([bins["riser"], "cancel", ens], env=env, capture_output=True)
        raise
    finally:
        if service:
            service.stop()
            log("local service stopped")
        for s, h in old_handlers.items():
            signal.signal(s, h)
        manifest["finished_utc"] = datetime.datetime.now(datetime.timezone.utc).strftime(
            "%Y-%m-%dT%H:%M:%SZ")
        manifest["complete"] = ok
        write_json(os.path.join(out, "manifest.json"), manifest)
    log(f"stored results in {out}; next: {sys.argv[0]} analyze {a.out}")
    return 0


def failed_runs(bins, ens, env):
    p = subprocess.run([bins["riser"], "runs", "--ensemble", ens, "--json"], env=env,
                       capture_output=True, text=True)
    if p.returncode != 0:
        return f"(riser runs --ensemble {ens} failed: {p.stderr.strip()})"
    try:
        runs = json.loads(p.stdout).get("runs", [])
    except ValueError:
        return ""
    lines = [f"{r['run_id']}: {r.get('state')} {r.get('error', '')}".strip() for r in runs
             if r.get("state") != "SUCCEEDED"]
    return "runs not succeeded:\n" + "\n".join(lines) if lines else ""


def service_note(service):
    return f"\nlocal service logs: {os.path.join(service.dir, 'logs')}"


def resolve_bins(a):
    bdir = os.path.abspath(a.bin_dir)
    bins = {"riser": a.riser or os.path.join(bdir, "client", "riser"),
            "riser-server": a.server_bin or os.path.join(bdir, "server", "riser-server"),
            "riser-worker": a.worker_bin or os.path.join(bdir, "worker", "riser-worker")}
    need = ["riser"] + (["riser-server", "riser-worker"] if a.local_service else [])
    for k in need:
        if not os.access(bins[k], os.X_OK):
            raise LadderError(f"{k}: {bins[k]} is not an executable (build it, or give --bin-dir)")
    return bins


def write_json(path, obj):
    tmp = path + ".partial"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------- analysis

def bilinear(xs, ys, f, xt, yt):
    """f (len(ys) x len(xs), cell centres xs, ys) at the points xt x yt: linear along x in each
    row, then along y in each column (separable bilinear); targets beyond the outermost source
    centres take the edge value (np.interp clamps), i.e. half a source cell at each wall."""
    import numpy as np
    g = np.empty((len(ys), len(xt)))
    for j in range(len(ys)):
        g[j] = np.interp(xt, xs, f[j])
    h = np.empty((len(yt), len(xt)))
    for i in range(len(xt)):
        h[:, i] = np.interp(yt, ys, g[:, i])
    return h


def rel_l2(a, b):
    """||a - b||_2 / ||b||_2 (uniform cells: the plain sum is the area-weighted one)."""
    import numpy as np
    nb = float(np.sqrt(np.sum(b * b)))
    return float(np.sqrt(np.sum((a - b) ** 2))) / nb if nb > 0 else float("nan")


def upper_rows(y):
    """Rows of the upper two thirds: cell centres at or above a third of the height."""
    import numpy as np
    dy = (y[-1] - y[0]) / (len(y) - 1) if len(y) > 1 else 2 * y[0]
    height = y[-1] + dy / 2
    return np.nonzero(y >= height / 3.0)[0]


def read_field(path, name="eps_s"):
    import h5py
    import numpy as np
    with h5py.File(path, "r") as f:
        x = np.asarray(f["grid/x"][()], float)
        y = np.asarray(f["grid/y"][()], float)
        mean = np.asarray(f[f"mean/{name}"][()], float)
        std = np.asarray(f[f"std/{name}"][()], float) if f"std/{name}" in f else None
        n = int(f.attrs["n"]) if "n" in f.attrs else 1
    if mean.shape != (len(y), len(x)):
        raise LadderError(f"{path}: /mean/{name} is {mean.shape}, the grid {len(y)} x {len(x)}")
    return {"x": x, "y": y, "mean": mean, "std": std, "n": n, "path": path}


def extent(v):
    d = (v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else 2 * v[0]
    return v[0] - d / 2, v[-1] + d / 2


def same_domain(a, b):
    """Both grids cover the same rectangle (to 0.1% of its size)."""
    for k in ("x", "y"):
        (a0, a1), (b0, b1) = extent(a[k]), extent(b[k])
        tol = 1e-3 * abs(b1 - b0)
        if abs(a1 - b1) > tol or abs(a0 - b0) > tol:
            return False
    return True


def on_ref_grid(field, ref, arr):
    import numpy as np
    if len(field["x"]) == len(ref["x"]) and len(field["y"]) == len(ref["y"]) and \
            np.allclose(field["x"], ref["x"]) and np.allclose(field["y"], ref["y"]):
        return arr
    return bilinear(field["x"], field["y"], arr, ref["x"], ref["y"])


def field_errors(rung, ref):
    """Relative L2 errors of the rung's ensemble-mean eps_s against the reference's, over the whole
    field and for the lateral profile (row mean over the upper two thirds), plus the noise floor of
    the field error: the expected relative L2 norm of the difference of two independent ensemble
    means of an unbiased rung, sqrt(sum over cells (s_r^2/n_r + s_ref^2/n_ref)) / ||ref||, with the
    sample standard deviations s of the ensemble files' /std band."""
    import numpy as np
    if not same_domain(rung, ref):
        raise LadderError(f"{rung['path']}: its domain {extent(rung['x'])} x {extent(rung['y'])} is "
                          f"not the reference's {extent(ref['x'])} x {extent(ref['y'])}")
    f = on_ref_grid(rung, ref, rung["mean"])
    rows = upper_rows(ref["y"])
    out = {"eps_err": rel_l2(f, ref["mean"]),
           "profile_err": rel_l2(f[rows].mean(axis=0), ref["mean"][rows].mean(axis=0))}
    if rung["std"] is not None and ref["std"] is not None and rung["n"] >= 2 and ref["n"] >= 2:
        var = on_ref_grid(rung, ref, rung["std"] ** 2) / rung["n"] + ref["std"] ** 2 / ref["n"]
        out["eps_noise"] = float(np.sqrt(np.sum(var))) / float(np.sqrt(np.sum(ref["mean"] ** 2)))
    else:
        out["eps_noise"] = float("nan")
    return out


def profile_of_runs(paths, ref):
    """Lateral profiles (upper two thirds, on the reference grid) of each single run."""
    import numpy as np
    rows = upper_rows(ref["y"])
    profs = []
    for p in paths:
        fl = read_field(p)
        profs.append(on_ref_grid(fl, ref, fl["mean"])[rows].mean(axis=0))
    return np.array(profs)


def profile_noise(rung_profiles, ref_profiles, ref_profile):
    """Noise floor of the profile error, as for the field but with the profiles' sample variance
    over the runs: sqrt(sum_x (s_r^2/n_r + s_ref^2/n_ref)) / ||ref profile||."""
    import numpy as np
    if len(rung_profiles) < 2 or len(ref_profiles) < 2:
        return float("nan")
    var = rung_profiles.var(axis=0, ddof=1) / len(rung_profiles) + \
        ref_profiles.var(axis=0, ddof=1) / len(ref_profiles)
    return float(np.sqrt(np.sum(var))) / float(np.sqrt(np.sum(ref_profile ** 2)))


def loading_of_runs(paths):
    """The solids loading of each run: real particles per unit area of the plane, /mean/parcels
    (time-mean parcels per cell) x real_per_parcel (from the run's case_textproto) / cell area
    [1/m^2]. Unlike eps_s it is linear in the parcel count, so neither the cell size nor the parcel
    weight changes it at equal physics (eps_s of the MONOLAYER Eq. 29 is convex in it).
    Returns the grid of the first run and the stack of fields, or None without /mean/parcels."""
    import h5py
    import numpy as np
    fields, grid = [], None
    for p in paths:
        with h5py.File(p, "r") as f:
            if "mean/parcels" not in f:
                return None
            x, y = np.asarray(f["grid/x"][()], float), np.asarray(f["grid/y"][()], float)
            text = f.attrs.get("case_textproto", b"")
            text = text.decode() if isinstance(text, (bytes, np.bytes_)) else str(text)
            m = re.search(r"\breal_per_parcel:\s*([0-9.eE+-]+)", text)
            if not m:
                raise LadderError(f"{p}: no parcels.real_per_parcel in its case_textproto")
            (x0, x1), (y0, y1) = extent(x), extent(y)
            area = (x1 - x0) / len(x) * (y1 - y0) / len(y)
            fields.append(np.asarray(f["mean/parcels"][()], float) * float(m.group(1)) / area)
            grid = grid or {"x": x, "y": y}
    if not fields:
        return None
    return grid, np.array(fields)


def loading_errors(rung_runs, ref_runs):
    """Relative L2 error of the rung's run-mean loading against the reference's (on the reference
    grid, bilinear) and its noise floor from the runs' sample variances, as for eps_s."""
    import numpy as np
    nan = float("nan")
    a, b = loading_of_runs(rung_runs), loading_of_runs(ref_runs)
    if a is None or b is None:
        return nan, nan
    (ga, fa), (gb, fb) = a, b
    ref = {"x": gb["x"], "y": gb["y"]}
    rung = {"x": ga["x"], "y": ga["y"]}
    ma, mb = on_ref_grid(rung, ref, fa.mean(axis=0)), fb.mean(axis=0)
    err = rel_l2(ma, mb)
    if len(fa) < 2 or len(fb) < 2:
        return err, nan
    var = on_ref_grid(rung, ref, fa.var(axis=0, ddof=1)) / len(fa) + fb.var(axis=0, ddof=1) / len(fb)
    return err, float(np.sqrt(np.sum(var))) / float(np.sqrt(np.sum(mb ** 2)))


def metric_table(metrics_json):
    """{(probe, metric): [values over runs]} and {run-level metric: [values]} from QueryMetrics
    JSON rows."""
    probe, run = {}, {}
    for row in metrics_json.get("rows", []):
        v = float(row["value"])
        if row.get("probe", ""):
            probe.setdefault((row["probe"], row["metric"]), []).append(v)
        else:
            run.setdefault(row["metric"], []).append(v)
    return probe, run


def mean_sd(vals):
    n = len(vals)
    m = sum(vals) / n
    sd = math.sqrt(sum((v - m) ** 2 for v in vals) / (n - 1)) if n > 1 else float("nan")
    return m, sd, n


def cluster_errors(rung_probe, ref_probe, metrics=CLUSTER_METRICS):
    """Mean over probes and the given metrics of |mean_r - mean_ref| / |mean_ref| (pairs whose
    reference mean is 0, e.g. no cluster at that probe, are left out and counted), and its noise
    floor: the same mean of sqrt(2/pi) sqrt(s_r^2/n_r + s_ref^2/n_ref) / |mean_ref|, the expected
    absolute difference of two independent ensemble means of normal per-seed values."""
    errs, noise, skipped = [], [], 0
    for (probe, metric), ref_vals in sorted(ref_probe.items()):
        if metric not in metrics:
            continue
        if (probe, metric) not in rung_probe:
            raise LadderError(f"metric {metric} of probe {probe} is missing in the rung's rows")
        mr, sr, nr = mean_sd(rung_probe[(probe, metric)])
        m0, s0, n0 = mean_sd(ref_vals)
        if m0 == 0:
            skipped += 1
            continue
        errs.append(abs(mr - m0) / abs(m0))
        if nr >= 2 and n0 >= 2:
            noise.append(math.sqrt(2 / math.pi) * math.sqrt(sr ** 2 / nr + s0 ** 2 / n0) / abs(m0))
    nan = float("nan")
    return {"err": sum(errs) / len(errs) if errs else nan,
            "noise": sum(noise) / len(noise) if noise and len(noise) == len(errs) else nan,
            "pairs": len(errs), "skipped": skipped}


def pareto(points):
    """Indices of the non-dominated points (cost, error): a point is dominated when another has
    cost <= and error <= with one of them strictly lower. Points with a NaN are never on the front
    and dominate nothing."""
    front = []
    for i, (c, e) in enumerate(points):
        if math.isnan(c) or math.isnan(e):
            continue
        dominated = any(j != i and not (math.isnan(c2) or math.isnan(e2)) and c2 <= c and e2 <= e
                        and (c2 < c or e2 < e) for j, (c2, e2) in enumerate(points))
        if not dominated:
            front.append(i)
    return front


def analyze_dir(out, quick_max_error=0.3, noise_factor=2.0, draw=True, baseline="default"):
    """Reads OUT's stored results and writes results.csv, table.md, summary.json, pareto.png.
    With a rung named `baseline` (default: "default", the case as written) each rung's eps_s
    field, loading and cluster errors against that rung are reported too (`*_vs_base`): on one
    grid they isolate a sub-model's effect from the grid's. Returns the per-rung result dicts."""
    mpath = os.path.join(out, "manifest.json")
    try:
        with open(mpath) as f:
            man = json.load(f)
    except (OSError, ValueError) as e:
        raise LadderError(f"{mpath}: cannot read the stored results' manifest: {e}")
    ladder = man["ladder"]
    refname = man["reference"]
    missing = [r["name"] for r in ladder if man["rungs"].get(r["name"], {}).get("state") != "done"]
    if missing:
        raise LadderError(f"{out}: rungs without stored results: {', '.join(missing)} "
                          f"(their run did not finish; rerun `speed_accuracy.py run`)")

    def rdir(name):
        return os.path.join(out, "rungs", name)

    def load_rung(name):
        d = rdir(name)
        with open(os.path.join(d, "metrics.json")) as f:
            probe, runlevel = metric_table(json.load(f))
        runs = sorted((p for p in os.listdir(d) if re.match(r"^run-\d+\.h5$", p)),
                      key=lambda s: int(s[4:-3]))
        return {"field": read_field(os.path.join(d, "ensemble.h5")), "probe": probe,
                "run": runlevel, "runs": [os.path.join(d, p) for p in runs]}

    data = {r["name"]: load_rung(r["name"]) for r in ladder}
    ref = data[refname]
    ref_profiles = profile_of_runs(ref["runs"], ref["field"])
    rows_up = upper_rows(ref["field"]["y"])
    ref_profile = ref["field"]["mean"][rows_up].mean(axis=0)
    results = []
    for r in ladder:
        name, d = r["name"], data[r["name"]]
        if "wall_time_s" not in d["run"]:
            raise LadderError(f"rung {name}: no wall_time_s rows in {rdir(name)}/metrics.json")
        wall, wall_sd, n = mean_sd(d["run"]["wall_time_s"])
        steps = mean_sd(d["run"]["steps"])[0] if "steps" in d["run"] else float("nan")
        end_s = float(man["rungs"][name].get("end_s", float("nan")))
        fe = field_errors(d["field"], ref["field"])
        profs = profile_of_runs(d["runs"], ref["field"]) if name != refname else ref_profiles
        load_err, load_noise = loading_errors(d["runs"], ref["runs"])
        try:
            ce = cluster_errors(d["probe"], ref["probe"])
            extra = {m: cluster_errors(d["probe"], ref["probe"], metrics=(m,))["err"]
                     for m in EXTRA_METRICS}
            per_metric = {m: cluster_errors(d["probe"], ref["probe"], metrics=(m,))["err"]
                          for m in CLUSTER_METRICS}
        except LadderError as e:
            raise LadderError(f"rung {name} ({rdir(name)}/metrics.json): {e}")
        results.append({
            "rung": name, "overrides": " ".join(r["set"]) or "(case as written)",
            "note": r.get("note", ""), "seeds": n, "ensemble_id": man["rungs"][name]["ensemble_id"],
            "wall_s": wall, "wall_sd_s": wall_sd, "steps": steps,
            "sim_s_per_wall_s": end_s / wall if wall > 0 else float("nan"),
            "eps_err": fe["eps_err"], "eps_noise": fe["eps_noise"],
            "profile_err": fe["profile_err"],
            "profile_noise": profile_noise(profs, ref_profiles, ref_profile),
            "load_err": load_err, "load_noise": load_noise,
            "cluster_err": ce["err"], "cluster_noise": ce["noise"],
            "cluster_pairs": ce["pairs"], "cluster_skipped": ce["skipped"],
            "tf_err": per_metric["time_fraction"], "freq_err": per_metric["frequency_hz"],
            "eps_in_cluster_err": extra["mean_eps_s_in_cluster"],
        })
        x = results[-1]
        nan = float("nan")
        x["eps_err_vs_base"] = x["eps_noise_vs_base"] = nan
        x["profile_err_vs_base"] = x["profile_noise_vs_base"] = nan
        x["load_err_vs_base"] = x["load_noise_vs_base"] = nan
        x["cluster_err_vs_base"] = x["cluster_noise_vs_base"] = nan
        if baseline in data:
            b = data[baseline]
            fb = field_errors(d["field"], b["field"])
            x["eps_err_vs_base"], x["eps_noise_vs_base"] = fb["eps_err"], fb["eps_noise"]
            x["profile_err_vs_base"] = fb["profile_err"]
            rows_b = upper_rows(b["field"]["y"])
            x["profile_noise_vs_base"] = profile_noise(
                profile_of_runs(d["runs"], b["field"]), profile_of_runs(b["runs"], b["field"]),
                b["field"]["mean"][rows_b].mean(axis=0))
            x["load_err_vs_base"], x["load_noise_vs_base"] = loading_errors(d["runs"], b["runs"])
            cb = cluster_errors(d["probe"], b["probe"])
            x["cluster_err_vs_base"], x["cluster_noise_vs_base"] = cb["err"], cb["noise"]
    for key, col in (("eps_err", "pareto_eps"), ("cluster_err", "pareto_cluster"),
                     ("load_err", "pareto_load"), ("profile_err", "pareto_profile")):
        front = set(pareto([(x["wall_s"], x[key]) for x in results]))
        for i, x in enumerate(results):
            x[col] = i in front
    picks = {f: choose(results, refname, quick_max_error, noise_factor, f)
             for f in ("profile", "eps", "load")}

    write_csv(os.path.join(out, "results.csv"), results)
    write_table(os.path.join(out, "table.md"), results, man, picks, quick_max_error, noise_factor,
                baseline if baseline in data else None)
    write_json(os.path.join(out, "summary.json"), {
        "reference": refname, "seeds": man["seeds"], "common": man["common"], "case": man["case"],
        "picks": picks, "quick_max_error": quick_max_error, "study_noise_factor": noise_factor,
        "results": results})
    if draw:
        draw_chart(os.path.join(out, "pareto.png"), results, refname, man)
    return results


def choose(results, refname, quick_max_error, noise_factor, field="eps"):
    """The user's picks, by stated rules (docs/speed_accuracy.md), on a field measure (`eps`: the
    eps_s field error, `load`: the solids-loading error):
    reference: the reference rung;
    study: the cheapest rung whose field error and cluster error are both within noise_factor x
      their noise floors (indistinguishable from the reference at this seed count);
    quick look: the cheapest rung on that field's Pareto front with field error <= quick_max_error."""
    by_cost = sorted(results, key=lambda x: x["wall_s"])
    ek, nk, pk = f"{field}_err", f"{field}_noise", f"pareto_{field}"

    def within(x, e, nz):
        return not math.isnan(x[nz]) and x[e] <= noise_factor * x[nz]

    if all(math.isnan(x[ek]) for x in results):
        return {"quick_look": None, "study": None, "reference": refname}
    study = next((x["rung"] for x in by_cost if x["rung"] == refname or
                  (within(x, ek, nk) and
                   (math.isnan(x["cluster_err"]) or within(x, "cluster_err", "cluster_noise")))),
                 refname)
    quick = next((x["rung"] for x in by_cost if x[pk] and x[ek] <= quick_max_error), study)
    return {"quick_look": quick, "study": study, "reference": refname}


def fmt(v, spec=".3g"):
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


CSV_COLS = ["rung", "overrides", "seeds", "ensemble_id", "wall_s", "wall_sd_s", "steps",
            "sim_s_per_wall_s", "eps_err", "eps_noise", "profile_err", "profile_noise",
            "load_err", "load_noise", "cluster_err", "cluster_noise", "cluster_pairs",
            "cluster_skipped", "tf_err", "freq_err", "eps_in_cluster_err", "pareto_eps",
            "pareto_cluster", "pareto_load", "pareto_profile", "eps_err_vs_base", "eps_noise_vs_base",
            "profile_err_vs_base", "profile_noise_vs_base",
            "load_err_vs_base", "load_noise_vs_base", "cluster_err_vs_base",
            "cluster_noise_vs_base", "note"]


def write_csv(path, results):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLS)
        for x in results:
            w.writerow([repr(x[c]) if isinstance(x[c], float) else x[c] for c in CSV_COLS])


def write_table(path, results, man, picks, quick_max_error, noise_factor, baseline=None):
    refname = man["reference"]
    lines = [f"Case `{man['case']}`, common overrides `{' '.join(man['common']) or '(none)'}`, "
             f"{man['seeds']} seed(s) per rung, reference rung `{refname}`; "
             f"{man.get('workers') or '?'} worker(s) x {man.get('threads') or '?'} thread(s) on "
             f"{man.get('nproc')} cores; started {man.get('started_utc', '?')}.",
             "",
             "| rung | overrides | cost: wall s/run | sim s per wall s | eps_s field error (noise) | "
             "profile error (noise) | loading error (noise) | cluster error (noise) | "
             "Pareto: profile / field / loading / cluster |",
             "|---|---|---|---|---|---|---|---|---|"]

    def yes(v):
        return "**yes**" if v else "no"

    for x in sorted(results, key=lambda x: x["wall_s"]):
        lines.append(
            f"| {x['rung']} | `{x['overrides']}` | {fmt(x['wall_s'], '.1f')} ± {fmt(x['wall_sd_s'], '.1f')} "
            f"| {fmt(x['sim_s_per_wall_s'], '.3f')} | {fmt(x['eps_err'])} ({fmt(x['eps_noise'])}) "
            f"| {fmt(x['profile_err'])} ({fmt(x['profile_noise'])}) "
            f"| {fmt(x['load_err'])} ({fmt(x['load_noise'])}) "
            f"| {fmt(x['cluster_err'])} ({fmt(x['cluster_noise'])}) "
            f"| {yes(x['pareto_profile'])} / {yes(x['pareto_eps'])} / {yes(x['pareto_load'])} "
            f"/ {yes(x['pareto_cluster'])} |")
    lines += ["",
              "Errors are relative to the reference rung's ensemble mean; the noise in brackets is "
              "the error an unbiased rung would show from seed noise alone "
              "(docs/speed_accuracy.md); for the reference row it is what a repeat with other "
              "seeds would show.",
              ""]
    for field, what in (("profile", "eps_s profile"), ("eps", "eps_s field"),
                        ("load", "solids loading")):
        p = picks[field]
        if p["study"] is None:
            continue
        lines.append(f"Picks on the {what} error: quick look **{p['quick_look']}** (cheapest "
                     f"Pareto rung with error <= {quick_max_error:g}); study **{p['study']}** "
                     f"(cheapest rung with it and the cluster error <= {noise_factor:g} x their "
                     f"noise floors); reference **{p['reference']}**.")
    if baseline:
        lines += ["", f"Against the rung `{baseline}` instead of the reference (same measures; on "
                      f"one grid this isolates a sub-model's effect from the grid's):", "",
                  f"| rung | eps_s field error vs {baseline} (noise) | profile error (noise) | "
                  f"loading error (noise) | cluster error (noise) |", "|---|---|---|---|---|"]
        for x in sorted(results, key=lambda x: x["wall_s"]):
            if x["rung"] == baseline:
                continue
            lines.append(f"| {x['rung']} | {fmt(x['eps_err_vs_base'])} ({fmt(x['eps_noise_vs_base'])}) "
                         f"| {fmt(x['profile_err_vs_base'])} ({fmt(x['profile_noise_vs_base'])}) "
                         f"| {fmt(x['load_err_vs_base'])} ({fmt(x['load_noise_vs_base'])}) "
                         f"| {fmt(x['cluster_err_vs_base'])} ({fmt(x['cluster_noise_vs_base'])}) |")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def place_labels(ax, items, xlo, xhi, top):
    """Labels next to the points, each at the candidate offset that overlaps the labels already
    placed and the points least (boxes estimated in axes fractions)."""
    def frac(c, e):
        return (math.log(c) - math.log(xlo)) / (math.log(xhi) - math.log(xlo)), e / top if top else 0
    cands = [(0.012, 0.02, "left"), (0.012, -0.055, "left"), (-0.012, 0.02, "right"),
             (-0.012, -0.055, "right"), (0.012, 0.065, "left"), (-0.012, 0.065, "right"),
             (0.012, -0.1, "left"), (-0.012, -0.1, "right")]
    boxes, points = [], [frac(c, e) for _, c, e in items]
    h = 0.04

    def overlap(b1, b2):
        return max(0, min(b1[2], b2[2]) - max(b1[0], b2[0])) * max(0, min(b1[3], b2[3]) - max(b1[1], b2[1]))

    for name, c, e in sorted(items, key=lambda t: (t[1], t[2])):
        fx, fy = frac(c, e)
        w = 0.0105 * len(name)
        best = None
        for dx, dy, ha in cands:
            x0 = fx + dx if ha == "left" else fx + dx - w
            b = (x0, fy + dy, x0 + w, fy + dy + h)
            cost = sum(overlap(b, o) for o in boxes) + \
                sum(overlap(b, (px - 0.008, py - 0.015, px + 0.008, py + 0.015)) for px, py in points)
            cost += 1.0 * max(0, -b[0]) + max(0, b[2] - 1) + max(0, -b[1]) + max(0, b[3] - 1)
            if best is None or cost < best[0] - 1e-12:
                best = (cost, b, dx, dy, ha)
        _, b, dx, dy, ha = best
        boxes.append(b)
        ax.annotate(name, (c, e), xycoords="data", xytext=(fx + dx, fy + dy + 0.008),
                    textcoords="axes fraction", fontsize=8, ha=ha, va="bottom",
                    arrowprops=dict(arrowstyle="-", color="0.5", lw=0.5, shrinkA=0, shrinkB=3))


def draw_chart(path, results, refname, man):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker  # noqa: F401
    panels = [("profile_err", "profile_noise", "pareto_profile",
               "lateral eps_s profile (upper two thirds): relative L2 error"),
              ("eps_err", "eps_noise", "pareto_eps", "time-mean eps_s field: relative L2 error"),
              ("load_err", "load_noise", "pareto_load",
               "time-mean solids loading (particles/m²): relative L2 error"),
              ("cluster_err", "cluster_noise", "pareto_cluster",
               "cluster time fraction & frequency: mean relative error")]
    if all(math.isnan(x["load_err"]) for x in results):
        panels.pop(2)
    ncol = 2
    nrow = (len(panels) + 1) // 2
    fig, axes = plt.subplots(nrow, ncol, figsize=(13.0, 4.8 * nrow), squeeze=False)
    axes = axes.ravel()
    for ax in axes[len(panels):]:
        ax.axis("off")
    ref = next(x for x in results if x["rung"] == refname)
    for ax, (ek, nk, pk, title) in zip(axes, panels):
        pts = [x for x in results if not math.isnan(x[ek])]
        if not pts:
            ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center")
            continue
        floor = ref[nk]
        if not math.isnan(floor):
            ax.axhspan(0, floor, color="0.85", zorder=0,
                       label=f"seed noise of the reference ({floor:.3g})")
        for x in pts:
            if not math.isnan(x[nk]) and x["rung"] != refname:
                ax.plot([x["wall_s"]] * 2, [0, x[nk]], color="0.6", lw=3, alpha=0.5, zorder=1)
        front = sorted((x for x in pts if x[pk]), key=lambda x: x["wall_s"])
        ax.step([x["wall_s"] for x in front], [x[ek] for x in front], where="post",
                color="tab:red", lw=1.5, zorder=2, label="Pareto front")
        for x in pts:
            ax.plot(x["wall_s"], x[ek], "o", ms=7, zorder=3,
                    color="tab:red" if x[pk] else "tab:blue",
                    mfc="tab:red" if x[pk] else "white")
        ax.set_xscale("log")
        lo, hi = min(x["wall_s"] for x in pts), max(x["wall_s"] for x in pts)
        ax.set_xlim(lo / 1.4, hi * 1.8)
        top = 1.12 * max(max(x[ek] for x in pts),
                         max((x[nk] for x in pts if not math.isnan(x[nk])), default=0))
        place_labels(ax, [(x["rung"], x["wall_s"], x[ek]) for x in pts], lo / 1.4, hi * 1.8, top)
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(
            lambda v, _: f"{v:g}" if f"{v:.0e}"[0] in "25" else ""))
        ax.set_ylim(bottom=0, top=top)
        ax.set_xlabel("cost: wall time per run [s] (log)")
        ax.set_ylabel("error against the reference")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    title = (f"speed against accuracy: {os.path.basename(man['case'])} "
             f"({' '.join(man['common']) or 'as written'}), {man['seeds']} seeds per rung, "
             f"reference rung '{refname}'; grey bars: each rung's noise floor")
    fig.suptitle("\n".join(textwrap.wrap(title, 150)), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_analyze(a):
    results = analyze_dir(os.path.abspath(a.out), a.quick_max_error, a.study_noise_factor,
                          baseline=a.baseline)
    with open(os.path.join(a.out, "table.md")) as f:
        sys.stdout.write(f.read())
    log(f"{len(results)} rungs: {os.path.join(a.out, 'results.csv')}, table.md, pareto.png")
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the ladder through the service and store the results")
    r.add_argument("--case", default=DEFAULT_CASE, help="base case (default cases/riser_demo.textproto)")
    r.add_argument("--ladder", help="ladder JSON (default: the built-in ladder, see `ladder`)")
    r.add_argument("--set", action="append", metavar="PATH=VALUE",
                   help="override applied to every rung (before the rung's own), repeatable")
    r.add_argument("--seeds", type=int, default=3, help="seeds per rung (default 3; >= 2 for noise)")
    r.add_argument("--out", required=True, help="folder for the stored results")
    add_service_arguments(r, "a rung")
    an = sub.add_parser("analyze", help="errors, noise, Pareto front, table and chart from OUT")
    an.add_argument("out")
    an.add_argument("--baseline", default="default",
                    help="also report errors against this rung (default: 'default', if present)")
    an.add_argument("--quick-max-error", type=float, default=0.3,
                    help="largest eps_s field error of the quick-look pick (default 0.3)")
    an.add_argument("--study-noise-factor", type=float, default=2.0,
                    help="the study pick's errors must be within this many noise floors (default 2)")
    sub.add_parser("ladder", help="print the built-in ladder as JSON")
    a = p.parse_args(argv)
    try:
        if a.cmd == "run":
            return cmd_run(a)
        if a.cmd == "analyze":
            return cmd_analyze(a)
        json.dump(DEFAULT_LADDER, sys.stdout, indent=1)
        print()
        return 0
    except LadderError as e:
        print(f"speed_accuracy: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
