#!/usr/bin/env bash
# The instruction-set levels (src/sextant/dispatch/isa_level.hpp, docs/developing.md):
# - the launcher starts sextant-LEVEL from its own folder as the same process (arguments,
#   exit status, signals, PID pass through) and refuses, exit 2 with the reason, a level
#   not built or a program missing;
# - the launcher and the levels' code: no AVX (ymm/zmm registers) in the launcher, nor in
#   an x86-64 (baseline) program; an x86-64-v4 program uses the AVX-512 registers (the
#   disassembly check sees them);
# - on older CPUs, emulated by qemu-user (the CPU models qemu64: x86-64 baseline; Nehalem:
#   x86-64-v2; Haswell: x86-64-v3), the launcher detects the CPU's level and starts the
#   build's best level that CPU runs, or refuses (exit 2) when the build holds none,
#   instead of an illegal instruction.
# Usage: test_levels.sh BUILD_DIR
set -u
BUILD=$(realpath "$1")
source "$(dirname "$0")/harness.sh"
L="$BUILD/sextant"
IFS=, read -r -a levels < "$BUILD/python/sextant/_levels.txt"
best=${levels[${#levels[@]}-1]}
"$L" --version > "$T/v" 2>&1 && grep -Eq "^sextant [0-9.]+ \(.*; [a-z0-9-]+, [0-9]+ SIMD lanes\)$" "$T/v" \
  && ok "--version names the level: $(cat "$T/v")" || bad "--version: $(cat "$T/v")"

# The launcher beside fake level programs that report what they were given.
mkdir -p "$T/bin"
cp "$L" "$T/bin/sextant"
for l in "${levels[@]}"; do
  printf '#!/bin/sh\necho "%s pid $$ argc $# [$1] [$2]"\n[ "$1" = term ] && kill -TERM $$\nexit 7\n' "$l" \
    > "$T/bin/sextant-$l"
  chmod +x "$T/bin/sextant-$l"
done
out=$("$T/bin/sextant" "a b" c); rc=$?
[ $rc -eq 7 ] && [ "${out%% pid*}" != "$out" ] && grep -q "argc 2 \[a b\] \[c\]" <<< "$out" \
  && ok "arguments and exit status pass through ($out, rc $rc)" || bad "launcher: '$out' rc $rc"
chosen=${out%% pid*}
"$T/bin/sextant" term > "$T/pid" & pid=$!
wait $pid; rc=$?
[ $rc -eq 143 ] && grep -q "pid $pid " "$T/pid" && ok "the same process: PID $pid, SIGTERM's status 143" \
  || bad "process: rc $rc, $(cat "$T/pid") (launcher PID $pid)"
[ "$(sed -E 's/.*; ([a-z0-9-]+), .*/\1/' "$T/v")" = "$chosen" ] && ok "the real program is the level chosen ($chosen)" \
  || bad "--version says $(cat "$T/v"), the launcher chose $chosen"
for l in "${levels[@]}"; do
  SEXTANT_LEVEL=$l "$T/bin/sextant" > "$T/o"; grep -q "^$l pid" "$T/o" && ok "SEXTANT_LEVEL=$l starts it" \
    || bad "SEXTANT_LEVEL=$l: $(cat "$T/o")"
done
built=$(IFS=,; echo "${levels[*]}"); built=${built//,/, }
expect2 "SEXTANT_LEVEL naming a level not built" "is not a level of this build (built: $built)" \
  env SEXTANT_LEVEL=x86-64-v9 "$T/bin/sextant" --version
rm "$T/bin/sextant-$chosen"
expect2 "the chosen level's program missing" "cannot start $T/bin/sextant-$chosen (the build for this CPU)" \
  "$T/bin/sextant" --version

# The disassembly: AVX registers in x86-64-v4 code, none in the launcher or baseline code.
avx() { objdump -d --no-show-raw-insn "$1" | grep -cE '%[yz]mm[0-9]'; }
n=$(avx "$L"); [ "$n" -eq 0 ] && ok "launcher: no AVX instruction" || bad "launcher: $n AVX instructions"
for l in "${levels[@]}"; do
  n=$(avx "$BUILD/sextant-$l")
  case $l in
    x86-64|x86-64-v2) [ "$n" -eq 0 ] && ok "sextant-$l: no AVX instruction" || bad "sextant-$l: $n AVX instructions";;
    x86-64-v4) z=$(objdump -d --no-show-raw-insn "$BUILD/sextant-$l" | grep -cE '%zmm[0-9]')
               [ "$z" -gt 0 ] && ok "sextant-$l: $z AVX-512 instructions (the check sees them)" \
                 || bad "sextant-$l: no zmm register";;
  esac
done

# Older CPUs, emulated: the launcher's detection and choice.
if ! command -v qemu-x86_64 > /dev/null; then bad "qemu-x86_64 not installed (scripts/install-deps.sh: qemu-user)"; finish; exit; fi
rank() { case $1 in x86-64) echo 0;; x86-64-v2) echo 1;; x86-64-v3) echo 2;; x86-64-v4) echo 3;; native) echo 9;; esac; }
for model in qemu64:x86-64 Nehalem:x86-64-v2 Haswell:x86-64-v3; do
  cpu=${model%%:*}; runs=${model#*:}
  want=""
  for l in "${levels[@]}"; do [ "$(rank "$l")" -le "$(rank "$runs")" ] && want=$l; done
  # fake programs again: execve under qemu-user starts them natively; they report the choice
  for l in "${levels[@]}"; do printf '#!/bin/sh\necho "%s"\n' "$l" > "$T/bin/sextant-$l"; chmod +x "$T/bin/sextant-$l"; done
  out=$(timeout 60 qemu-x86_64 -cpu "$cpu" "$T/bin/sextant" 2> "$T/err"); rc=$?
  if [ -n "$want" ]; then
    [ $rc -eq 0 ] && [ "$out" = "$want" ] && ok "CPU $cpu ($runs): starts $want" || bad "CPU $cpu: '$out' rc $rc $(cat "$T/err")"
  else
    [ $rc -eq 2 ] && grep -q "no level of this build runs on this CPU (it runs up to $runs; built: " "$T/err" \
      && ok "CPU $cpu ($runs): refused, exit 2: $(tail -1 "$T/err")" || bad "CPU $cpu: '$out' rc $rc $(cat "$T/err")"
  fi
done
finish
