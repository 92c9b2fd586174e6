#!/usr/bin/env bash
# A bounded libFuzzer pass over every fuzz target: each runs a fixed number
# of inputs (not a time: the same work on any machine), under ASan and
# UBSan, from the seed corpus in the tree. New inputs go to a scratch
# directory, never into the tree; a crash leaves its input in $BUILD/fuzz-out
# and fails the pass.
#   tests/fuzz/libfuzzer.sh BUILD_DIR [RUNS_SCALE]
# RUNS_SCALE multiplies every target's runs (default 1).
set -euo pipefail
build=$1
scale=${2:-1}
src=$(cd "$(dirname "$0")" && pwd)
out=$build/fuzz-out
mkdir -p "$out"

# Inputs per target: what the target decodes per input sets its cost
# (a still: milliseconds; a number: microseconds).
declare -A runs=(
  [image]=30000
  [calibration]=30000
  [numbers]=300000
  [measure]=300000
)

export CV_IO_MAX_IMAGE_PIXELS=16777216 G_DEBUG=fatal-criticals
export LSAN_OPTIONS="suppressions=$src/../lsan.supp:print_suppressions=0"
export ASAN_OPTIONS="fast_unwind_on_malloc=0:detect_odr_violation=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"

status=0
for t in image calibration numbers measure; do
  n=$((runs[$t] * scale))
  scratch=$(mktemp -d)
  log=$out/fuzz-$t.log
  # scratch first: libFuzzer writes what it finds into the first directory
  if "$build/tests/fuzz/fuzz-$t" -runs="$n" -seed=1 -timeout=30 \
      -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$out/$t-" "$scratch" "$src/corpus/$t" \
      >"$log" 2>&1; then
    result=ok
  else
    result=FAILED
    status=1
  fi
  executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  echo "libfuzzer: fuzz-$t: ${executed:-?} inputs, $result ($log)"
  rm -rf "$scratch"
done
exit $status
