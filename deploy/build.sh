#!/usr/bin/env bash
# Configures and builds tsdslam into build/ (Release). Extra arguments go to cmake's configure.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cmake -S "$repo" -B "$repo/build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$repo/build" --parallel "$(nproc)"
