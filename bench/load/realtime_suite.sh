#!/usr/bin/env bash
# Issue 21's real-time figures in one run, each with the floor probe beside it, with the
# server's defaults (archive and DDS on) and then with --realtime-priority 10: latest mode
# (1 and 50 sessions at 1 kHz over WebSocket and DDS, 1 session at 5 kHz), lockstep over
# both transports, capacity (N real-time sessions each streamed at 30 Hz) and fan-out
# (1000 clients on one session). One JSON line per measurement in OUT (default
# bench/results/realtime-suite-<date>.jsonl). Run it on a quiet machine: anything else
# running is in every figure.
#   bench/load/realtime_suite.sh [OUT] [--quick]
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-bench/results/realtime-suite-$(date -u +%Y%m%d-%H%M).jsonl}"
seconds=10
[[ "${2:-}" == "--quick" ]] && seconds=3
load() { node bench/load/load.mjs "$@" 2>/dev/null | grep '^{' | tee -a "$out"; }
: > "$out"
echo "{\"suite\":\"realtime\",\"date\":\"$(date -u +%FT%TZ)\",\"commit\":\"$(git rev-parse --short HEAD)\",\"cpu\":\"$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)\",\"cores\":$(nproc)}" | tee -a "$out"
for sched in "" "--realtime-priority 10"; do
  # shellcheck disable=SC2086  # $sched is zero or two words
  load latest 1 "$seconds" --controller node --encoding binary -- $sched
  load latest 1 "$seconds" --controller amsim --transport dds -- $sched
  load latest 50 "$seconds" --controller node --encoding binary -- $sched
  load latest 50 "$seconds" --controller amsim --transport websocket --encoding binary -- $sched
  load latest 50 "$seconds" --controller amsim --transport dds -- $sched
  load latest 1 "$seconds" --controller node --encoding binary --rate-hz 5000 -- $sched
done
load lockstep 50000
load lockstep 50000 --transport dds
for sched in "" "--realtime-priority 10"; do
  # shellcheck disable=SC2086
  load realtime 400 "$seconds" -- $sched
done
load fanout 1000 "$seconds"
echo "results in $out" >&2
