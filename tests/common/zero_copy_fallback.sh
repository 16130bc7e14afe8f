#!/usr/bin/env bash
# A reader on another "host" falls back to the copying path. Two network
# namespaces made here, joined by a veth pair; the second also gets its own
# /dev/shm (a private mount namespace with a fresh tmpfs), as another
# machine would: there the auto reader can never match the zero-copy
# writer and must verify every frame from the copying topic, while an auto
# reader beside the writer verifies them all in place. Discovery: the
# semvs_lab profile (UDP on the namespaces' interfaces only). Skips (exit 77)
# where namespaces cannot be made.
set -u
PEER="$1"
id=$$
A="semvs-zcf-a-$id"; B="semvs-zcf-b-$id"
net=$(( (id % 200) + 20 ))
IPA="10.253.$net.1"; IPB="10.253.$net.2"
LOG="${TMPDIR:-/tmp}/semvs-zcf-$id"; mkdir -p "$LOG"
export SEMVS_DOMAIN=$(( 100 + id % 40 ))
unset ROS_DISCOVERY_SERVER

skip() { echo "SKIPPED: $*"; exit 77; }
cleanup() {
  for ns in "$A" "$B"; do ip netns pids "$ns" 2>/dev/null | xargs -r kill 2>/dev/null; done
  ip netns del "$A" 2>/dev/null; ip netns del "$B" 2>/dev/null
}
trap cleanup EXIT

[ "$(id -u)" -eq 0 ] || skip "needs root to create network namespaces"
command -v ip >/dev/null || skip "iproute2 (ip) is not installed"
command -v unshare >/dev/null || skip "unshare (util-linux) is not installed"
ip netns add "$A" 2>"$LOG/err" || skip "cannot create a network namespace: $(cat "$LOG/err")"
ip netns add "$B" || skip "cannot create a second network namespace"
ip -n "$A" link add "vzca$id" type veth peer name "vzcb$id" netns "$B" 2>"$LOG/err" || skip "cannot create a veth pair: $(cat "$LOG/err")"
ip -n "$A" addr add "$IPA/24" dev "vzca$id"; ip -n "$B" addr add "$IPB/24" dev "vzcb$id"
for ns in "$A" "$B"; do ip -n "$ns" link set lo up; done
ip -n "$A" link set "vzca$id" up; ip -n "$B" link set "vzcb$id" up
# SIMPLE discovery multicasts: route it onto the veth (inside the namespaces only).
ip -n "$A" route add 224.0.0.0/4 dev "vzca$id"; ip -n "$B" route add 224.0.0.0/4 dev "vzcb$id"
ip netns exec "$B" unshare -m sh -c 'mount -t tmpfs tmpfs /dev/shm && true' 2>"$LOG/err" || skip "cannot give the second namespace its own /dev/shm: $(cat "$LOG/err")"

W=1024; H=768; N=15
COMMON="--profile semvs_lab --width $W --height $H --count $N"
ip netns exec "$B" unshare -m sh -c "mount -t tmpfs tmpfs /dev/shm && exec $PEER sub --transport auto --expect-path copy $COMMON" >"$LOG/remote.log" 2>&1 &
REMOTE=$!
ip netns exec "$A" "$PEER" sub --transport auto --expect-path zero-copy $COMMON >"$LOG/local.log" 2>&1 &
LOCAL=$!
ip netns exec "$A" "$PEER" pub --zero-copy-readers 1 --copy-readers 2 $COMMON >"$LOG/pub.log" 2>&1
pub=$?
wait "$REMOTE"; remote=$?
wait "$LOCAL"; local_rc=$?
cat "$LOG/pub.log" "$LOG/local.log" "$LOG/remote.log"
echo "publisher exit $pub, local reader exit $local_rc, remote reader exit $remote (logs in $LOG)"
[ "$pub" -eq 0 ] && [ "$remote" -eq 0 ] && [ "$local_rc" -eq 0 ] || exit 1
grep -q "sub: $N frames verified byte for byte (zero-copy 0, copied $N" "$LOG/remote.log" || exit 1
grep -q "copy reader dropped" "$LOG/local.log" || exit 1
echo "PASS: the reader in $B (own /dev/shm) fell back to the copying path; the one in $A took frames in place"
