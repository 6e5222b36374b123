#!/usr/bin/env bash
# Kills tsdslam-server with SIGKILL in the middle of a simulated run and restarts it with
# --resume (or, with --no-resume, afresh: no map, no robots, which the robots' refreshed announces
# then place where they are); the robots keep driving, none of them restarted. Writes
# OUT/restart_s (scenario time of the restart), each robot's printed poses (OUT/NAME.log:
# "... t STAMP ... state S ...") and received poses (OUT/NAME.client.tum).
# Usage: crash_resume.sh BIN_DIR REPO OUT_DIR [--no-resume] [ROBOT...]   (robots of demo-office.yaml; default r1)
set -euo pipefail
bin="$1" repo="$2" out="$3"
shift 3
resume=(--resume "$out")
if [ "${1:-}" = "--no-resume" ]; then resume=(); shift; fi
robots=("${@:-r1}")
export CYCLONEDDS_URI="file://$repo/deploy/loopback.xml"
export TSDSLAM_DDS_TAG="crash-$$-$RANDOM"
mkdir -p "$out"
printf 'server:\n  snapshot_interval_s: 2\n' > "$out/server.yaml"
scenario="$repo/deploy/worlds/demo-office.yaml"
"$bin/tsdslam-server" --config "$out/server.yaml" --output-dir "$out" --duration 3600 > "$out/server1.log" 2>&1 &
server=$!
epoch=$(python3 -c 'import time; print(f"{time.time() + 3.0:.3f}")')
pids=()
for r in "${robots[@]}"; do
  # TSDSLAM_ROBOT_ARGS: extra tsdslam-robot options (e.g. --reannounce-interval 0, to see the
  # fresh server place the robots at their first start poses).
  # shellcheck disable=SC2086
  "$bin/tsdslam-robot" --id "$r" ${TSDSLAM_ROBOT_ARGS:-} --sim "$scenario" --robot "$r" --epoch "$epoch" --duration 40 --wait-server 30 \
    --trajectory "$out/$r.client.tum" --ground-truth "$out/$r.gt.tum" > "$out/$r.log" 2>&1 &
  pids+=($!)
done
sleep 23   # scenario time ~20 s
kill -KILL $server
wait $server || true
cp "$out/snapshot.tsdsnap" "$out/snapshot-at-crash.tsdsnap"
sleep 1
python3 -c "import time; print(f'{time.time() - $epoch:.3f}')" > "$out/restart_s"
"$bin/tsdslam-server" --config "$out/server.yaml" --output-dir "$out" --duration 3600 "${resume[@]}" > "$out/server2.log" 2>&1 &
server=$!
for pid in "${pids[@]}"; do wait "$pid"; done
kill -INT $server
wait $server
[ ${#resume[@]} -gt 0 ] || exit 0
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
