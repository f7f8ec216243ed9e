#!/usr/bin/env bash
# Idempotent set-up for a Debian 12 machine: installs the packages the project needs
# (only those missing), configures and builds into ./build. Safe to run repeatedly.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libnlopt-cxx-dev libceres-dev libtbb-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libpagmo-dev
  libcli11-dev libsqlitecpp-dev libsqlite3-dev libcpp-httplib-dev libspdlog-dev libfmt-dev
  libvalijson-dev liburdfdom-dev
  clang-14 libclang-rt-14-dev
  libopenmpi-dev openmpi-bin
  chromium
  curl
  python3 python3-yaml
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

BUILD_DIR=${TUNER_BUILD_DIR:-build}
JOBS=${TUNER_BUILD_JOBS:-$(nproc)}
# TUNER_WITH_MPI=ON: CI (.ci/run = this script + ctest) must run the mpirun tests (cli.mpi).
# It changes nothing for `tuner run` without mpirun: MPI is initialised only when an MPI
# launcher started the process (docs/mpi.md).
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DTUNER_BUILD_TESTS=ON \
  -DTUNER_BUILD_BENCHMARKS=ON -DTUNER_WITH_MPI=ON >&2
cmake --build "$BUILD_DIR" -j "$JOBS" >&2
