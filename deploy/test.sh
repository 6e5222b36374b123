#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (unit, integration, accuracy).
# Usage: deploy/test.sh [ctest arguments, e.g. -L unit]
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$repo/deploy/setup.sh"
"$repo/deploy/build.sh"
cd "$repo/build"
ctest --output-on-failure --parallel "$(nproc)" --timeout 600 "$@"
