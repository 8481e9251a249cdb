#!/usr/bin/env bash
# The checks of lib.bash on stand-in commands: every way a failing command
# can break the CLI convention must set fail, and a conforming one must not,
# so that the CLI tests built on them can fail at all.
. "$(dirname "$0")/lib.bash"
bad=0

# verdict WANT NAME CHECK...: run one check in a subshell from fail=0 and
# compare the fail it leaves with WANT.
verdict() {
  local want=$1 name=$2 got
  shift 2
  got=$(fail=0; "$@" > /dev/null; echo $fail)
  if [ "$got" != "$want" ]; then echo "FAIL: $name: fail=$got, want $want"; bad=1; fi
}

verdict 0 "conforming error" expect_fail 1 x bash -c 'echo "evs: t: broken" >&2; exit 1'
verdict 0 "usage error" expect_fail 2 x bash -c 'echo "evs: t: usage" >&2; exit 2'
verdict 1 "success instead of failure" expect_fail 1 x bash -c 'echo "evs: t: broken" >&2; exit 0'
verdict 1 "wrong exit status" expect_fail 1 x bash -c 'echo "evs: t: broken" >&2; exit 2'
verdict 1 "crash" expect_fail 1 x bash -c 'echo "evs: t: broken" >&2; kill -SEGV $$'
verdict 1 "two lines" expect_fail 1 x bash -c 'printf "evs: t: a\nevs: t: b\n" >&2; exit 1'
verdict 1 "a warning beside the error" \
  expect_fail 1 x bash -c 'printf "evs: warning: t: w\nevs: t: b\n" >&2; exit 1'
verdict 1 "a blank line after" expect_fail 1 x bash -c 'printf "evs: t: a\n\n" >&2; exit 1'
verdict 1 "no line" expect_fail 1 x bash -c 'exit 1'
verdict 1 "no newline" expect_fail 1 x bash -c 'printf "evs: t: a" >&2; exit 1'
verdict 1 "no evs: prefix" expect_fail 1 x bash -c 'echo "t: broken" >&2; exit 1'
verdict 1 "sanitizer report" \
  expect_fail 1 x bash -c 'echo "evs: t: ==1==ERROR: AddressSanitizer: heap" >&2; exit 1'
verdict 1 "output left" expect_fail 1 x bash -c "echo evs: t: x >&2; : > '$tmp/out/o.mp4'; exit 1"
verdict 1 "hidden temporary left" \
  expect_fail 1 x bash -c "echo evs: t: x >&2; : > '$tmp/out/.o.mp4.part'; exit 1"
[ -z "$(ls -A "$tmp/out")" ] || { echo "FAIL: expect_fail did not empty $tmp/out"; bad=1; }
noise_extra='INFO:'
verdict 1 "script's own noise" expect_fail 1 x bash -c 'echo "evs: t: INFO: chatter" >&2; exit 1'
noise_extra=

expect_fail 1 x bash -c 'echo "evs: t: no such device or file" >&2; exit 1' > /dev/null
verdict 0 "message holds the text" expect_msg x "no such device"
verdict 0 "message holds one of the texts" expect_msg x "cannot open" "no such device"
verdict 1 "message lacks the text" expect_msg x "no audio"
verdict 1 "text taken literally" expect_msg x "no such device.or"
expect_fail 1 x bash -c 'echo "evs: t: --rank 0" >&2; exit 1' > /dev/null
verdict 0 "text starting with a dash" expect_msg x "--rank"

[ $bad -eq 0 ] && echo "lib.bash checks OK"
exit $bad
