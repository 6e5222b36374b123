#!/usr/bin/env bash
# Soak: tsdslam-server with 4 simulated robots (deploy/worlds/soak-office.yaml) for N minutes on
# loopback. Samples the server's resident memory every 10 s and reports it over time, its slope
# after the first fifth (warm-up), the mapping queue's maximum depth, and the count of error and
# warning lines in the server log, each robot's ATE, and the share of the walls seen from the
# robots' true paths that the final map holds (tsdslam-eval --walls-of). Writes DIR/memory.csv,
# DIR/soak.md and the run's outputs.
# Usage: deploy/soak.sh [--minutes N] [--out DIR] [--config FILE]   (default 10 minutes, soak-out/;
#        FILE: the server's settings, as deploy/server.yaml)
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$repo/build/bin"
minutes=10 out="$repo/soak-out" config=()
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --config) config=(--config "$(realpath "$2")"); shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument: $1" >&2; exit 2 ;;
  esac
done
mkdir -p "$out"
export CYCLONEDDS_URI="file://$repo/deploy/loopback.xml"
export TSDSLAM_DDS_TAG="soak-$$"
duration=$(awk -v m="$minutes" 'BEGIN { print m * 60 }')
"$bin/tsdslam-server" "${config[@]}" --output-dir "$out" --duration 36000 > "$out/server.log" 2>&1 &
server=$!
trap 'kill -TERM $server 2>/dev/null || true' EXIT
epoch=$(python3 -c 'import time; print(f"{time.time() + 3.0:.3f}")')
pids=()
for r in r1 r2 r3 r4; do
  "$bin/tsdslam-robot" --id $r --sim "$repo/deploy/worlds/soak-office.yaml" --epoch "$epoch" \
    --duration "$duration" --quiet --trajectory "$out/$r.client.tum" --ground-truth "$out/$r.gt.tum" \
    > "$out/$r.log" 2>&1 &
  pids+=($!)
done
echo "t_s,rss_kib" > "$out/memory.csv"
start=$(date +%s)
while kill -0 "${pids[0]}" 2>/dev/null; do
  rss=$(awk '/VmRSS/ { print $2 }' /proc/$server/status 2>/dev/null || echo 0)
  echo "$(( $(date +%s) - start )),$rss" >> "$out/memory.csv"
  sleep 10
done
for pid in "${pids[@]}"; do wait "$pid" || true; done
kill -INT $server
wait $server || true
trap - EXIT
slope=$(awk -F, 'NR > 1 { t[n] = $1; m[n] = $2; n++ }
  END { s = int(n / 5); k = 0; st = 0; sm = 0; stt = 0; stm = 0
        for (i = s; i < n; i++) { k++; st += t[i]; sm += m[i]; stt += t[i] * t[i]; stm += t[i] * m[i] }
        d = k * stt - st * st; if (k < 2 || d == 0) { print "n/a"; exit }
        printf "%.2f", (k * stm - st * sm) / d * 60 / 1024 }' "$out/memory.csv")
first=$(awk -F, 'NR == 2 { print $2 }' "$out/memory.csv")
last=$(tail -1 "$out/memory.csv" | cut -d, -f2)
queue=$(sed -n 's/.*mapping queue: max depth \([0-9]*\).*/\1/p' "$out/server.log")
errors=$(grep -c "\[error\]" "$out/server.log" || true)
warnings=$(grep -c "\[warning\]" "$out/server.log" || true)
{
  echo "| figure | value |"
  echo "| --- | --- |"
  echo "| duration | $minutes min, 4 robots at 20 Hz, 1081 beams |"
  echo "| server RSS first / last sample | $((first / 1024)) MiB / $((last / 1024)) MiB |"
  echo "| RSS slope after warm-up | $slope MiB/min |"
  echo "| mapping queue max depth | $queue |"
  echo "| error / warning log lines | $errors / $warnings |"
  cat "$out"/r[1-4].gt.tum > "$out/all.gt.tum"
  walls=$("$bin/tsdslam-eval" "$out/all.gt.tum" --walls-of "$repo/deploy/worlds/office.yaml" --map "$out/map.yaml" 2>&1 |
          sed -n 's/^walls seen: //p')
  echo "| walls seen from the true paths, in the final map (within 0.1 m) | ${walls:-n/a} |"
  nodes=$(sed -n 's/^global SLAM: \([0-9]*\) nodes (\([0-9]*\) covered.*/\1 nodes, \2 of them covered (scans let go)/p' "$out/server.log")
  echo "| pose graph | ${nodes:-n/a} |"
  for r in r1 r2 r3 r4; do
    ate=$("$bin/tsdslam-eval" "$out/$r.tum" --reference "$out/$r.gt.tum" 2>/dev/null | sed -n 's/.*rmse \([0-9.]*\) m.*/\1/p')
    echo "| $r ATE RMSE | ${ate:-n/a} m |"
  done
} > "$out/soak.md"
cat "$out/soak.md"
