#!/usr/bin/env bash
# Runs one libFuzzer target for a bounded time over the repo's seed corpus.
# New inputs go to a scratch dir (the repo's corpus is never written), which
# is also the working directory (a table whose check creates a directory
# creates it there); a crash leaves its input in build/test-logs/fuzz/ and
# fails the test.
#   run_fuzz.sh BINARY CORPUS_DIR SECONDS LOG_DIR
set -euo pipefail
bin="$(realpath "$1")"; corpus="$(realpath "$2")"; seconds="$3"; logs="$4"
mkdir -p "$logs"
logs="$(realpath "$logs")"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
mkdir -p "$scratch/new" "$scratch/cwd"
cd "$scratch/cwd"
"$bin" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
  -artifact_prefix="$logs/$(basename "$bin")-" "$scratch/new" "$corpus"
