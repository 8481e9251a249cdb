#!/usr/bin/env bash
# Model files in format versions 1 (written before the real samples were
# stored) and 2 (before the per-frame head pose), kept in tests/data/models/,
# are refused by every command that reads a model, with one line saying to
# rebuild and exit status 1.
. "$(dirname "$0")/lib.bash"
old=$EVS_SRC/tests/data/models/v1_small.evsm
[ -f "$old" ] || { echo "SKIP: $old missing"; exit 77; }
printf '0 0.5 sil\n' > "$tmp/p.tsv"

expect_fail 1 "info on a version 1 model" "$EVS" info "$old"
expect_msg "info message" "v1_small.evsm: format version 1 has no real samples; rebuild with evs build"
expect_fail 1 "synth with a version 1 model" "$EVS" synth "$old" "$tmp/p.tsv" -o "$tmp/out/o.mp4"
expect_msg "synth message" "rebuild with evs build"
[ ! -e "$tmp/out/o.mp4" ] || { echo "FAIL: synth left an output"; fail=1; }
v2=$EVS_SRC/tests/data/models/v2_small.evsm
[ -f "$v2" ] || { echo "SKIP: $v2 missing"; exit 77; }
expect_fail 1 "info on a version 2 model" "$EVS" info "$v2"
expect_msg "info message (v2)" "v2_small.evsm: format version 2 has no head-pose estimates; rebuild with evs build"
expect_fail 1 "synth with a version 2 model" "$EVS" synth "$v2" "$tmp/p.tsv" -o "$tmp/out/o.mp4"
expect_msg "synth message (v2)" "rebuild with evs build"
[ ! -e "$tmp/out/o.mp4" ] || { echo "FAIL: synth left an output"; fail=1; }
[ $fail -eq 0 ] && echo "model version OK"
exit $fail
