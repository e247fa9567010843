#!/usr/bin/env bash
# Builds riser and runs every test: a Release build, then the same suite under AddressSanitizer and
# UndefinedBehaviorSanitizer (set RISER_SKIP_SANITIZE=1 to skip the second pass). Tests labelled
# "long" (the demo riser run and its physics checks) run in the Release pass only: under the
# sanitizers they would take most of an hour and cover no code the other tests do not. Exits
# non-zero on any failure. The house checks (tools/check_sources.py) run first.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/deploy/install-deps.sh"

echo "== House checks (tools/check_sources.py: paths outside the repository, issue numbers,"
echo "   function length in solver/, commit subjects)"
python3 "$root/tools/check_sources.py"

echo "== Release build and tests"
bash "$root/deploy/build.sh" "$root/build"
(cd "$root/build" && ctest --output-on-failure -j"$(nproc)" --timeout 900)

if [ "${RISER_SKIP_SANITIZE:-0}" != "1" ]; then
  echo "== ASan + UBSan build and tests"
  RISER_BUILD_TYPE=RelWithDebInfo bash "$root/deploy/build.sh" "$root/build-asan" \
    -DRISER_SANITIZE=ON -DRISER_BUILD_BENCH=OFF
  (cd "$root/build-asan" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     ctest --output-on-failure -j"$(nproc)" --timeout 1800 -LE long \
       -E "${RISER_SANITIZE_EXCLUDE:-^$}")
fi
