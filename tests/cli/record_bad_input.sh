#!/usr/bin/env bash
# `evs record` / `evs label-corpus` on bad input: each case one clear line
# and exit 1, nothing partial left under the output name; Ctrl-C in the
# middle keeps what was captured as a playable file with its timeline.
# (A busy device needs a camera held by another program: not testable here.)
. "$(dirname "$0")/lib.bash"
printf '# inventory: es\nθima\tcima\nmone\tmone\nfame\tfame\n' > "$tmp/W.txt"
printf '# inventory: es\nxyzw\txyzw\n' > "$tmp/unknown.txt"
: > "$tmp/empty.txt"
AV="testsrc=size=320x240:rate=25[out0];sine=f=440:r=48000[out1]"

# expect NAME TEXT CMD...: exit 1, one `evs:` line holding TEXT, nothing in $tmp/out.
expect() {
  local name=$1 text=$2
  shift 2
  expect_fail 1 "$name" "$@"
  expect_msg "$name" "$text"
}
expect "no such device" "no such device" \
  "$EVS" record --words "$tmp/W.txt" -o "$tmp/out/o.mp4" -i /dev/video93
expect "no such file" "no such device or file" \
  "$EVS" record --words "$tmp/W.txt" -o "$tmp/out/o.mp4" -i "$tmp/nothere.mp4"
expect "no audio stream" "no audio stream" \
  "$EVS" record --words "$tmp/W.txt" -o "$tmp/out/o.mp4" -f lavfi -i "testsrc=size=320x240:rate=25"
expect_fail 1 "no such audio device" \
  "$EVS" record --words "$tmp/W.txt" -o "$tmp/out/o.mp4" -f lavfi -i "testsrc" \
  --audio-input "$tmp/nomic.wav" --audio-format wav
expect_msg "no such audio device" "no such device" "cannot open input"
expect "empty words file" "empty.txt: no words" \
  "$EVS" record --words "$tmp/empty.txt" -o "$tmp/out/o.mp4" -f lavfi -i "$AV"
expect "unknown syllables" "unknown.txt:2: 'xyzw' is not two syllables" \
  "$EVS" record --words "$tmp/unknown.txt" -o "$tmp/out/o.mp4" -f lavfi -i "$AV"
expect "label-corpus: empty words" "no words" \
  "$EVS" label-corpus "$tmp/o.mp4" --words "$tmp/empty.txt" -o "$tmp/out/o.tsv"
expect "label-corpus: not media" "not a readable media file" \
  "$EVS" label-corpus "$tmp/W.txt" --words "$tmp/W.txt" -o "$tmp/out/o.tsv"
if [ -n "${EVS_SRC:-}" ] && [ -f "$EVS_SRC/tests/data/media/video_only.mp4" ]; then
  expect "label-corpus: no audio stream" "no audio stream" \
    "$EVS" label-corpus "$EVS_SRC/tests/data/media/video_only.mp4" --words "$tmp/W.txt" -o "$tmp/out/o.tsv"
  expect "record: file without audio" "no audio stream" \
    "$EVS" record --words "$tmp/W.txt" -o "$tmp/out/o.mp4" -i "$EVS_SRC/tests/data/media/video_only.mp4"
fi
"$EVS" record -q --words "$tmp/W.txt" -o "$tmp/silent.mp4" -f lavfi --lead 0.5 --slot 0.3 --pause 0.2 \
  -i "testsrc=size=320x240:rate=25:duration=1.5[out0];anullsrc=r=48000:cl=mono,atrim=duration=1.5[out1]" 2> /dev/null \
  || { echo "FAIL: recording a silent take"; fail=1; }
expect "label-corpus: silent audio" "no speech found" \
  "$EVS" label-corpus "$tmp/silent.mp4" --words "$tmp/W.txt" -o "$tmp/out/o.tsv"

# Ctrl-C in the middle: a real-time lavfi source, SIGINT after a few seconds.
RT="testsrc=size=320x240:rate=25,realtime[out0];sine=f=440:r=48000,volume=0.1,arealtime[out1]"
"$EVS" record --words "$tmp/W.txt" -o "$tmp/int.mp4" -f lavfi -i "$RT" 2> "$tmp/err" &
pid=$!
for _ in $(seq 1 100); do grep -q "^record: " "$tmp/err" 2>/dev/null && break; sleep 0.1; done
sleep 2
kill -INT $pid
wait $pid
rc=$?
[ $rc = 1 ] || { echo "FAIL: Ctrl-C: exit $rc"; fail=1; }
grep -q "^evs: record: interrupted after .* kept in $tmp/int.mp4" "$tmp/err" \
  || { echo "FAIL: Ctrl-C: message"; cat "$tmp/err"; fail=1; }
if "$EVS" probe "$tmp/int.mp4" > "$tmp/probe" 2> "$tmp/err2"; then
  frames=$(awk '/^frames:/ { print $2 }' "$tmp/probe")
  grep -q '^audio:' "$tmp/probe" && [ "${frames:-0}" -gt 10 ] \
    || { echo "FAIL: Ctrl-C: kept file has $frames frames / no audio"; cat "$tmp/probe"; fail=1; }
  echo "ok: Ctrl-C: $(grep '^evs:' "$tmp/err" | head -1); kept $frames frames"
else
  echo "FAIL: Ctrl-C: the partial capture is not playable"; cat "$tmp/err2"; fail=1
fi
[ -s "$tmp/int.timeline.tsv" ] || { echo "FAIL: Ctrl-C: timeline not written"; fail=1; }
ls "$tmp" | grep -q '\.tmp' && { echo "FAIL: temporaries left: $(ls "$tmp")"; fail=1; }
exit $fail
