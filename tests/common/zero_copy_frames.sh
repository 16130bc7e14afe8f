#!/usr/bin/env bash
# Zero-copy and copying readers on the same frames, one host: a zero-copy
# reader, a copying reader and an auto reader (which must end on the
# zero-copy path with its copying reader dropped) each verify every frame
# byte for byte, for one size of each plain class (S, M with mono16, L).
set -u
PEER="$1"
LOG="${TMPDIR:-/tmp}/semvs-zero-copy-$$"; mkdir -p "$LOG"
export SEMVS_DOMAIN=$(( 150 + $$ % 40 ))
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; }
trap cleanup EXIT

run_case() {  # width height encoding count
  local w=$1 h=$2 enc=$3 n=$4 tag="$1x$2-$3" rc=0
  "$PEER" sub --transport zero-copy --expect-path zero-copy --width "$w" --height "$h" --encoding "$enc" --count "$n" >"$LOG/$tag-zc.log" 2>&1 & local zc=$!
  "$PEER" sub --transport copy --expect-path copy --width "$w" --height "$h" --encoding "$enc" --count "$n" >"$LOG/$tag-copy.log" 2>&1 & local cp=$!
  "$PEER" sub --transport auto --expect-path zero-copy --width "$w" --height "$h" --encoding "$enc" --count "$n" >"$LOG/$tag-auto.log" 2>&1 & local au=$!
  pids=("$zc" "$cp" "$au")
  "$PEER" pub --zero-copy-readers 2 --copy-readers 2 --width "$w" --height "$h" --encoding "$enc" --count "$n" >"$LOG/$tag-pub.log" 2>&1 || rc=1
  for p in "$zc" "$cp" "$au"; do wait "$p" || rc=1; done
  pids=()
  cat "$LOG/$tag"-*.log
  for f in zc copy auto; do grep -q "sub: $n frames verified byte for byte" "$LOG/$tag-$f.log" || rc=1; done
  [ "$rc" -eq 0 ] && echo "PASS $tag" || echo "FAIL $tag (logs in $LOG)"
  return "$rc"
}

status=0
run_case 512 512 mono8 20 || status=1
run_case 640 480 mono16 20 || status=1
run_case 2048 2048 mono8 5 || status=1
exit "$status"
