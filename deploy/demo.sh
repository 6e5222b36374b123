#!/usr/bin/env bash
# The main demo: builds tsdslam and maps a real building from a recorded log, writing the map
# (PGM + YAML + PNG with the trajectory), the trajectory and an accuracy table to DIR.
# Usage: deploy/demo.sh [--out DIR]   (default DIR: demo-out/)
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$repo/demo-out"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1" >&2; exit 2 ;;
  esac
done
"$repo/deploy/setup.sh"
"$repo/deploy/build.sh"
mkdir -p "$out"
data="$repo/../shared/datasets"
bin="$repo/build/bin"
{
  echo "| log | relations | translation error (m) | rotation error (deg) | scans/s |"
  echo "| --- | --- | --- | --- | --- |"
  for log in intel aces; do
    summary=$("$bin/tsdslam-offline" --quiet --log "$data/$log.clf" --trajectory "$out/$log.tum" --map "$out/$log")
    rate=$(echo "$summary" | sed -n 's/.* \([0-9.]*\) scans\/s/\1/p')
    eval_out=$("$bin/tsdslam-eval" "$out/$log.tum" "$data/$log.rel")
    matched=$(echo "$eval_out" | sed -n 's/relations matched: \(.*\)/\1/p')
    trans=$(echo "$eval_out" | sed -n 's/translation error: \([0-9.]* +- [0-9.]*\) m.*/\1/p')
    rot=$(echo "$eval_out" | sed -n 's/rotation error: *\([0-9.]* +- [0-9.]*\) deg.*/\1/p')
    echo "| $log | $matched | $trans | $rot | $rate |"
  done
} > "$out/accuracy.md"
cp "$out/intel.png" "$out/map.png"
cp "$out/intel.pgm" "$out/map.pgm"
sed 's/intel.pgm/map.pgm/' "$out/intel.yaml" > "$out/map.yaml"
cat "$out/accuracy.md"
echo "demo: map picture $out/map.png, table $out/accuracy.md"
