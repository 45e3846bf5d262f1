#!/usr/bin/env bash
# One bounded fuzz run: FUZZER SEEDS WORK SECONDS [ASAN_RUNTIME]. The corpus grows in WORK/corpus (not in
# git); a crash leaves WORK/crash-* and fails the test (the input is then a regression
# test to add). Exit 0 only when the fuzzer ran its time without finding anything.
set -u
fuzzer=$1 seeds=$2 work=$3 seconds=$4
mkdir -p "$work/corpus"
# The shared sanitizer runtime of the build (-shared-libsan) must come first.
[ -n "${5:-}" ] && export LD_PRELOAD=$5
export ASAN_OPTIONS=detect_leaks=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
"$fuzzer" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
  -artifact_prefix="$work/" "$work/corpus" "$seeds" > "$work/log" 2>&1
rc=$?
tail -n 25 "$work/log"
if [ $rc -ne 0 ]; then
  echo "fuzzer found a defect (exit $rc); reproduce with: $fuzzer $work/crash-*"
  exit 1
fi
grep -q "Done [0-9]* runs" "$work/log" || { echo "the fuzzer did not finish its run"; exit 1; }
