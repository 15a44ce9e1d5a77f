#!/usr/bin/env bash
# Builds the fuzz target with clang in BUILD_DIR and runs it for SECONDS (default 20) on a
# copy of the seed corpus (so new inputs stay out of the repository). Used by ctest.
set -euo pipefail
build_dir="$1"
seconds="${2:-20}"
here="$(cd "$(dirname "$0")" && pwd)"
# clang 16 when present (clang 14 cannot capture structured bindings in lambdas, which
# the project's C++20 code does), else the default clang++.
compiler="$(command -v clang++-16 || command -v clang++)"
cmake -S "$here" -B "$build_dir" -DCMAKE_CXX_COMPILER="$compiler" >/dev/null
cmake --build "$build_dir" -j "${AMSIM_JOBS:-2}" --target fuzz_api
mkdir -p "$build_dir/corpus"
cp -n "$here"/corpus/* "$build_dir/corpus/" || true
# A fixed seed keeps the ctest run repeatable (the same inputs every time); longer runs on
# demand (see CMakeLists.txt) use fresh seeds to find new bugs. AMSIM_FUZZ_SEED overrides.
seed="${AMSIM_FUZZ_SEED:-1}"
# Leak checks happen at exit and the fixture's sessions live for the whole run.
cd "$build_dir"  # crash-* reproducers land here, not in the source tree
# The fixture's archive directory (amsim-fuzz-archive-*) lives in the build dir; removed on exit.
trap 'rm -rf "$build_dir"/amsim-fuzz-archive-*' EXIT
ASAN_OPTIONS=detect_leaks=0 "$build_dir/fuzz_api" -seed="$seed" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
  -print_final_stats=1 "$build_dir/corpus"
