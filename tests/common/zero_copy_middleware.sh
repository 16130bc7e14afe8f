#!/usr/bin/env bash
# Middleware delivery and frames rendered in place, one host: the publisher
# renders every zero-copy frame straight into a loaned sample
# (ZeroCopyFrameWriter::Loan); a zero-copy reader whose handler runs on Fast
# DDS's data-sharing listener thread (--delivery middleware), an auto reader
# with the same delivery (best-effort zero-copy reader: it must end on the
# zero-copy path, its copying reader dropped) and a copying reader each
# verify every frame byte for byte, for one size of each plain class.
set -u
PEER="$1"
LOG="${TMPDIR:-/tmp}/semvs-zero-copy-mw-$$"; mkdir -p "$LOG"
export SEMVS_DOMAIN=$(( 110 + $$ % 40 ))
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; }
trap cleanup EXIT

run_case() {  # width height encoding count
  local w=$1 h=$2 enc=$3 n=$4 tag="$1x$2-$3" rc=0
  local common=(--width "$w" --height "$h" --encoding "$enc" --count "$n")
  "$PEER" sub --transport zero-copy --expect-path zero-copy --delivery middleware "${common[@]}" >"$LOG/$tag-zc.log" 2>&1 & local zc=$!
  "$PEER" sub --transport auto --expect-path zero-copy --delivery middleware "${common[@]}" >"$LOG/$tag-auto.log" 2>&1 & local au=$!
  "$PEER" sub --transport copy --expect-path copy "${common[@]}" >"$LOG/$tag-copy.log" 2>&1 & local cp=$!
  pids=("$zc" "$au" "$cp")
  "$PEER" pub --fill in-place --zero-copy-readers 2 --copy-readers 2 "${common[@]}" >"$LOG/$tag-pub.log" 2>&1 || rc=1
  for p in "$zc" "$au" "$cp"; do wait "$p" || rc=1; done
  pids=()
  cat "$LOG/$tag"-*.log
  for f in zc auto copy; do grep -q "sub: $n frames verified byte for byte" "$LOG/$tag-$f.log" || rc=1; done
  grep -q "delivery middleware" "$LOG/$tag-zc.log" || rc=1
  [ "$rc" -eq 0 ] && echo "PASS $tag" || echo "FAIL $tag (logs in $LOG)"
  return "$rc"
}

status=0
run_case 512 512 mono8 20 || status=1
run_case 640 480 mono16 20 || status=1
run_case 2048 2048 mono8 5 || status=1
exit "$status"
