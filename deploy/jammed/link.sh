#!/usr/bin/env bash
# Emulates a slow, lossy radio link between two network namespaces (needs root; netem is not
# needed and not used).
#
#   tsds-srv-N (server side)  tsdsN-srv 10.77.N.1/24 <==veth==> tsdsN-bot 10.77.N.2/24  tsds-bot-N (robot side)
#
# Rate: tbf on the egress of BOTH veth ends (uplink and downlink limited alike).
# Loss: nftables netdev ingress filter on BOTH ends, "meta protocol ip numgen random mod 100 < PCT
#       counter drop" (IP frames only; ARP always passes), so each direction loses PCT % of frames.
#
# Usage: deploy/jammed/link.sh up    [--name N] [--rate RATE|none] [--loss PCT] [--burst BYTES] [--latency MS]
#        deploy/jammed/link.sh down  [--name N]
#        deploy/jammed/link.sh stats [--name N]     (tc -s qdisc, nft counters, veth byte counters)
#        deploy/jammed/link.sh check                (exit 0 if this machine can run it, else 77)
#   N        1..254, the third octet of the addresses and part of every name (default 1)
#   RATE     a tc rate, e.g. 256kbit, 1mbit, 64kbit; "none" = no rate limit (default 256kbit)
#   PCT      integer frame loss per direction, 0..100 (default 0)
#   BYTES    tbf bucket size (default 4000: about 3 full 1400 B datagrams at once, a small radio queue)
#   MS       tbf latency: the longest a frame may wait in the queue before it is dropped (default 300)
# "up" on a link that is already up only changes rate and loss (running processes keep going;
# --loss 100 on a link that is up is a blackout);
# "down" on a link that is not there does nothing. Exit codes: 0 ok, 2 bad arguments, 1 a command
# failed, 77 this machine cannot do it (not root, no ip netns, no tc tbf, no nft), with a message
# starting "skipping:".
set -euo pipefail

usage() { sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "link.sh: $*" >&2; exit 1; }
skip() { echo "skipping: $*" >&2; exit 77; }

cmd="${1:-}"
[ $# -gt 0 ] && shift
case "$cmd" in
  -h|--help|help) usage; exit 0 ;;
  up|down|stats|check) ;;
  "") usage >&2; exit 2 ;;
  *) echo "link.sh: unknown command '$cmd' (up, down, stats, check; see --help)" >&2; exit 2 ;;
esac

name=1 rate=256kbit loss=0 burst=4000 latency=300
while [ $# -gt 0 ]; do
  case "$1" in
    --name) name="${2:?--name needs a value}"; shift 2 ;;
    --rate) rate="${2:?--rate needs a value}"; shift 2 ;;
    --loss) loss="${2:?--loss needs a value}"; shift 2 ;;
    --burst) burst="${2:?--burst needs a value}"; shift 2 ;;
    --latency) latency="${2:?--latency needs a value}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "link.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ "$name" =~ ^[0-9]+$ ]] && [ "$name" -ge 1 ] && [ "$name" -le 254 ] ||
  { echo "link.sh: --name must be an integer 1..254, got '$name'" >&2; exit 2; }
[[ "$loss" =~ ^[0-9]+$ ]] && [ "$loss" -le 100 ] ||
  { echo "link.sh: --loss must be an integer percentage 0..100, got '$loss'" >&2; exit 2; }
[ "$rate" = none ] || [[ "$rate" =~ ^[0-9]+(\.[0-9]+)?([kKmMgG]?(bit|bps))$ ]] ||
  { echo "link.sh: --rate must look like 256kbit, 1mbit or none, got '$rate'" >&2; exit 2; }
[[ "$burst" =~ ^[0-9]+$ ]] || { echo "link.sh: --burst must be bytes, got '$burst'" >&2; exit 2; }
[[ "$latency" =~ ^[0-9]+$ ]] || { echo "link.sh: --latency must be milliseconds, got '$latency'" >&2; exit 2; }

srv_ns="tsds-srv-$name" bot_ns="tsds-bot-$name"
srv_if="tsds${name}-srv" bot_if="tsds${name}-bot"
srv_ip="10.77.$name.1" bot_ip="10.77.$name.2"

# Whether this machine can build the link at all; exits 77 with the reason when it cannot.
check_capability() {
  [ "$(id -u)" -eq 0 ] || skip "the jammed-link harness needs root (network namespaces, tc, nftables); running as uid $(id -u)"
  command -v ip >/dev/null || skip "'ip' not found (apt-get install -y iproute2)"
  command -v tc >/dev/null || skip "'tc' not found (apt-get install -y iproute2)"
  command -v nft >/dev/null || skip "'nft' not found (apt-get install -y nftables)"
  local probe="tsds-probe-$$"
  ip netns add "$probe" 2>/dev/null || skip "cannot create network namespaces here ('ip netns add' failed: no CAP_SYS_ADMIN or no /run/netns)"
  local ok=1 why=""
  if ! ip -n "$probe" link add p0 type veth peer name p1 2>/dev/null; then
    ok=0 why="cannot create a veth pair (no veth support)"
  elif ! ip netns exec "$probe" tc qdisc add dev p0 root tbf rate 1mbit burst 4000 latency 100ms 2>/dev/null; then
    ok=0 why="tc tbf is not available (kernel without sch_tbf)"
  elif ! ip netns exec "$probe" nft -f - 2>/dev/null <<EOF
table netdev tsdsprobe {
  chain in {
    type filter hook ingress device p1 priority 0; policy accept;
    meta protocol ip numgen random mod 100 < 10 counter drop
  }
}
EOF
  then
    ok=0 why="nftables netdev ingress filtering is not available (kernel without nf_tables netdev or numgen)"
  fi
  ip netns del "$probe" 2>/dev/null || true
  [ "$ok" = 1 ] || skip "$why"
}

ns_exists() { ip netns list 2>/dev/null | awk '{print $1}' | grep -qx "$1"; }

link_down() {
  local n
  for n in "$srv_ns" "$bot_ns"; do
    if ns_exists "$n"; then
      # Processes still inside keep a namespace's veth alive: say so instead of failing silently.
      local pids
      pids=$(ip netns pids "$n" 2>/dev/null | tr '\n' ' ')
      [ -z "$pids" ] || echo "link.sh: warning: processes still in $n: $pids(the link is removed anyway)" >&2
      ip netns del "$n" || die "cannot delete namespace $n"
    fi
  done
  # A veth left in the root namespace by an interrupted "up".
  for n in "$srv_if" "$bot_if"; do
    ip link show "$n" >/dev/null 2>&1 && ip link del "$n" 2>/dev/null || true
  done
  return 0
}

# Rate and loss on one side: tbf on the egress of $2 in namespace $1, nft drop on its ingress.
shape_side() {
  local ns="$1" dev="$2"
  if [ "$rate" = none ]; then
    ip netns exec "$ns" tc qdisc del dev "$dev" root 2>/dev/null || true
  else
    ip netns exec "$ns" tc qdisc replace dev "$dev" root tbf rate "$rate" burst "$burst" latency "${latency}ms" ||
      die "tc tbf on $dev in $ns failed (rate '$rate', burst $burst, latency ${latency}ms)"
  fi
  # Two counters: every IP frame that arrived, and those dropped on purpose. 100 % is every frame
  # (numgen's "mod 100" values are 0..99: "< 100" is out of its range). The table is replaced in
  # one nft transaction: no frame passes unfiltered while the loss changes (a blackout begins).
  local drop="numgen random mod 100 < $loss"
  [ "$loss" != 100 ] || drop=""
  ip netns exec "$ns" nft -f - <<EOF || die "nft ingress filter on $dev in $ns failed"
table netdev jam
delete table netdev jam
table netdev jam {
  chain in {
    type filter hook ingress device $dev priority 0; policy accept;
    meta protocol ip counter comment "ip frames in"
    meta protocol ip $drop counter drop comment "dropped (loss $loss %)"
  }
}
EOF
}

link_up() {
  if ! { ns_exists "$srv_ns" && ns_exists "$bot_ns" &&
         ip -n "$srv_ns" link show "$srv_if" >/dev/null 2>&1 &&
         ip -n "$bot_ns" link show "$bot_if" >/dev/null 2>&1; }; then
    link_down  # a partial leftover
    ip netns add "$srv_ns" || die "cannot create namespace $srv_ns"
    ip netns add "$bot_ns" || { ip netns del "$srv_ns"; die "cannot create namespace $bot_ns"; }
    ip link add "$srv_if" netns "$srv_ns" type veth peer name "$bot_if" netns "$bot_ns" ||
      { link_down; die "cannot create the veth pair $srv_if/$bot_if"; }
    ip -n "$srv_ns" addr add "$srv_ip/24" dev "$srv_if"
    ip -n "$bot_ns" addr add "$bot_ip/24" dev "$bot_if"
    local ns dev
    for ns in "$srv_ns" "$bot_ns"; do
      ip -n "$ns" link set lo up
      # IPv4 only: no IPv6 router solicitations or DAD on the emulated link.
      ip netns exec "$ns" sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1 || true
    done
    ip -n "$srv_ns" link set "$srv_if" up multicast on
    ip -n "$bot_ns" link set "$bot_if" up multicast on
    # Segmentation offloads would hand tbf frames larger than the bucket; UDP here is < MTU anyway.
    if command -v ethtool >/dev/null; then
      ip netns exec "$srv_ns" ethtool -K "$srv_if" tso off gso off gro off >/dev/null 2>&1 || true
      ip netns exec "$bot_ns" ethtool -K "$bot_if" tso off gso off gro off >/dev/null 2>&1 || true
    fi
  fi
  shape_side "$srv_ns" "$srv_if"
  shape_side "$bot_ns" "$bot_if"
  # Static neighbours: no ARP on the emulated link (a lost ARP would stall discovery for seconds).
  local srv_mac bot_mac
  srv_mac=$(ip -n "$srv_ns" -o link show "$srv_if" | sed -n 's/.*link\/ether \([0-9a-f:]*\).*/\1/p')
  bot_mac=$(ip -n "$bot_ns" -o link show "$bot_if" | sed -n 's/.*link\/ether \([0-9a-f:]*\).*/\1/p')
  ip -n "$srv_ns" neigh replace "$bot_ip" lladdr "$bot_mac" dev "$srv_if" nud permanent
  ip -n "$bot_ns" neigh replace "$srv_ip" lladdr "$srv_mac" dev "$bot_if" nud permanent
  echo "link $name up: $srv_ns ($srv_if $srv_ip) <-> $bot_ns ($bot_if $bot_ip), rate $rate, loss $loss % per direction"
}

link_stats() {
  local ns dev
  for pair in "$srv_ns:$srv_if" "$bot_ns:$bot_if"; do
    ns="${pair%%:*}" dev="${pair##*:}"
    ns_exists "$ns" || { echo "link.sh: namespace $ns does not exist (link $name is down)" >&2; return 1; }
    echo "== $ns $dev: tx_bytes $(ip netns exec "$ns" cat /sys/class/net/$dev/statistics/tx_bytes)" \
         "tx_packets $(ip netns exec "$ns" cat /sys/class/net/$dev/statistics/tx_packets)" \
         "rx_bytes $(ip netns exec "$ns" cat /sys/class/net/$dev/statistics/rx_bytes)" \
         "rx_packets $(ip netns exec "$ns" cat /sys/class/net/$dev/statistics/rx_packets)"
    ip netns exec "$ns" tc -s qdisc show dev "$dev"
    ip netns exec "$ns" nft list table netdev jam 2>/dev/null | grep counter || true
    # UDP receive-buffer overflows in this namespace (datagrams the kernel dropped at a socket).
    ip netns exec "$ns" awk '/^Udp:/ { if (!h) { split($0, k); h = 1 } else { split($0, v);
      for (i = 2; i <= NF; i++) if (k[i] ~ /InDatagrams|RcvbufErrors|SndbufErrors|InErrors|OutDatagrams/) printf "%s %s ", k[i], v[i]; print "" } }' /proc/net/snmp
  done
}

case "$cmd" in
  check) check_capability; echo "link.sh: this machine can run the jammed-link harness" ;;
  up) check_capability; link_up ;;
  down)
    [ "$(id -u)" -eq 0 ] || skip "the jammed-link harness needs root; running as uid $(id -u)"
    link_down; echo "link $name down" ;;
  stats) link_stats ;;
esac
