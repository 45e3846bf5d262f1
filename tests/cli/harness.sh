# Shared by the CLI test scripts (sourced): a temporary directory $T removed on exit,
# ok/bad counters, and `finish` (the summary line and the exit status).
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
# The command exits 2 and its stderr contains the expected text (bad input, never a crash).
expect2() {  # name, expected-substring, command...
  local name=$1 want=$2
  shift 2
  "$@" > "$T/out" 2> "$T/err"
  local rc=$?
  if [ $rc -eq 2 ] && grep -q -- "$want" "$T/err"; then ok "$name (exit 2)"; else
    bad "$name: rc=$rc, stderr: $(cat "$T/err")"; fi
}
finish() {
  echo "$pass passed, $fail failed"
  [ $fail -eq 0 ]
}
