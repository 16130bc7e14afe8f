#!/usr/bin/env bash
# The lab case on one machine: two "hosts" (network namespaces this test
# creates, joined by a veth pair with private addresses it assigns) discover
# each other through a Fast DDS discovery server and exchange 1024x768 frames.
# Skips (exit 77, with the reason) where namespaces cannot be made.
set -u
PEER="$1"
ROOT="$2"
id=$$
A="semvs-lab-a-$id"; B="semvs-lab-b-$id"
net=$(( (id % 200) + 20 ))
IPA="10.251.$net.1"; IPB="10.251.$net.2"
LOG="${TMPDIR:-/tmp}/semvs-lab-$id"; mkdir -p "$LOG"

skip() { echo "SKIPPED: $*"; exit 77; }
cleanup() {
  [ -n "${SUBPID:-}" ] && kill "$SUBPID" 2>/dev/null
  [ -n "${DSPID:-}" ] && kill "$DSPID" 2>/dev/null
  ip netns pids "$A" 2>/dev/null | xargs -r kill 2>/dev/null
  ip netns pids "$B" 2>/dev/null | xargs -r kill 2>/dev/null
  ip netns del "$A" 2>/dev/null; ip netns del "$B" 2>/dev/null
}
trap cleanup EXIT

[ "$(id -u)" -eq 0 ] || skip "needs root to create network namespaces"
command -v ip >/dev/null || skip "iproute2 (ip) is not installed"
command -v fastdds >/dev/null || skip "fastdds CLI (fastdds-tools) is not installed"
ip netns add "$A" 2>"$LOG/err" || skip "cannot create a network namespace: $(cat "$LOG/err")"
ip netns add "$B" || skip "cannot create a second network namespace"
ip link add "veth-a-$id" type veth peer name "veth-b-$id" 2>"$LOG/err" || skip "cannot create a veth pair: $(cat "$LOG/err")"
ip link set "veth-a-$id" netns "$A"; ip link set "veth-b-$id" netns "$B"
ip -n "$A" addr add "$IPA/24" dev "veth-a-$id"; ip -n "$B" addr add "$IPB/24" dev "veth-b-$id"
for ns in "$A" "$B"; do ip -n "$ns" link set lo up; done
ip -n "$A" link set "veth-a-$id" up; ip -n "$B" link set "veth-b-$id" up
ip -n "$A" addr show "veth-a-$id" | grep -q "$IPA" || { echo "FAIL: address not assigned"; exit 1; }

# Host A runs the discovery server and the subscriber; host B the publisher.
ip netns exec "$A" fastdds discovery -i 0 -l "$IPA" -p 11811 >"$LOG/server.log" 2>&1 &
DSPID=$!
export ROS_DISCOVERY_SERVER="$IPA:11811" SEMVS_ROOT="$ROOT" SEMVS_DOMAIN=0
ip netns exec "$A" "$PEER" sub --profile semvs_lab --width 1024 --height 768 --count 3 >"$LOG/sub.log" 2>&1 &
SUBPID=$!
ip netns exec "$B" "$PEER" pub --profile semvs_lab --width 1024 --height 768 --count 3 >"$LOG/pub.log" 2>&1
pub=$?
wait "$SUBPID"; sub=$?; SUBPID=
echo "publisher exit $pub, subscriber exit $sub (logs in $LOG)"
cat "$LOG/sub.log" "$LOG/pub.log"
[ "$pub" -eq 0 ] && [ "$sub" -eq 0 ] || { cat "$LOG/server.log"; exit 1; }
grep -q "3 frames verified byte for byte" "$LOG/sub.log" || exit 1
echo "PASS: frames crossed between namespaces $A ($IPA) and $B ($IPB) via the discovery server"
