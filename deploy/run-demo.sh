#!/usr/bin/env bash
# The main job: installs dependencies (idempotent), builds if needed, then runs the default demo:
# validates the demo riser case, runs it locally (riser-worker, ~2-3 minutes on 2 cores), draws
# the report and prints the table of cluster metrics per probe. Results go to out/demo/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/deploy/install-deps.sh"
bash "$root/deploy/build.sh" "$root/build"
out="$root/out/demo"
mkdir -p "$out"
echo
"$root/build/client/riser" validate "$root/cases/riser_demo.textproto"
echo
"$root/build/worker/riser-worker" --case "$root/cases/riser_demo.textproto" --threads "$(nproc)" \
  --out "$out/riser_demo.h5"
"$root/build/client/riser" report "$out/riser_demo.h5" -o "$out/report"
echo
echo "Cluster metrics of the demo riser (Soong's mean + 2 sigma criterion, per probe):"
sed -n '/^## Cluster metrics per probe/,/^## Figures/p' "$out/report/report.md" | grep '^|'
echo
echo "result: $out/riser_demo.h5 (ParaView: $out/riser_demo.xmf)"
echo "figures and page: $out/report/index.html"
