#!/usr/bin/env bash
# Runs the DDS publishing benchmark (publisher and subscriber in separate processes, loopback
# profile, reliable) and prints one JSON line per scenario:
#   one session at 10 kHz (every step of dt = 1e-4 s) and 100 sessions at 100 Hz each.
# usage: bench/dds/run_dds_bench.sh [BUILD_DIR] [SECONDS]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$root/build}"
seconds="${2:-10}"
profile="$root/server/dds/profiles/loopback.xml"
domain=151

run() {
  local sessions=$1 rate=$2
  local expected
  expected=$(awk -v s="$sessions" -v r="$rate" -v t="$seconds" 'BEGIN { printf "%d", s * r * t + 0.5 }')
  "$build/bench/dds/bench_dds_subscriber" --domain $domain --profile "$profile" \
      --expect "$expected" --timeout $((seconds + 30)) > /tmp/amsim_dds_bench_sub.$$ &
  local sub=$!
  local pub
  pub=$("$build/bench/dds/bench_dds_publisher" --domain $domain --profile "$profile" \
      --sessions "$sessions" --rate "$rate" --seconds "$seconds")
  wait $sub
  echo "{\"scenario\":\"$sessions x $rate Hz\",\"publisher\":$pub,\"subscriber\":$(cat /tmp/amsim_dds_bench_sub.$$)}"
  rm -f /tmp/amsim_dds_bench_sub.$$
}

run 1 10000
run 100 100
