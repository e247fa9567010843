#!/usr/bin/env bash
# Installs riser's build and test dependencies from Debian 12 packages. Idempotent: packages that are
# already present are skipped by apt, and apt-get update runs only when a package is missing.
# Usage (as root on a fresh Debian 12): bash deploy/install-deps.sh
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev
  libprotobuf-dev protobuf-compiler libgrpc++-dev protobuf-compiler-grpc
  libsqlite3-dev sqlite3 libssl-dev openssl
  libhdf5-dev hdf5-tools
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev librandom123-dev libboost-dev libfftw3-dev libspdlog-dev libfmt-dev
  libhypre-dev
  python3-numpy python3-h5py python3-pywt python3-matplotlib
)

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps.sh: must run as root (apt-get install); got uid $(id -u)" >&2
  exit 1
fi

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps.sh: all ${#PKGS[@]} packages present"
  exit 0
fi

echo "install-deps.sh: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
