#!/usr/bin/env bash
# `evs build` end to end on three bundled GRID s1 clips with their word
# alignments (aligned to phones on the way), the report, `evs info`, region
# masks fed back with --regions, and `evs info` refusing damaged files.
. "$(dirname "$0")/lib.bash"
need_data
check() { if ! eval "$2"; then echo "FAIL: $1"; fail=1; fi; }
D=$data
T=$tmp
"$EVS" build -q -o "$T/m.evsm" --labels "$D/align" --report "$T/rep" \
  "$D/video/bbaf2n.mpg" "$D/video/bbbs4n.mpg" "$D/video/bgahzn.mpg" 2>"$T/err"; rc=$?
check "build exits 0" '[ $rc -eq 0 ]'
[ $rc -eq 0 ] || cat "$T/err"
check "model written" '[ -s "$T/m.evsm" ]'
check "no temporaries left" '[ "$(ls -A "$T" | grep -v -e "^m.evsm$" -e "^rep$" -e "^err$" -e "^out$" | wc -l)" -eq 0 ]'

info=$("$EVS" info "$T/m.evsm"); rc=$?
echo "$info"
check "info exits 0" '[ $rc -eq 0 ]'
check "info frames" 'grep -Eq "^frames: +[0-9]+ used, [0-9]+ lost .*, 225 total" <<<"$info"'
check "info duration" 'grep -Eq "^duration: +9.0 s" <<<"$info"'
check "info face and eyes with K = 20" '[ "$(grep -Ec "^  (face|eyes) .*K = 20 +energy kept [0-9.]+%" <<<"$info")" -eq 2 ]'
check "info mouth with K = 60" 'grep -Eq "^  mouth .*K = 60 +energy kept [0-9.]+%" <<<"$info"'
check "info mouth flagged" 'grep -Eq "^  mouth .*\(mouth\)" <<<"$info"'
check "info pose range: yaw and pitch" 'grep -Eq "^pose: .*; yaw [-+][0-9.]+ to [-+][0-9.]+ deg .*pitch [-+][0-9.]+ to [-+][0-9.]+ deg" <<<"$info"'
frames=$("$EVS" info --frames "$T/m.evsm"); rc=$?
check "info --frames exits 0" '[ $rc -eq 0 ]'
check "info --frames lists every kept frame with yaw and pitch" '[ "$(grep -Ec "^  [a-z0-9]+ [0-9]+ [0-9.]+ [0-9.]+ [-+][0-9.]+ [0-9.]+ [-+][0-9.]+ [-+][0-9.]+$" <<<"$frames")" -eq "$(sed -nE "s/^frames: +([0-9]+) used.*/\1/p" <<<"$info")" ]'
check "info phone set" 'grep -Eq "^phone set: +arpabet" <<<"$info"'
check "info units" 'grep -Eq "^units: +[1-9][0-9]* in 13 viseme classes" <<<"$info"'
check "info silence units" 'grep -Eq "^  S +[1-9]" <<<"$info"'
check "info file size" 'grep -Eq "^model: .*MB\)" <<<"$info"'
# Every phone occurrence of GRID gives a unit: the units line equals the occurrences.
occ=$(sed -nE 's/^phone set:.* ([0-9]+) occurrences$/\1/p' <<<"$info")
units=$(sed -nE 's/^units: +([0-9]+) in.*/\1/p' <<<"$info")
check "one unit per phone occurrence" '[ -n "$occ" ] && [ "$occ" -ge 40 ] && [ "$units" -le "$occ" ] && [ "$units" -ge $((occ - 2)) ]'

for f in contact.png regions.png residual.png stats.json masks/mouth.png masks/eyes.png masks/face.png; do
  check "report $f" '[ -s "$T/rep/$f" ]'
done
check "stats.json" 'python3 -c "import json,sys; s=json.load(open(sys.argv[1])); assert s[\"frames_total\"]==225 and s[\"frames_kept\"]+s[\"frames_lost\"]==225 and len(s[\"regions\"])==3 and s[\"units\"]>0" "$T/rep/stats.json"'

# The report's masks are accepted back as --regions (one clip, labelled from its own speech).
"$EVS" build -q -o "$T/m2.evsm" --regions "$T/rep/masks" --rank 5 "$D/video/bbaf2n.mpg" 2>"$T/err"; rc=$?
check "--regions DIR of report masks" '[ $rc -eq 0 ]'
"$EVS" build -q -o "$T/m3.evsm" --rank 5 --mouth-rank 9 "$D/video/bbaf2n.mpg" 2>"$T/err"; rc=$?
info3=$("$EVS" info "$T/m3.evsm")
check "--mouth-rank 9" '[ $rc -eq 0 ] && grep -Eq "^  eyes .*K = 5 " <<<"$info3" && grep -Eq "^  mouth .*K = 9 " <<<"$info3"'
"$EVS" build -q -o "$T/m3.evsm" --rank 5 --mouth-rank 0 "$D/video/bbaf2n.mpg" 2>"$T/err"; rc=$?
info3=$("$EVS" info "$T/m3.evsm")
check "--mouth-rank 0: as --rank" '[ $rc -eq 0 ] && grep -Eq "^  mouth .*K = 5 " <<<"$info3"'
[ $rc -eq 0 ] || cat "$T/err"
i2=$("$EVS" info "$T/m2.evsm" 2>&1)
check "masks model has 3 regions, K = 5 but the mouth's 60" '[ "$(grep -Ec "^  (face|eyes) .*K = 5 " <<<"$i2")" -eq 2 ] && grep -Eq "^  mouth .*K = 60 " <<<"$i2"'
check "no labels: labelled from its own speech (arpabet units)" 'grep -Eq "^phone set: +arpabet" <<<"$i2" && grep -Eq "^units: +[1-9]" <<<"$i2"'

# Damaged files: one-line errors, exit 1.
head -c 5000 "$T/m.evsm" >"$T/trunc.evsm"
expect_fail 1 "truncated" "$EVS" info "$T/trunc.evsm"
expect_msg "truncated: says so" "evs: model: $T/trunc.evsm: truncated"
cp "$T/m.evsm" "$T/flip.evsm"
printf '\x55' | dd of="$T/flip.evsm" bs=1 seek=200000 conv=notrunc status=none
expect_fail 1 "bit flip" "$EVS" info "$T/flip.evsm"
expect_msg "bit flip: bad CRC" "bad CRC"
expect_fail 1 "not a model" "$EVS" info "$D/video/bbaf2n.mpg"
expect_msg "not a model: says so" "not an evs model"

[ $fail -eq 0 ] && echo "build basic OK"
exit $fail
