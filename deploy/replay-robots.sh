#!/bin/bash
# Replays the robots that deploy/robots-from-log.sh made in DIR through tsdslam-server and one
# tsdslam-robot --replay process per robot on loopback, all at once, then scores the merged
# trajectories against the log's relations (each robot's stamps moved forward again): the
# trajectories the server wrote (DIR/server/rK.tum, after every correction) and the poses the
# robots received (DIR/rK.client.tum). --offline runs the same robots through one tsdslam-offline
# (one --log per robot) instead; it also scores each pose as it was known at its scan (every
# correction applied at once: what the live estimate knew then, which bounds the poses robots
# receive).
# Prints one line per score and writes DIR/scores.txt.
# usage: deploy/replay-robots.sh DIR [--offline] [--speed X] [--no-lockstep] [--gaps "S ..." [--gaps-every N]]
#          [--server-arg ARG]... [--offline-arg ARG]...
#   --speed X      replay pace, times the log's (default 50)
#   --no-lockstep  send at the pace alone (scans are dropped when the server is busy); by default
#                  each robot sends its next scan only once the last one's pose came back
#   --gaps "S ..." pauses of S seconds put into every robot's stamps after every --gaps-every
#                  (default 100) scans (deploy/insert-gaps.sh), taken out again before scoring
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${TSDSLAM_BIN_DIR:-$repo/build/bin}"
dir="" offline=0 speed=50 lockstep=(--lockstep) server_args=() offline_args=() gaps="" gaps_every=100
while [ $# -gt 0 ]; do
  case "$1" in
    --offline) offline=1; shift ;;
    --speed) speed="$2"; shift 2 ;;
    --no-lockstep) lockstep=(); shift ;;
    --gaps) gaps="$2"; shift 2 ;;
    --gaps-every) gaps_every="$2"; shift 2 ;;
    --server-arg) server_args+=("$2"); shift 2 ;;
    --offline-arg) offline_args+=("$2"); shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "replay-robots.sh: unknown option $1" >&2; exit 2 ;;
    *) dir="$1"; shift ;;
  esac
done
[ -n "$dir" ] && [ -f "$dir/robots.tsv" ] || { echo "replay-robots.sh: no DIR/robots.tsv (make it with deploy/robots-from-log.sh)" >&2; exit 2; }
rel=$(cat "$dir/relations")
mapfile -t names < <(cut -f1 "$dir/robots.tsv")

# Every robot's trajectory with its stamps moved forward again, merged in time order.
merge() {  # merge SUFFIX OUT: DIR/NAME.SUFFIX for each robot
  local suffix=$1 out=$2
  while IFS=$'\t' read -r name shift _; do
    [ -f "$dir/$name$suffix" ] || { echo "replay-robots.sh: missing $dir/$name$suffix" >&2; return 1; }
    awk -v s="$shift" '!/^#/ && NF >= 8 { $1 = sprintf("%.6f", $1 + s); print }' "$dir/$name$suffix"
  done < "$dir/robots.tsv" | sort -g > "$out"
}
score() {  # score LABEL TRAJECTORY
  local line
  line=$("$bin/tsdslam-eval" "$2" "$rel" | awk '/translation error/ { t = $3 } /rotation error/ { r = $3 } END { printf "%s m, %s deg", t, r }')
  echo "$1: $line" | tee -a "$dir/scores.txt"
}
: > "$dir/scores.txt"

if [ "$offline" = 1 ]; then
  logs=()
  for name in "${names[@]}"; do logs+=(--log "$dir/$name.clf"); done
  "$bin/tsdslam-offline" "${logs[@]}" --trajectory "$dir/offline.tum" --live-trajectory "$dir/live.tum" --quiet \
    ${offline_args[@]+"${offline_args[@]}"} > "$dir/offline.log"
  for name in "${names[@]}"; do
    for kind in offline live; do
      cp "$dir/$kind.$name.tum" "$dir/$name.$kind.tum" 2>/dev/null || cp "$dir/$kind.tum" "$dir/$name.$kind.tum"
    done
  done
  merge .offline.tum "$dir/merged.offline.tum"
  merge .live.tum "$dir/merged.live.tum"
  score "offline ($(grep -o '[0-9]* loops closed' "$dir/offline.log"))" "$dir/merged.offline.tum"
  score "offline, each pose as known at its scan" "$dir/merged.live.tum"
  exit 0
fi

export CYCLONEDDS_URI="${CYCLONEDDS_URI:-file://$repo/deploy/loopback.xml}"
export TSDSLAM_DDS_TAG="${TSDSLAM_DDS_TAG:-replay-$$-$RANDOM}"
rm -rf "$dir/server"
"$bin/tsdslam-server" --output-dir "$dir/server" --duration 36000 ${server_args[@]+"${server_args[@]}"} > "$dir/server.log" 2>&1 &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null || true' EXIT
pids=()
while IFS=$'\t' read -r name _ x y theta; do
  log="$dir/$name.clf"
  if [ -n "$gaps" ]; then
    "$repo/deploy/insert-gaps.sh" "$log" "$dir/$name.gapped.clf" --every "$gaps_every" --gaps "$gaps" > /dev/null
    log="$dir/$name.gapped.clf"
  fi
  "$bin/tsdslam-robot" --id "$name" --replay "$log" --speed "$speed" ${lockstep[@]+"${lockstep[@]}"} --quiet \
    --start-pose "$x,$y,$theta" --trajectory "$dir/$name.client.tum" > "$dir/$name.log" 2>&1 &
  pids+=($!)
done < "$dir/robots.tsv"
status=0
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
kill -INT $server_pid
wait $server_pid || status=1
trap - EXIT
[ "$status" = 0 ] || { echo "replay-robots.sh: a process failed (see $dir/*.log, $dir/server.log)" >&2; exit 1; }
for name in "${names[@]}"; do
  cp "$dir/server/$name.tum" "$dir/$name.server.tum"
  if [ -n "$gaps" ]; then  # back to the log's stamps
    for t in "$dir/$name.server.tum" "$dir/$name.client.tum"; do "$repo/deploy/insert-gaps.sh" --undo "$dir/$name.gapped.clf.gaps" "$t" "$t"; done
  fi
  grep -h "scans sent" "$dir/$name.log" | tee -a "$dir/scores.txt"
done
merge .server.tum "$dir/merged.server.tum"
merge .client.tum "$dir/merged.client.tum"
summary=$(grep -o 'global SLAM: .*' "$dir/server.log" || true)
score "server (${summary#global SLAM: })" "$dir/merged.server.tum"
score "received" "$dir/merged.client.tum"
