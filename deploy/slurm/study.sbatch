#!/usr/bin/env bash
# One shard of an amsim study per array task:
#   sbatch --array=0-<N-1> deploy/slurm/study.sbatch SPEC.json OUT_DIR [SHARDS]
# Task I runs the runs with index % N == I into OUT_DIR/shard-I/ (OUT_DIR on a file system
# every node sees); then `amsim study merge --out MERGED OUT_DIR/shard-*`. SHARDS (default:
# the array's task count) must be given when rerunning only some tasks, e.g.
#   sbatch --array=3,7 deploy/slurm/study.sbatch SPEC.json OUT_DIR 16
# A rerun task resumes its shard: finished runs are kept, not recomputed.
#SBATCH --job-name=amsim-study
#SBATCH --cpus-per-task=2
#SBATCH --output=amsim-study-%A_%a.out
set -euo pipefail

if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: sbatch --array=0-<N-1> study.sbatch SPEC.json OUT_DIR [SHARDS]" >&2
  exit 2
fi
spec=$1
out=$2
task=${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=0-<N-1>}
shards=${3:-${SLURM_ARRAY_TASK_COUNT:?}}

# sbatch runs a copy of this script from slurmd's spool folder, so $0 says nothing about
# the checkout: take AMSIM_BIN, else the checkout sbatch was called from.
submit_dir=${SLURM_SUBMIT_DIR:-$PWD}
if [ -n "${AMSIM_BIN:-}" ]; then
  amsim=$AMSIM_BIN
else
  amsim=""
  dir=$submit_dir
  while [ "$dir" != / ]; do
    if [ -x "$dir/build/amsim" ]; then amsim=$dir/build/amsim; break; fi
    dir=$(dirname "$dir")
  done
  if [ -z "$amsim" ]; then
    amsim=$(command -v amsim || true)
  fi
fi
if [ -z "$amsim" ] || [ ! -x "$amsim" ]; then
  echo "study.sbatch: no amsim binary: set AMSIM_BIN, or submit from the checkout holding build/amsim" >&2
  exit 2
fi

# Relative paths are the submitter's.
case $spec in /*) ;; *) spec=$submit_dir/$spec ;; esac
case $out in /*) ;; *) out=$submit_dir/$out ;; esac

exec "$amsim" study "$spec" --out "$out/shard-$task" --shard "$task/$shards" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}"
