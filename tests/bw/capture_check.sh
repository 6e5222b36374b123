#!/usr/bin/env bash
# One simulated robot at 40 Hz with 1081 beams against a server on loopback, measured at once by
# tsdslam-bw and by a packet capture (tshark on lo). Prints both scan payload figures:
#   bw_payload_bytes_per_sample=N capture_payload_bytes_per_sample=M capture_samples=K
# Capture: DATA submessages of 1000+ bytes from the robot's port; payload = octetsToNextHeader
# minus the 20 bytes of the DATA submessage's own fields (the serialized sample remains).
# Exit 77 when tshark cannot capture here.
# Usage: capture_check.sh BIN_DIR REPO OUT_DIR
set -euo pipefail
bin="$1" repo="$2" out="$3"
mkdir -p "$out"
command -v tshark >/dev/null || { echo "skipping: tshark is not installed"; exit 77; }
export CYCLONEDDS_URI="file://$repo/deploy/loopback.xml"
export TSDSLAM_DDS_TAG="cap-$$-$RANDOM"
timeout 30 tshark -i lo -f "udp portrange 7400-7700" -w "$out/cap.pcap" > "$out/tshark.log" 2>&1 &
cap=$!
sleep 2
kill -0 $cap 2>/dev/null || { echo "skipping: tshark cannot capture on lo: $(tail -1 "$out/tshark.log")"; exit 77; }
"$bin/tsdslam-bw" --duration 12 --quiet --csv "$out/bw.csv" > "$out/bw.out" 2>&1 &
bw=$!
"$bin/tsdslam-load" --robots 1 --rate 40 --beams 1081 --duration 8 --warmup 1 > "$out/load.out" 2>&1
wait $bw
sleep 1
kill -INT $cap 2>/dev/null || true
wait $cap || true
bw_bytes=$(awk '$1 == "scan" { print $4 }' "$out/bw.out")
read -r n avg < <(tshark -r "$out/cap.pcap" -Y rtps -T fields -e rtps.sm.id -e rtps.sm.octetsToNextHeader 2>/dev/null |
  awk -F'\t' '{ k = split($1, ids, ","); split($2, o, ",");
                for (i = 1; i <= k; i++) if (ids[i] == "0x15" && o[i] > 1000) { n++; s += o[i] - 20 } }
              END { if (n == 0) print 0, 0; else printf "%d %.1f\n", n, s / n }')
echo "bw_payload_bytes_per_sample=$bw_bytes capture_payload_bytes_per_sample=$avg capture_samples=$n"
