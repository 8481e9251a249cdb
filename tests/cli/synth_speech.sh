#!/usr/bin/env bash
# Synthesis from speech alone: `evs synth MODEL --audio SPEECH` with no
# LABELS (recognised, or --text aligned), `--onto VIDEO` whose own speech is
# the audio, Rhubarb mouth cues as labels for synth and build, and the bad
# cases (no speech; neither labels nor speech).
. "$(dirname "$0")/lib.bash"
need_data
noise_extra='INFO:|ERROR:'
die() { echo "FAIL: $*"; [ -f "$tmp/err" ] && cat "$tmp/err"; exit 1; }
# shellcheck disable=SC2046
"$EVS" build -q -o "$tmp/m.evsm" --rank 6 --labels "$data/align" $(ls "$data"/video/*.mpg | head -4) \
  2> "$tmp/err" || die "build"
held=$data/video/sgwj4n.mpg # not among the four

frames_of() { "$EVS" probe "$1" | awk '/^frames:/ {print $2}'; }
"$EVS" synth -q "$tmp/m.evsm" --audio "$held" -o "$tmp/a.mp4" 2> "$tmp/err" || die "synth --audio"
[ "$(frames_of "$tmp/a.mp4")" -ge 70 ] || { echo "FAIL: --audio video too short"; fail=1; }
"$EVS" probe "$tmp/a.mp4" | grep -q '^audio: aac' || { echo "FAIL: no sound"; fail=1; }
"$EVS" synth -q "$tmp/m.evsm" --audio "$held" --text "set green with j four now" -o "$tmp/t.mp4" \
  2> "$tmp/err" || die "synth --audio --text"
"$EVS" synth -q "$tmp/m.evsm" --onto "$held" -o "$tmp/o.mp4" 2> "$tmp/err" || die "synth --onto"
[ "$(frames_of "$tmp/o.mp4")" = 75 ] || { echo "FAIL: --onto keeps the 75 frames"; fail=1; }
# The same speech gives the same video: the labels are the recogniser's, not chance.
"$EVS" synth -q "$tmp/m.evsm" --audio "$held" -o "$tmp/a2.mp4" 2> "$tmp/err" || die "synth again"
"$EVS" frames -q "$tmp/a.mp4" -o "$tmp/fa" > /dev/null 2>&1 && "$EVS" frames -q "$tmp/a2.mp4" -o "$tmp/fb" > /dev/null 2>&1 \
  && { diff -rq "$tmp/fa" "$tmp/fb" > /dev/null || { echo "FAIL: two runs differ"; fail=1; }; }
# The speech is decoded once: its file is opened as often as when the
# labels are given and the speech is only muxed.
if command -v strace > /dev/null; then
  # LeakSanitizer's exit check cannot trace a process strace already traces
  nolsan="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"
  "$EVS" align -q "$held" --words "$data/align/sgwj4n.align" -o "$tmp/held.tsv" 2> "$tmp/err" || die "align"
  ASAN_OPTIONS=$nolsan strace -f -e trace=openat -o "$tmp/st_lab" "$EVS" synth -q "$tmp/m.evsm" "$tmp/held.tsv" --audio "$held" \
    -o "$tmp/s1.mp4" 2> "$tmp/err" || die "synth LABELS --audio under strace"
  ASAN_OPTIONS=$nolsan strace -f -e trace=openat -o "$tmp/st_rec" "$EVS" synth -q "$tmp/m.evsm" --audio "$held" \
    -o "$tmp/s2.mp4" 2> "$tmp/err" || die "synth --audio under strace"
  n_lab=$(grep -c "\"$held\"" "$tmp/st_lab") n_rec=$(grep -c "\"$held\"" "$tmp/st_rec")
  [ "$n_lab" -ge 1 ] && [ "$n_rec" = "$n_lab" ] ||
    { echo "FAIL: the speech is opened $n_rec times to label and mux it, $n_lab to mux it"; fail=1; }
else
  echo "skip: no strace, so the single decode of the speech is not checked"
fi

# Rhubarb cues drive synthesis and label a build (through the A-H, X map).
"$EVS" synth -q "$tmp/m.evsm" "$EVS_SRC/tests/data/labels/rhubarb_cues.tsv" -o "$tmp/r.mp4" 2> "$tmp/err" \
  || die "synth with Rhubarb TSV"
"$EVS" cues -q "$held" -o "$tmp/held.xml" --extended 2> "$tmp/err" || die "cues"
"$EVS" synth -q "$tmp/m.evsm" "$tmp/held.xml" --audio "$held" -o "$tmp/x.mp4" 2> "$tmp/err" \
  || die "synth with Rhubarb XML"
"$EVS" build -q -o "$tmp/rh.evsm" --rank 4 --labels "$tmp/held.xml" "$held" 2> "$tmp/err" || die "build from cues"
"$EVS" info "$tmp/rh.evsm" | grep -Eq "^phone set: +arpabet" || { echo "FAIL: cue build phone set"; fail=1; }

{ printf 'RIFF'; printf '\x44\x77\x01\x00'; printf 'WAVEfmt \x10\x00\x00\x00\x01\x00\x01\x00'
  printf '\x80\x3e\x00\x00\x00\x7d\x00\x00\x02\x00\x10\x00'; printf 'data\x00\x77\x01\x00'
  head -c 96000 /dev/zero; } > "$tmp/silence.wav"
expect_fail 1 "synth from silence" "$EVS" synth "$tmp/m.evsm" --audio "$tmp/silence.wav" -o "$tmp/out/s.mp4"
expect_msg "no-speech message" "no speech"
expect_fail 2 "neither labels nor speech" "$EVS" synth "$tmp/m.evsm" -o "$tmp/out/s.mp4"
exit $fail
