#!/usr/bin/env bash
# The evs front end: help, version, exit statuses, and --help/--quiet on
# every command listed by `evs help`.
. "$(dirname "$0")/lib.bash"
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; fi; }

out=$("$EVS" help); rc=$?
check "help exits 0" '[ $rc -eq 0 ]'
check "help lists commands" 'grep -q "^commands:" <<<"$out"'
check "version" '"$EVS" version | grep -Eq "^evs [0-9]+\.[0-9]+\.[0-9]+$"'
expect_fail 2 "unknown command" "$EVS" no-such-command
"$EVS" >/dev/null 2>&1; rc=$?
check "no command exits 2" '[ $rc -eq 2 ]'

for c in $(sed -n '/^commands:/,/^$/p' <<<"$out" | awk 'NF>1 {print $1}' | grep -v -e '^help$' -e '^version$'); do
  h=$("$EVS" "$c" --help 2>&1); rc=$?
  check "$c --help exits 0" '[ $rc -eq 0 ]'
  check "$c --help prints usage" 'grep -q "usage: evs $c" <<<"$h"'
  check "$c --help lists --quiet" 'grep -q -- "--quiet" <<<"$h"'
  expect_fail 2 "$c bad option" "$EVS" "$c" --definitely-not-an-option
done
[ $fail -eq 0 ] && echo "front end OK"
exit $fail
