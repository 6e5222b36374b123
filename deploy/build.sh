#!/usr/bin/env bash
# Configures and builds tsdslam into build/ (Release). Extra arguments go to cmake's configure.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Quiet, except for the instruction-set level it chose (TSDSLAM_CPU_LEVEL, cmake/TsdslamTargets.cmake).
cmake -S "$repo" -B "$repo/build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" | { grep "^-- tsdslam:" || true; }
cmake --build "$repo/build" --parallel "$(nproc)"
