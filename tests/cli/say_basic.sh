#!/usr/bin/env bash
# `evs say`: labels and WAV for a Spanish and an English sentence; the last
# label ends with the audio (within 50 ms); a model argument is refused
# until synthesis is wired; bad voices and empty text fail cleanly.
. "$(dirname "$0")/lib.bash"

check() { # VOICE TEXT EXPECTED-PHONESET
  local v=$1 text=$2 set=$3
  "$EVS" say "$text" --voice "$v" -o "$tmp/$v.tsv" --wav "$tmp/$v.wav" 2> "$tmp/err" \
    || { echo "FAIL: say $v: exit $?"; cat "$tmp/err"; fail=1; return; }
  [ -s "$tmp/$v.tsv" ] && [ -s "$tmp/$v.wav" ] || { echo "FAIL: say $v: outputs missing"; fail=1; return; }
  grep -q "phoneset: $set" "$tmp/$v.tsv" || { echo "FAIL: say $v: phoneset"; head -3 "$tmp/$v.tsv"; fail=1; }
  local wav_dur lab_end
  wav_dur=$("$EVS" probe "$tmp/$v.wav" | awk '/^duration:/ { print $2 }')
  lab_end=$(awk '!/^#/ { e = $2 } END { print e }' "$tmp/$v.tsv")
  awk -v a="$wav_dur" -v b="$lab_end" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(a > 0.5 && d <= 0.05) }' \
    || { echo "FAIL: say $v: labels end at $lab_end s, audio lasts $wav_dur s"; fail=1; }
  echo "ok: say $v: $(grep -vc '^#' "$tmp/$v.tsv") phones, labels end $lab_end s, audio $wav_dur s"
}
check es "Hola, me llamo Pedro y vivo en la calle mayor." sampa-es
check en "Bin blue at F two now, please." arpabet
grep -qP "\tL$" "$tmp/es.tsv" && grep -qP "\tjj$" "$tmp/es.tsv" || { echo "FAIL: Spanish palatals"; fail=1; }
grep -qP "\tIH$" "$tmp/en.tsv" || { echo "FAIL: English vowels"; fail=1; }

# Without -o the labels go to stdout.
"$EVS" say "hola" --voice es > "$tmp/hola.tsv" 2> /dev/null && grep -qP "^0\.000\t" "$tmp/hola.tsv" \
  || { echo "FAIL: say to stdout"; fail=1; }

# Errors: one line, exit 1 (2 for usage), no output files.
x=$tmp/out/x
expect_fail 1 "missing model" "$EVS" say "$tmp/m.evsm" "hola" -o "$x.mp4"
expect_msg "missing-model message names the file" "m.evsm"
expect_fail 1 "unknown voice" "$EVS" say "hola" --voice xx-none -o "$x.tsv" --wav "$x.wav"
expect_fail 2 "empty text" "$EVS" say "" -o "$x.tsv"
expect_fail 1 "only punctuation" "$EVS" say " ... " --voice es -o "$x.tsv" --wav "$x.wav"
expect_fail 2 "two texts" "$EVS" say "a" "b"

[ $fail -eq 0 ] && echo "say_basic: ok"
exit $fail
