#!/usr/bin/env bash
# `evs align` end to end on bundled GRID s1 clips: one clip (report says
# sphinx and boundaries preserved; every GRID boundary is a phone boundary
# in the output), a transcript instead of word timings, and the batch form.
. "$(dirname "$0")/lib.bash"
need_data

"$EVS" align "$data/video/bbaf2n.mpg" --words "$data/align/bbaf2n.align" -o "$tmp/p.tsv" \
  > "$tmp/report" 2> "$tmp/err" || { echo "FAIL: align exit $?"; cat "$tmp/err"; exit 1; }
cat "$tmp/report"
grep -q "method sphinx" "$tmp/report" || { echo "FAIL: method not reported"; fail=1; }
grep -q "word boundaries preserved (max deviation 0.000 s)" "$tmp/report" \
  || { echo "FAIL: boundaries not reported preserved"; fail=1; }
grep -q "phones shorter than 40 ms" "$tmp/report" || { echo "FAIL: no short-phone share"; fail=1; }
# Every GRID boundary (1/25000 s) must start or end a phone, to the microsecond.
awk 'NR==FNR { if ($0 !~ /^#/) { s[sprintf("%.6f", $1)] = 1; e[sprintf("%.6f", $2)] = 1; n++ } next }
     { a = sprintf("%.6f", $1 / 25000); b = sprintf("%.6f", $2 / 25000)
       if (!(a in s)) { print "boundary " a " (" $3 ") is not a phone start"; bad = 1 }
       if (!(b in e)) { print "boundary " b " (" $3 ") is not a phone end"; bad = 1 } }
     END { if (n < 15) { print "only " n " phones"; bad = 1 } exit bad }' \
  "$tmp/p.tsv" "$data/align/bbaf2n.align" || { echo "FAIL: boundaries"; fail=1; }
# Phones are sorted and do not overlap.
awk '!/^#/ { if ($2 <= $1 || $1 < last - 1e-9) { print "bad phone: " $0; bad = 1 } last = $2 }
     END { exit bad }' "$tmp/p.tsv" || { echo "FAIL: order"; fail=1; }
grep -qP "\tB$" "$tmp/p.tsv" && grep -qP "\tAW$" "$tmp/p.tsv" || { echo "FAIL: phones"; fail=1; }

# A transcript spanning the clip.
"$EVS" align "$data/video/bbaf2n.mpg" --text "bin blue at f two now" -o "$tmp/t.TextGrid" \
  --format textgrid > "$tmp/report" 2> "$tmp/err" || { echo "FAIL: --text"; cat "$tmp/err"; fail=1; }
grep -q "ooTextFile" "$tmp/t.TextGrid" || { echo "FAIL: no TextGrid written"; fail=1; }
grep -q "6 words" "$tmp/report" || { echo "FAIL: transcript words"; cat "$tmp/report"; fail=1; }

# Word timings from a TextGrid word tier give the same phones as from the .align.
if "$EVS" labels convert "$data/align/bbaf2n.align" -o "$tmp/w.TextGrid" 2> "$tmp/err"; then
  "$EVS" align "$data/video/bbaf2n.mpg" --words "$tmp/w.TextGrid" -o "$tmp/tg.tsv" > /dev/null 2> "$tmp/err" \
    || { echo "FAIL: align with a TextGrid word tier"; cat "$tmp/err"; fail=1; }
  cmp -s "$tmp/tg.tsv" "$tmp/p.tsv" || { echo "FAIL: TextGrid words give other phones"; fail=1; }
else
  echo "note: evs labels convert unavailable, TextGrid case not run: $(cat "$tmp/err")"
fi

# Batch: labels matched by base name.
"$EVS" align --batch --words-dir "$data/align" -o "$tmp/batch" "$data/video/bbaf2n.mpg" \
  "$data/video/lbwlzp.mpg" "$data/video/swwc4n.mpg" > "$tmp/report" 2> "$tmp/err" \
  || { echo "FAIL: batch exit"; cat "$tmp/err"; fail=1; }
cat "$tmp/report"
grep -q "aligned 3 of 3 files, method sphinx" "$tmp/report" || { echo "FAIL: batch report"; fail=1; }
for id in bbaf2n lbwlzp swwc4n; do
  [ -s "$tmp/batch/$id.tsv" ] || { echo "FAIL: batch output $id.tsv missing"; fail=1; }
done
cmp -s "$tmp/batch/bbaf2n.tsv" "$tmp/p.tsv" || { echo "FAIL: batch and single differ"; fail=1; }

[ $fail -eq 0 ] && echo "align_grid: ok"
exit $fail
