#!/usr/bin/env bash
# The main job: installs dependencies (idempotent), builds if needed, then runs the default demo as
# the service runs it: a riser-server and two riser-workers on loopback, the demo riser submitted
# as an ensemble over 3 seeds, watched to the end, and the ensemble's cluster metrics (mean, std,
# 95% CI over the seeds) printed; then the first run's result is downloaded and drawn with
# `riser report`. Everything lands in out/demo/ (server data, tokens, logs, result, figures).
# Set RISER_DEMO_SEEDS to change the seed count.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/deploy/install-deps.sh"
bash "$root/deploy/build.sh" "$root/build"

bin="$root/build"
out="$root/out/demo"
seeds="${RISER_DEMO_SEEDS:-3}"
rm -rf "$out"
mkdir -p "$out/tokens" "$out/logs"
umask 077
# One token per role, random, in files only this user can read.
openssl rand -hex 24 > "$out/tokens/client.token"
openssl rand -hex 24 > "$out/tokens/worker.token"
umask 022

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

echo "== checking the case"
"$bin/client/riser" validate "$root/cases/riser_demo.textproto"

echo "== starting riser-server on loopback (port picked by the OS)"
"$bin/server/riser-server" --listen 127.0.0.1:0 --port-file "$out/server.port" \
  --data "$out/server-data" \
  --client-token-file "$out/tokens/client.token" --worker-token-file "$out/tokens/worker.token" \
  > "$out/logs/server.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 100); do [ -s "$out/server.port" ] && break; sleep 0.1; done
[ -s "$out/server.port" ] || { echo "riser-server did not start; see $out/logs/server.log" >&2; exit 3; }
export RISER_SERVER="127.0.0.1:$(cat "$out/server.port")"
export RISER_TOKEN_FILE="$out/tokens/client.token"
echo "   listening on $RISER_SERVER"

echo "== starting two riser-workers (1 solver thread each)"
for w in 1 2; do
  "$bin/worker/riser-worker" --server "$RISER_SERVER" --token-file "$out/tokens/worker.token" \
    --threads 1 --worker-id "demo-worker-$w" --work-dir "$out/worker-$w" --quiet \
    > "$out/logs/worker-$w.log" 2>&1 &
  pids+=($!)
done

echo "== submitting the demo riser as an ensemble of $seeds seeds"
ens="$("$bin/client/riser" submit "$root/cases/riser_demo.textproto" --seeds "$seeds" \
        --label demo --json | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["ensemble_id"])')"
echo "   $ens"
"$bin/client/riser" watch "$ens"

echo
echo "== ensemble $ens: cluster metrics over $seeds seeds (Soong's mean + 2 sigma criterion)"
"$bin/client/riser" ensemble "$ens" --json > "$out/ensemble_stats.json"
/usr/bin/python3 - "$out/ensemble_stats.json" <<'PY'
import json, sys
stats = json.load(open(sys.argv[1]))["stats"]
cols = ["time_fraction", "frequency_hz", "null_frequency_hz", "mean_duration_s",
        "mean_eps_s_in_cluster", "dominant_hz"]
table = {}
for s in stats:
    if s["probe"] and (s["metric"] in cols or s["metric"] == "noise_dominated"):
        table.setdefault(s["probe"], {})[s["metric"]] = s
print("| probe | noise | " + " | ".join(cols) + " |")
print("|---" * (len(cols) + 2) + "|")
for probe in sorted(table):
    noise = table[probe].get("noise_dominated")
    cells = ["-" if noise is None else f"{round(noise['mean'] * noise['n'])}/{noise['n']}"]
    for c in cols:
        s = table[probe].get(c)
        cells.append("-" if s is None else
                     f"{s['mean']:.4g} [{s['ci95Low'] if 'ci95Low' in s else s['ci95_low']:.3g}, "
                     f"{s['ci95High'] if 'ci95High' in s else s['ci95_high']:.3g}] n={s['n']}")
    print(f"| {probe} | " + " | ".join(cells) + " |")
print("(mean [95% CI] over the seeds; n = runs; dominant_hz only from runs whose PSD peak is")
print(" significant. noise k/n: in k of the n runs the probe's cluster statistics are not")
print(" distinguishable from its noise null model, the signal's samples permuted: docs/analysis.md)")
PY
echo "full table: riser ensemble $ens (or $out/ensemble_stats.json)"

first="$("$bin/client/riser" runs --ensemble "$ens" --json |
         /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["runs"][0]["run_id"])')"
"$bin/client/riser" download "$first" -o "$out/riser_demo_$first.h5" > /dev/null
"$bin/client/riser" download "$ens" -o "$out/riser_demo_$ens.h5" > /dev/null
PYTHONWARNINGS=ignore::RuntimeWarning "$bin/client/riser" report "$out/riser_demo_$first.h5" -o "$out/report" > /dev/null
echo
echo "result of $first: $out/riser_demo_$first.h5; ensemble average: $out/riser_demo_$ens.h5"
echo "figures and page: $out/report/index.html; logs: $out/logs/"
