#!/usr/bin/env bash
# Kills tsdslam-server with SIGKILL in the middle of a simulated run and restarts it with
# --resume; the robot keeps driving. Usage: crash_resume.sh BIN_DIR REPO OUT_DIR
set -euo pipefail
bin="$1" repo="$2" out="$3"
export CYCLONEDDS_URI="file://$repo/deploy/loopback.xml"
export TSDSLAM_DDS_TAG="crash-$$-$RANDOM"
mkdir -p "$out"
printf 'server:\n  snapshot_interval_s: 2\n' > "$out/server.yaml"
scenario="$repo/deploy/worlds/demo-office.yaml"
"$bin/tsdslam-server" --config "$out/server.yaml" --output-dir "$out" --duration 3600 > "$out/server1.log" 2>&1 &
server=$!
epoch=$(python3 -c 'import time; print(f"{time.time() + 3.0:.3f}")')
"$bin/tsdslam-robot" --id r1 --sim "$scenario" --robot r1 --epoch "$epoch" --duration 40 --quiet \
  --trajectory "$out/r1.client.tum" --ground-truth "$out/r1.gt.tum" > "$out/r1.log" 2>&1 &
robot=$!
sleep 23   # scenario time ~20 s
kill -KILL $server
wait $server || true
cp "$out/snapshot.tsdsnap" "$out/snapshot-at-crash.tsdsnap"
sleep 1
"$bin/tsdslam-server" --config "$out/server.yaml" --output-dir "$out" --duration 3600 --resume "$out" > "$out/server2.log" 2>&1 &
server=$!
wait $robot
kill -INT $server
wait $server
# A corrupted snapshot is refused.
mkdir -p "$out/corrupt"
cp "$out/snapshot-at-crash.tsdsnap" "$out/corrupt/snapshot.tsdsnap"
printf '\xff' | dd of="$out/corrupt/snapshot.tsdsnap" bs=1 seek=5000 conv=notrunc status=none
set +e
"$bin/tsdslam-server" --output-dir "$out/corrupt-out" --duration 1 --resume "$out/corrupt" > "$out/corrupt.log" 2>&1
echo "corrupt_exit=$?" > "$out/corrupt.status"
size=$(stat -c %s "$out/snapshot-at-crash.tsdsnap"); head -c $((size - 100)) "$out/snapshot-at-crash.tsdsnap" > "$out/corrupt/snapshot.tsdsnap"
"$bin/tsdslam-server" --output-dir "$out/corrupt-out" --duration 1 --resume "$out/corrupt" > "$out/truncated.log" 2>&1
echo "truncated_exit=$?" >> "$out/corrupt.status"
exit 0
