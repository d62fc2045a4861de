#!/usr/bin/env bash
# Set-up and build: installs missing packages, configures and builds into ./build (or $VQM_BUILD_DIR).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${VQM_BUILD_DIR:-$root/build}"
bash "$root/scripts/setup.sh"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE="${VQM_BUILD_TYPE:-RelWithDebInfo}" ${VQM_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j"$(nproc)"
