#!/usr/bin/env bash
# Runs every benchmark program of the dev build and prints medians of 5 repetitions.
# Usage: bash bench/run.sh [FILTER_REGEX]   (from the repository root, after `make build`)
set -euo pipefail
cd "$(dirname "$0")/.."
filter="${1:-.}"
status=0
for b in build/dev/bench/*_bench; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" --benchmark_filter="$filter" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
       --benchmark_display_aggregates_only=true 2>&1 | grep -E '_median|^Benchmark|^-|ratio|peer' || status=1
done
exit $status
