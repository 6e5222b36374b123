#!/usr/bin/env bash
# One run over an emulated radio link: tsdslam-server in namespace tsds-srv-N, one simulated
# robot (r1 of deploy/jammed/one-robot.yaml: 1081 beams at 40 Hz) in tsds-bot-N, joined by
# deploy/jammed/link.sh (tbf rate, nftables frame loss, both directions). Scores the poses the
# robot received against its ground truth and writes DIR/result.json:
#   {"rate", "loss_pct", "profile", "ate_rmse_m", "pose_rate_hz", "poses_received", "scans_sent",
#    "tile_count", ...}   (ate_rmse_m null when nothing could be scored)
# plus DIR/server.log, DIR/r1.log (every pose with its latency), DIR/r1.tum (poses received),
# DIR/r1.gt.tum (truth), DIR/server/ (the server's map and its own r1.tum), DIR/link-stats.txt
# (tc -s, nft counters, veth bytes at the end of the run) and DIR/dds.xml (the Cyclone config used).
#
# Usage: deploy/jammed/run-link.sh --rate RATE|none --loss PCT --out DIR [--profile radio|jammed|auto]
#        [--duration S] [--name N] [--scenario FILE.yaml] [--burst BYTES] [--latency MS]
#   --rate none   the unconstrained reference: loopback, no namespaces, no loss (--loss must be 0),
#                 same profile and Cyclone settings otherwise (on lo: no multicast, participant
#                 indices 0..40 as in deploy/loopback.xml)
#   --profile     link_profile of server and robot and the Cyclone config deploy/PROFILE.xml
#                 (default radio; auto = jammed below 128 kbit/s or above 10 % loss, else radio)
#   --duration S  seconds of scans (default: the whole scenario, 40 s)
#   --name N      link number 1..254 (default: the first free one)
# Binaries from $TSDSLAM_BIN_DIR or build/bin. Exit codes: 0 scored, 1 the run failed (result.json
# still written), 2 bad arguments, 77 this machine cannot build the link ("skipping: ..." on stderr).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
bin="${TSDSLAM_BIN_DIR:-$repo/build/bin}"

rate="" loss="" out="" profile=radio duration="" name="" burst=4000 latency=300
scenario="$here/one-robot.yaml"
while [ $# -gt 0 ]; do
  case "$1" in
    --rate) rate="${2:?}"; shift 2 ;;
    --loss) loss="${2:?}"; shift 2 ;;
    --out) out="${2:?}"; shift 2 ;;
    --profile) profile="${2:?}"; shift 2 ;;
    --duration) duration="${2:?}"; shift 2 ;;
    --name) name="${2:?}"; shift 2 ;;
    --scenario) scenario="${2:?}"; shift 2 ;;
    --burst) burst="${2:?}"; shift 2 ;;
    --latency) latency="${2:?}"; shift 2 ;;
    --check-tiles) check_tiles=1; shift ;;
    --adaptive) adaptive=1; shift ;;
    -h|--help) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "run-link.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -n "$rate" ] && [ -n "$out" ] || { echo "run-link.sh: --rate and --out are required (see --help)" >&2; exit 2; }
loss="${loss:-0}"
[[ "$loss" =~ ^[0-9]+$ ]] && [ "$loss" -le 100 ] || { echo "run-link.sh: --loss must be 0..100, got '$loss'" >&2; exit 2; }
[ "$rate" != none ] || [ "$loss" = 0 ] || { echo "run-link.sh: --rate none is the loopback reference: no loss possible (--loss 0)" >&2; exit 2; }
[ -z "$duration" ] || [[ "$duration" =~ ^[0-9]+(\.[0-9]+)?$ ]] || { echo "run-link.sh: --duration must be seconds" >&2; exit 2; }
[ -f "$scenario" ] || { echo "run-link.sh: no scenario '$scenario'" >&2; exit 2; }
for p in tsdslam-server tsdslam-robot tsdslam-eval; do
  [ -x "$bin/$p" ] || { echo "run-link.sh: $bin/$p not found (build first, or set TSDSLAM_BIN_DIR)" >&2; exit 2; }
done
command -v python3 >/dev/null || { echo "run-link.sh: python3 is needed to write result.json" >&2; exit 2; }

# Rate in bit/s (for "auto" and the result), from tc's notation.
rate_bps() {
  python3 - "$1" <<'EOF'
import re, sys
m = re.fullmatch(r'([0-9.]+)([kmg]?)(bit|bps)', sys.argv[1].lower())
if not m: print(0); sys.exit()
v = float(m.group(1)) * {'': 1, 'k': 1e3, 'm': 1e6, 'g': 1e9}[m.group(2)] * (8 if m.group(3) == 'bps' else 1)
print(int(v))
EOF
}
if [ "$profile" = auto ]; then
  if [ "$rate" != none ] && { [ "$(rate_bps "$rate")" -lt 128000 ] || [ "$loss" -gt 10 ]; }; then
    profile=jammed
  else
    profile=radio
  fi
fi
case "$profile" in radio|jammed|lan) ;; *) echo "run-link.sh: --profile must be radio, jammed, lan or auto" >&2; exit 2 ;; esac
[ -f "$repo/deploy/$profile.xml" ] || { echo "run-link.sh: no deploy/$profile.xml" >&2; exit 2; }

mkdir -p "$out/server"
out="$(cd "$out" && pwd)"
rm -f "$out/result.json" "$out/r1.tum" "$out/r1.gt.tum" "$out/server/"*.tum
robot=r1
tag="jam-$$-$RANDOM"
srv_pid="" bot_pid="" link_is_up=0

cleanup() {
  local rc=$?
  [ -z "$bot_pid" ] || kill -TERM "$bot_pid" 2>/dev/null || true
  [ -z "$srv_pid" ] || kill -TERM "$srv_pid" 2>/dev/null || true
  [ -z "$bot_pid" ] || wait "$bot_pid" 2>/dev/null || true
  [ -z "$srv_pid" ] || wait "$srv_pid" 2>/dev/null || true
  if [ "$link_is_up" = 1 ]; then "$here/link.sh" down --name "$name" >/dev/null || true; fi
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

if [ "$rate" = none ]; then
  srv_exec=() bot_exec=()
  srv_if=lo bot_if=lo srv_ip=127.0.0.1 bot_ip=127.0.0.1
else
  "$here/link.sh" check >/dev/null  # exits 77 with "skipping: ..." when impossible
  # Pick a free link number under a lock, so parallel runs never share namespaces.
  exec 9>/run/tsds-jammed.lock
  flock 9
  if [ -z "$name" ]; then
    for n in $(seq 1 254); do
      ip netns list | awk '{print $1}' | grep -qx "tsds-srv-$n" || { name=$n; break; }
    done
    [ -n "$name" ] || { echo "run-link.sh: no free link number (254 links up?)" >&2; exit 1; }
  fi
  link_is_up=1
  "$here/link.sh" up --name "$name" --rate "$rate" --loss "$loss" --burst "$burst" --latency "$latency" > "$out/link.log"
  flock -u 9
  srv_exec=(ip netns exec "tsds-srv-$name") bot_exec=(ip netns exec "tsds-bot-$name")
  srv_if="tsds${name}-srv" bot_if="tsds${name}-bot" srv_ip="10.77.$name.1" bot_ip="10.77.$name.2"
fi

# The profile's Cyclone config, with the interface named (not autodetermined: in a namespace that
# would pick the veth anyway, on the host it would pick the first real NIC instead of lo). On lo,
# which has no multicast, multicast is switched off and the participant indices are those of
# deploy/loopback.xml (0..40: the whole machine's DDS processes share lo's ports).
xml_for() {  # $1 interface
  local x
  x=$(sed "s|<NetworkInterface autodetermine=\"true\" priority=\"default\"/>|<NetworkInterface name=\"$1\"/>|" "$repo/deploy/$profile.xml")
  if [ "$1" = lo ]; then
    x=$(sed -e 's|<AllowMulticast>[a-z]*</AllowMulticast>|<AllowMulticast>false</AllowMulticast>|' \
            -e 's|<MaxAutoParticipantIndex>[0-9]*</MaxAutoParticipantIndex>|<MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>|' <<< "$x")
  fi
  grep -q "NetworkInterface name=\"$1\"" <<< "$x" || { echo "run-link.sh: cannot name the interface in deploy/$profile.xml" >&2; return 1; }
  printf '%s\n' "$x"
}
xml_for "$srv_if" > "$out/dds-server.xml"
xml_for "$bot_if" > "$out/dds-robot.xml"
cp "$out/dds-robot.xml" "$out/dds.xml"

counter() { "${@:2}" cat "/sys/class/net/$1/statistics/tx_bytes" 2>/dev/null || echo 0; }
srv_tx0=$(counter "$srv_if" ${srv_exec[@]+"${srv_exec[@]}"})
bot_tx0=$(counter "$bot_if" ${bot_exec[@]+"${bot_exec[@]}"})

export TSDSLAM_DDS_TAG="$tag"
${srv_exec[@]+"${srv_exec[@]}"} env CYCLONEDDS_URI="file://$out/dds-server.xml" TSDSLAM_PEER="$bot_ip" \
  "$bin/tsdslam-server" --profile "$profile" --output-dir "$out/server" --duration 3600 \
  > "$out/server.log" 2>&1 &
srv_pid=$!
robot_args=(--id "$robot" --sim "$scenario" --robot "$robot" --profile "$profile"
            --trajectory "$out/$robot.tum" --ground-truth "$out/$robot.gt.tum"
            --wait-server 30 --linger 3)
[ -z "$duration" ] || robot_args+=(--duration "$duration")
# --check-tiles: the robot also assembles the shared map from the tiles (costs downlink) for 10 s
# after its last scan; result.json compares it with the server's final map.
[ "${check_tiles:-0}" = 0 ] || robot_args+=(--map-out "$out/robot-map" --map-wait 10)
# --adaptive: the robot sends fewer scans when poses come back late or not at all.
[ "${adaptive:-0}" = 0 ] || robot_args+=(--adaptive)
t_start=$(cut -d" " -f1 /proc/uptime)  # seconds since boot: immune to a step of the wall clock
${bot_exec[@]+"${bot_exec[@]}"} env CYCLONEDDS_URI="file://$out/dds-robot.xml" TSDSLAM_PEER="$srv_ip" \
  "$bin/tsdslam-robot" "${robot_args[@]}" > "$out/$robot.log" 2>&1 &
bot_pid=$!

# The robot ends by itself after its data (+ linger); a watchdog bounds a hung run.
limit=$(python3 -c "print(int(${duration:-40} + 90))")
status=0
( sleep "$limit"; kill -TERM "$bot_pid" 2>/dev/null ) & watchdog=$!
wait "$bot_pid" || status=$?
bot_pid=""
kill "$watchdog" 2>/dev/null || true; wait "$watchdog" 2>/dev/null || true
t_end=$(cut -d" " -f1 /proc/uptime)
[ "$status" = 0 ] || echo "run-link.sh: tsdslam-robot exited with $status (see $out/$robot.log)" >&2

srv_tx1=$(counter "$srv_if" ${srv_exec[@]+"${srv_exec[@]}"})
bot_tx1=$(counter "$bot_if" ${bot_exec[@]+"${bot_exec[@]}"})
if [ "$rate" != none ]; then "$here/link.sh" stats --name "$name" > "$out/link-stats.txt" 2>&1 || true; fi

kill -INT "$srv_pid" 2>/dev/null || true
( sleep 30; kill -KILL "$srv_pid" 2>/dev/null ) & watchdog=$!
srv_status=0
wait "$srv_pid" || srv_status=$?
srv_pid=""
kill "$watchdog" 2>/dev/null || true; wait "$watchdog" 2>/dev/null || true
[ "$srv_status" = 0 ] || { echo "run-link.sh: tsdslam-server exited with $srv_status (see $out/server.log)" >&2; status=1; }

if [ "$link_is_up" = 1 ]; then "$here/link.sh" down --name "$name" >/dev/null; link_is_up=0; fi

# Scoring.
eval_line="" server_eval_line=""
# Every pose carries its scan's stamp and the truth is written at the same stamps, so poses are
# matched exactly (1 ms). tsdslam-eval's default (50 ms) pairs each true pose with the nearest
# estimate, and where the link lost scans that is the pose of a neighbouring scan: at 0.6 m/s, 25 ms
# is 1.5 cm of "error" that is only a timing mismatch.
if [ -s "$out/$robot.tum" ]; then
  eval_line=$("$bin/tsdslam-eval" "$out/$robot.tum" --reference "$out/$robot.gt.tum" --max-stamp-gap 0.001 2>&1) || eval_line=""
fi
if [ -s "$out/server/$robot.tum" ]; then
  server_eval_line=$("$bin/tsdslam-eval" "$out/server/$robot.tum" --reference "$out/$robot.gt.tum" --max-stamp-gap 0.001 2>&1) || server_eval_line=""
fi
scan_rate=$(sed -n 's/.*rate_hz: *\([0-9.]*\).*/\1/p' "$scenario" | head -1)

python3 - "$out" "$robot" "$rate" "$loss" "$profile" "${scan_rate:-40}" "$eval_line" "$server_eval_line" \
  "$t_start" "$t_end" "$((srv_tx1 - srv_tx0))" "$((bot_tx1 - bot_tx0))" "$(rate_bps "$rate")" <<'EOF' || status=1
import json, math, re, sys
(out, robot, rate, loss, profile, scan_rate, eval_line, server_eval_line,
 t_start, t_end, down_bytes, up_bytes, rate_bps) = sys.argv[1:]
scan_rate = float(scan_rate)
r = {"rate": rate, "loss_pct": int(loss), "profile": profile}
def ate(line):
    m = re.search(r'rmse ([0-9.eE+-]+) m, mean ([0-9.eE+-]+) m, max ([0-9.eE+-]+) m over ([0-9]+) poses', line)
    return (float(m.group(1)), float(m.group(3)), int(m.group(4))) if m else None
a = ate(eval_line)
r["ate_rmse_m"] = a[0] if a else None
r["ate_max_m"] = a[1] if a else None
r["ate_poses"] = a[2] if a else 0
log = open(f"{out}/{robot}.log", errors="replace").read()
m = re.search(r'(\d+) scans sent, (\d+) poses received', log)
sent, received = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
data_s = sent / scan_rate if sent else 0.0
r["pose_rate_hz"] = round(received / data_s, 2) if data_s > 0 else 0.0
r["poses_received"] = received
r["scans_sent"] = sent
try:
    srv = open(f"{out}/server.log", errors="replace").read()
except OSError:
    srv = ""
m = re.search(r'map tiles published (\d+)', srv)
if m: r["tile_count"] = int(m.group(1))
m = re.search(rf'{robot}: (\d+) received, (\d+) localized, (\d+) integrated, (\d+) dropped, (\d+) lost, (\d+) registration failures', srv)
if m:
    r["scans_received_by_server"] = int(m.group(1))
    r["server_registration_failures"] = int(m.group(6))
s = ate(server_eval_line)
r["server_ate_rmse_m"] = s[0] if s else None
lat = sorted(float(x) for x in re.findall(r'latency ([0-9.]+) ms', log))
if lat:
    r["pose_latency_ms_median"] = round(lat[len(lat) // 2], 1)
    r["pose_latency_ms_p95"] = round(lat[min(len(lat) - 1, int(0.95 * len(lat)))], 1)
stamps = []
try:
    for line in open(f"{out}/{robot}.tum"):
        if line.strip() and not line.startswith('#'): stamps.append(float(line.split()[0]))
except OSError:
    pass
stamps.sort()
r["max_pose_gap_s"] = round(max((b - a for a, b in zip(stamps, stamps[1:])), default=0.0), 3) if stamps else None
wall = float(t_end) - float(t_start)
r["run_s"] = round(wall, 1)
# Link bytes (IP + Ethernet headers included) over the robot's run, both directions.
# (On loopback the counters hold every process's traffic in both directions: not reported.)
r["uplink_kbit_s"] = round(int(up_bytes) * 8 / wall / 1e3, 1) if wall > 0 and rate != "none" else None
r["downlink_kbit_s"] = round(int(down_bytes) * 8 / wall / 1e3, 1) if wall > 0 and rate != "none" else None
r["rate_bit_s"] = int(rate_bps) if rate != "none" else None
def occupied(path):
    try:
        data = open(path, "rb").read()
    except OSError:
        return None
    fields, pos = [], 0
    while len(fields) < 4:  # P5 width height maxval, then one whitespace byte
        while data[pos:pos + 1].isspace(): pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        start = pos
        while not data[pos:pos + 1].isspace(): pos += 1
        fields.append(data[start:pos])
    return data[pos + 1:].count(0)
robot_occ, server_occ = occupied(f"{out}/robot-map.pgm"), occupied(f"{out}/server/map.pgm")
if robot_occ is not None and server_occ:
    r["tiles_occupied_ratio"] = round(robot_occ / server_occ, 4)
json.dump(r, open(f"{out}/result.json", "w"), indent=1)
print(json.dumps(r))
ok = r["ate_rmse_m"] is not None and received > 0
sys.exit(0 if ok else 1)
EOF
exit $status
