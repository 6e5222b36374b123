#!/usr/bin/env bash
# Runs tsdslam-server and one tsdslam-robot process per simulated robot of a scenario on
# loopback, in real time, then scores every robot against its ground truth.
# Writes to DIR: map.png (shared map, trajectories drawn), map.pgm + map.yaml, NAME.tum (estimate),
# NAME.gt.tum (ground truth), NAME.client.tum (poses as the robot received them), NAME.log,
# server.log and accuracy.md (ATE per robot).
# Usage: deploy/run-sim.sh --scenario FILE.yaml --out DIR [--robots a,b,c] [--server-arg ARG]...
#        [--robot-arg ARG]...    (binaries from build/bin; build first)
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${TSDSLAM_BIN_DIR:-$repo/build/bin}"
scenario="" out="" robots="" server_args=() robot_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --robots) robots="$2"; shift 2 ;;
    --server-arg) server_args+=("$2"); shift 2 ;;
    --robot-arg) robot_args+=("$2"); shift 2 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "run-sim.sh: unknown argument: $1" >&2; exit 2 ;;
  esac
done
[ -n "$scenario" ] && [ -n "$out" ] || { echo "run-sim.sh: --scenario and --out are required" >&2; exit 2; }
[ -f "$scenario" ] || { echo "run-sim.sh: no scenario '$scenario'" >&2; exit 2; }
if [ -z "$robots" ]; then
  robots=$(sed -n 's/^  - name: *\([A-Za-z0-9_-]*\).*/\1/p' "$scenario" | paste -sd, -)
fi
[ -n "$robots" ] || { echo "run-sim.sh: no robots in '$scenario'" >&2; exit 2; }
mkdir -p "$out"

# Never rely on Cyclone's defaults: loopback only, and a tag of our own so parallel runs on this
# machine never see each other.
export CYCLONEDDS_URI="${CYCLONEDDS_URI:-file://$repo/deploy/loopback.xml}"
export TSDSLAM_DDS_TAG="${TSDSLAM_DDS_TAG:-sim-$$-$RANDOM}"

"$bin/tsdslam-server" --output-dir "$out" --duration 3600 ${server_args[@]+"${server_args[@]}"} \
  > "$out/server.log" 2>&1 &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null || true' EXIT

# Every robot process shares one epoch: scenario time 0 is 3 s from now.
epoch=$(python3 -c 'import time; print(f"{time.time() + 3.0:.3f}")' 2>/dev/null || echo $(( $(date +%s) + 3 )))
pids=()
IFS=, read -ra names <<< "$robots"
for name in "${names[@]}"; do
  "$bin/tsdslam-robot" --id "$name" --sim "$scenario" --epoch "$epoch" --quiet \
    --trajectory "$out/$name.client.tum" --ground-truth "$out/$name.gt.tum" ${robot_args[@]+"${robot_args[@]}"} \
    > "$out/$name.log" 2>&1 &
  pids+=($!)
done
status=0
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
kill -INT $server_pid
wait $server_pid || status=1
trap - EXIT

{
  echo "| robot | poses | ATE RMSE (m) | ATE mean (m) | ATE max (m) | <= 0.05 m |"
  echo "| --- | --- | --- | --- | --- | --- |"
  for name in "${names[@]}"; do
    if line=$("$bin/tsdslam-eval" "$out/$name.tum" --reference "$out/$name.gt.tum" --max-stamp-gap 0.001 2>/dev/null); then
      read -r rmse mean max n < <(echo "$line" | sed -n 's/.*rmse \([0-9.]*\) m, mean \([0-9.]*\) m, max \([0-9.]*\) m over \([0-9]*\) poses/\1 \2 \3 \4/p')
      ok=$(awk -v r="$rmse" 'BEGIN { print (r <= 0.05) ? "yes" : "no" }')
      echo "| $name | $n | $rmse | $mean | $max | $ok |"
    else
      echo "| $name | 0 | - | - | - | no |"
      status=1
    fi
  done
} > "$out/accuracy.md"
cat "$out/accuracy.md"
exit $status
