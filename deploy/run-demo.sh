#!/usr/bin/env bash
# The main job: installs dependencies (idempotent), builds if needed, runs the default demo.
# Today the demo validates the demo riser case and prints its derived quantities; it grows into the
# full demo (a server, workers and an ensemble) as the solver and service land.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/deploy/install-deps.sh"
bash "$root/deploy/build.sh" "$root/build"
echo
"$root/build/client/riser" validate "$root/cases/riser_demo.textproto"
