#!/usr/bin/env bash
# An example run stopped by SIGTERM after SECONDS of wall time and continued by running
# its run.sh again (which resumes from the checkpoint): the example's check.py then
# asserts that the resumed run gives the README's numbers, those of an uninterrupted run.
# Usage: interrupt_and_resume.sh SECONDS RUN_SH OUT [ARGS...]
set -uo pipefail
secs=$1 run=$2 out=$3
shift 3
rm -rf "$out"
timeout --preserve-status -s TERM "$secs" bash "$run" "$out" "$@"
rc=$?
if [[ $rc -ne 143 ]]; then
  echo "interrupt_and_resume: the run should have been stopped by SIGTERM (exit 143) after $secs s, got exit $rc" >&2
  exit 1
fi
if [[ ! -f "$out/checkpoint.bin" ]]; then
  echo "interrupt_and_resume: the stopped run left no checkpoint in $out" >&2
  exit 1
fi
bash "$run" "$out" "$@" || exit 1
if ! grep -q '"resumed_from_turn"' "$out/summary.json"; then
  echo "interrupt_and_resume: $out/summary.json does not say the run was resumed" >&2
  exit 1
fi
echo "interrupt_and_resume: stopped after $secs s, resumed, complete"
