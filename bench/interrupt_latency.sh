#!/usr/bin/env bash
# How long `posemap train` takes to stop after Ctrl-C / SIGTERM (issue 14):
# trains on ../shared/bench/large3459.txt (dense, N = 3459, the size where one
# iteration takes ~10 s) and on the same matrix with the sparse model, sends
# SIGINT a few seconds in, and prints the seconds from the signal to the exit
# and the model written.  Usage: bench/interrupt_latency.sh [BUILD_DIR] [DELAY]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
delay=${2:-8}
data=$here/../shared/bench/large3459.txt
[ -f "$data" ] || { echo "interrupt_latency: $data is absent (the shared bench data)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for kind in dense sparse; do
  "$build/posemap" train --matrix "$data" --model "$kind" --iterations 100000 -o "$tmp/$kind.json" \
    2>"$tmp/$kind.log" &
  pid=$!
  sleep "$delay"
  t0=$(date +%s.%N)
  kill -INT "$pid"
  rc=0
  wait "$pid" || rc=$?
  t1=$(date +%s.%N)
  iters=$(grep -o '"iterations": *[0-9]*' "$tmp/$kind.json" 2>/dev/null | head -1 | grep -o '[0-9]*$' || echo "?")
  printf '%-6s N=3459: stopped %.2f s after SIGINT (exit %d), model written after %s iterations\n' \
    "$kind" "$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')" "$rc" "$iters"
done
