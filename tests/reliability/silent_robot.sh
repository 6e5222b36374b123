#!/usr/bin/env bash
# A robot goes silent for 10 s (radio blackout) while it keeps driving, then comes back.
# Usage: silent_robot.sh BIN_DIR REPO OUT_DIR
set -euo pipefail
bin="$1" repo="$2" out="$3"
export CYCLONEDDS_URI="file://$repo/deploy/loopback.xml"
export TSDSLAM_DDS_TAG="silent-$$-$RANDOM"
mkdir -p "$out"
"$bin/tsdslam-server" --output-dir "$out" --duration 3600 > "$out/server.log" 2>&1 &
server=$!
epoch=$(python3 -c 'import time; print(f"{time.time() + 3.0:.3f}")')
"$bin/tsdslam-robot" --id r1 --sim "$repo/deploy/worlds/demo-office.yaml" --robot r1 --epoch "$epoch" \
  --duration 40 --silence-at 15 --silence-for 10 --quiet --trajectory "$out/r1.client.tum" \
  --ground-truth "$out/r1.gt.tum" > "$out/r1.log" 2>&1
kill -INT $server
wait $server
