# Shared by the CLI test scripts (sourced): a temporary directory $T removed on exit,
# ok/bad counters, and `finish` (the summary line and the exit status).
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
finish() {
  echo "$pass passed, $fail failed"
  [ $fail -eq 0 ]
}
