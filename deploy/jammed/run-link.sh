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
#        [--check-tiles] [--adaptive] [--blackout START_S DURATION_S]
#   --rate none   the unconstrained reference: loopback, no namespaces, no loss (--loss must be 0),
#                 same profile and Cyclone settings otherwise (on lo: no multicast, participant
#                 indices 0..40 as in deploy/loopback.xml)
#   --profile     link_profile of server and robot and the Cyclone config deploy/PROFILE.xml
#                 (default radio; auto = jammed below 128 kbit/s or above 10 % loss, else radio)
#   --duration S  seconds of scans (default: the whole scenario, 40 s)
#   --name N      link number 1..254 (default: the first free one)
#   --check-tiles the robot also assembles the map from the tiles; result.json compares it with the
#                 server's (tiles_occupied_ratio)
#   --adaptive    the robot adapts its scan rate to the link
#   --blackout START_S DURATION_S  cut the link completely (100 % loss, both directions) at START_S
#                 of the robot's scenario time for DURATION_S, then restore --rate/--loss; the robot
#                 keeps driving (default scenario deploy/jammed/blackout-robot.yaml, a loop; default
#                 --duration START_S + DURATION_S + 30). result.json gains the blackout figures
#                 (blackout_*, map_kept_ratio; see README.md). Not with --rate none.
# Binaries from $TSDSLAM_BIN_DIR or build/bin. Exit codes: 0 scored, 1 the run failed (result.json
# still written), 2 bad arguments, 77 this machine cannot build the link ("skipping: ..." on stderr).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
bin="${TSDSLAM_BIN_DIR:-$repo/build/bin}"

rate="" loss="" out="" profile=radio duration="" name="" burst=4000 latency=300
scenario="" blackout_at="" blackout_for=""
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
    --blackout) blackout_at="${2:?}"; blackout_for="${3:?--blackout needs START_S DURATION_S}"; shift 3 ;;
    -h|--help) sed -n '2,31p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "run-link.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -n "$rate" ] && [ -n "$out" ] || { echo "run-link.sh: --rate and --out are required (see --help)" >&2; exit 2; }
loss="${loss:-0}"
[[ "$loss" =~ ^[0-9]+$ ]] && [ "$loss" -le 100 ] || { echo "run-link.sh: --loss must be 0..100, got '$loss'" >&2; exit 2; }
[ "$rate" != none ] || [ "$loss" = 0 ] || { echo "run-link.sh: --rate none is the loopback reference: no loss possible (--loss 0)" >&2; exit 2; }
[ -z "$duration" ] || [[ "$duration" =~ ^[0-9]+(\.[0-9]+)?$ ]] || { echo "run-link.sh: --duration must be seconds" >&2; exit 2; }
if [ -n "$blackout_at" ]; then
  [[ "$blackout_at" =~ ^[0-9]+(\.[0-9]+)?$ ]] && [[ "$blackout_for" =~ ^[0-9]+(\.[0-9]+)?$ ]] ||
    { echo "run-link.sh: --blackout needs START_S DURATION_S in seconds" >&2; exit 2; }
  [ "$rate" != none ] || { echo "run-link.sh: --blackout needs the emulated link (not --rate none)" >&2; exit 2; }
  scenario="${scenario:-$here/blackout-robot.yaml}"
  duration="${duration:-$(python3 -c "print($blackout_at + $blackout_for + 30)")}"
  python3 -c "import sys; sys.exit(0 if $blackout_at + $blackout_for < $duration else 1)" ||
    { echo "run-link.sh: the blackout must end before --duration ($duration s)" >&2; exit 2; }
fi
scenario="${scenario:-$here/one-robot.yaml}"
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
srv_pid="" bot_pid="" ctl_pid="" link_is_up=0

cleanup() {
  local rc=$?
  [ -z "$ctl_pid" ] || kill -TERM "$ctl_pid" 2>/dev/null || true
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
srv_args=(--profile "$profile" --output-dir "$out/server" --duration 3600)
# --blackout: the server's web view on its namespace's own loopback, to fetch the map before the cut.
http_port=8091
[ -z "$blackout_at" ] || srv_args+=(--http "127.0.0.1:$http_port")
${srv_exec[@]+"${srv_exec[@]}"} env CYCLONEDDS_URI="file://$out/dds-server.xml" TSDSLAM_PEER="$bot_ip" \
  "$bin/tsdslam-server" "${srv_args[@]}" > "$out/server.log" 2>&1 &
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
# --blackout: scenario time 0 is a fixed Unix time (the robot's --epoch), a few seconds ahead for
# discovery, so that the cut falls at START_S of the robot's own time.
rm -f "$out/blackout.txt" "$out/before-map.pgm" "$out/before-map.yaml"
if [ -n "$blackout_at" ]; then
  epoch=$(python3 -c "import time; print(f'{time.time() + 8:.3f}')")
  robot_args+=(--epoch "$epoch")
fi
t_start=$(cut -d" " -f1 /proc/uptime)  # seconds since boot: immune to a step of the wall clock
${bot_exec[@]+"${bot_exec[@]}"} env CYCLONEDDS_URI="file://$out/dds-robot.xml" TSDSLAM_PEER="$srv_ip" \
  "$bin/tsdslam-robot" "${robot_args[@]}" > "$out/$robot.log" 2>&1 &
bot_pid=$!

unix_now() { date +%s.%N; }
sleep_until() { python3 -c "import sys, time; time.sleep(max(0.0, float(sys.argv[1]) - time.time()))" "$1"; }
# The blackout: the server's map 1 s before the cut (before-map.pgm/.yaml), the cut (loss 100 % both
# ways), the restore. DIR/blackout.txt holds the Unix times: "cut" once the link is dead, "back"
# just before it is restored (so that the measured recovery is never too short).
blackout() {
  local cut back
  sleep_until "$(python3 -c "print($epoch + $blackout_at - 1)")"
  for f in pgm yaml; do
    "${srv_exec[@]}" curl -sf -o "$out/before-map.$f" "http://127.0.0.1:$http_port/map.$f" || rm -f "$out/before-map.$f"
  done
  sleep_until "$(python3 -c "print($epoch + $blackout_at)")"
  "$here/link.sh" up --name "$name" --rate "$rate" --loss 100 --burst "$burst" --latency "$latency" >> "$out/link.log"
  cut=$(unix_now)
  sleep_until "$(python3 -c "print($cut + $blackout_for)")"
  back=$(unix_now)
  "$here/link.sh" up --name "$name" --rate "$rate" --loss "$loss" --burst "$burst" --latency "$latency" >> "$out/link.log"
  printf 'epoch %s\ncut %s\nback %s\n' "$epoch" "$cut" "$back" > "$out/blackout.txt"
}
if [ -n "$blackout_at" ]; then blackout & ctl_pid=$!; fi

# The robot ends by itself after its data (+ linger); a watchdog bounds a hung run.
limit=$(python3 -c "print(int(${duration:-40} + 90))")
status=0
( sleep "$limit"; kill -TERM "$bot_pid" 2>/dev/null ) & watchdog=$!
wait "$bot_pid" || status=$?
bot_pid=""
if [ -n "$ctl_pid" ]; then kill -TERM "$ctl_pid" 2>/dev/null || true; wait "$ctl_pid" 2>/dev/null || true; ctl_pid=""; fi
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
  "$t_start" "$t_end" "$((srv_tx1 - srv_tx0))" "$((bot_tx1 - bot_tx0))" "$(rate_bps "$rate")" \
  "${blackout_for:-0}" "${duration:-0}" "$bin" "$(realpath "$scenario")" <<'EOF' || status=1
import json, math, os, re, subprocess, sys
(out, robot, rate, loss, profile, scan_rate, eval_line, server_eval_line,
 t_start, t_end, down_bytes, up_bytes, rate_bps, blackout_for, duration, bin_dir, scenario_path) = sys.argv[1:]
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
def pgm(path):
    """(width, height, pixels) of a binary PGM; None when it cannot be read."""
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
    w, h = int(fields[1]), int(fields[2])
    return w, h, data[pos + 1:pos + 1 + w * h]
def occupied(path):
    image = pgm(path)
    return image[2].count(0) if image else None
robot_occ, server_occ = occupied(f"{out}/robot-map.pgm"), occupied(f"{out}/server/map.pgm")
if robot_occ is not None and server_occ:
    r["tiles_occupied_ratio"] = round(robot_occ / server_occ, 4)

# --blackout figures.
def load_map(prefix):
    """(occupied cell centres as integer world cells, resolution) of a map_server PGM + YAML."""
    image = pgm(prefix + ".pgm")
    try:
        yaml = open(prefix + ".yaml").read()
    except OSError:
        return None
    if image is None: return None
    w, h, pixels = image
    res = float(re.search(r'resolution: *([0-9.eE+-]+)', yaml).group(1))
    ox, oy = (float(v) for v in re.search(r'origin: *\[ *([0-9.eE+-]+) *, *([0-9.eE+-]+)', yaml).groups())
    # Row 0 of the image is the top (largest y); cells indexed from the world origin.
    x0, y0 = math.floor(ox / res + 0.5), math.floor(oy / res + 0.5)
    return {(x0 + i % w, y0 + h - 1 - i // w) for i, v in enumerate(pixels) if v == 0}, res
def kept(before, after):
    """Share of before's occupied cells occupied in after: exactly, and within 0.05 m (a wall's
    cells move by a cell or two as later scans refine it, with or without a blackout)."""
    if not before or not before[0] or after is None: return None, None
    b, a = before[0], after[0]
    k = max(1, round(0.05 / before[1]))
    exact = sum(1 for c in b if c in a)
    near = sum(1 for (x, y) in b if any((x + dx, y + dy) in a for dx in range(-k, k + 1) for dy in range(-k, k + 1)))
    return round(exact / len(b), 4), round(near / len(b), 4)
times = {}
try:
    for line in open(f"{out}/blackout.txt"):
        k, v = line.split()
        times[k] = float(v)
except OSError:
    pass
if float(blackout_for) > 0:
    ok_times = all(k in times for k in ("epoch", "cut", "back"))
    r["blackout_s"] = round(times["back"] - times["cut"], 2) if ok_times else None
    # Scenario (robot clock) times of the cut and the return. A pose's arrival is its scan's send
    # time (epoch + stamp: the robot sends on schedule) plus the latency the robot measured.
    poses = []  # (stamp, arrival, state)
    for m in re.finditer(r'seq \d+ t ([0-9.]+) pose \S+ \S+ \S+ state (\d+) latency ([0-9.naif-]+) ms', log):
        t, lat = float(m.group(1)), float(m.group(3))
        if math.isfinite(lat): poses.append((t, t + lat / 1e3, int(m.group(2))))
    if ok_times:
        cut_s, back_s = times["cut"] - times["epoch"], times["back"] - times["epoch"]
        r["blackout_start_s"], r["blackout_end_s"] = round(cut_s, 2), round(back_s, 2)
        after = [p for p in poses if p[0] > cut_s]
        first = min((p[1] for p in after), default=None)
        tracking = min((p[1] for p in after if p[2] == 1), default=None)
        # Poses that arrived while the link was cut (none can; a check of the cut itself).
        r["blackout_poses_during"] = sum(1 for p in poses if cut_s + 1.0 < p[1] < back_s)
        r["blackout_first_pose_after_s"] = round(first - back_s, 2) if first is not None else None
        r["blackout_tracking_after_s"] = round(tracking - back_s, 2) if tracking is not None else None
        # From 5 s after the return to the end: poses received per scan the schedule sent.
        scans_after = (float(duration) - (back_s + 5.0)) * scan_rate
        got = sum(1 for p in poses if p[0] >= back_s + 5.0)
        r["blackout_pose_ratio_after"] = round(got / scans_after, 3) if scans_after > 0 else None
        # ATE of the poses received for scans after the return.
        tum_after = f"{out}/{robot}.after.tum"
        with open(tum_after, "w") as f:
            for line in open(f"{out}/{robot}.tum"):
                if line.strip() and not line.startswith('#') and float(line.split()[0]) >= back_s:
                    f.write(line)
        if os.path.getsize(tum_after) > 0:
            e = subprocess.run([f"{bin_dir}/tsdslam-eval", tum_after, "--reference", f"{out}/{robot}.gt.tum",
                                "--max-stamp-gap", "0.001"], capture_output=True, text=True)
            a = ate(e.stdout + e.stderr)
            r["ate_after_blackout_rmse_m"] = a[0] if a else None
        else:
            r["ate_after_blackout_rmse_m"] = None
    m = re.search(rf"robot '{robot}': run (\d+) of its scans begins \(([^;]*);", srv)
    r["server_new_run_cause"] = m.group(2) if m else None
    r["server_runs"] = len(re.findall(rf"robot '{robot}': run \d+ of its scans begins", srv)) + 1
    before = load_map(f"{out}/before-map")
    r["map_occupied_before"] = len(before[0]) if before else None
    final = load_map(f"{out}/server/map")
    r["map_occupied_after"] = len(final[0]) if final else None
    kx, kn = kept(before, final)
    r["map_kept_exact_ratio"], r["map_kept_ratio"] = kx, kn
    kx, kn = kept(before, load_map(f"{out}/robot-map"))
    r["robot_map_kept_exact_ratio"], r["robot_map_kept_ratio"] = kx, kn
    # The walls the robot saw before the cut (rays from its true path, tsdslam-eval --walls-of)
    # that the final map still holds within 0.1 m: a robot that came back at a wrong pose and
    # drew over the map erases some of them.
    r["walls_before_cut_in_map_ratio"] = None
    if ok_times and final is not None:
        gt_before = f"{out}/{robot}.gt.before.tum"
        with open(gt_before, "w") as f:
            for line in open(f"{out}/{robot}.gt.tum"):
                if line.strip() and not line.startswith('#') and float(line.split()[0]) < cut_s:
                    f.write(line)
        world = os.path.join(os.path.dirname(scenario_path), re.search(r'^world: *(\S+)', open(scenario_path).read(), re.M).group(1))
        e = subprocess.run([f"{bin_dir}/tsdslam-eval", gt_before, "--walls-of", world, "--map", f"{out}/server/map.yaml"],
                           capture_output=True, text=True)
        m = re.search(r'walls seen: (\d+) points from \d+ poses, (\d+) in the map', e.stdout)
        if m and int(m.group(1)) > 0: r["walls_before_cut_in_map_ratio"] = round(int(m.group(2)) / int(m.group(1)), 4)
json.dump(r, open(f"{out}/result.json", "w"), indent=1)
print(json.dumps(r))
ok = r["ate_rmse_m"] is not None and received > 0
sys.exit(0 if ok else 1)
EOF
exit $status
