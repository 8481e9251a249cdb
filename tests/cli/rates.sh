#!/usr/bin/env bash
# Frame rates and frame counts. A rate out of its range is a usage error
# (exit 2, one line), never read as "the default"; a fractional rate is
# kept exact (29.97 is 2997/100 and 30000/1001 stays 30000/1001, not a
# rate rounded to 1/1000 or to 1/1001), and frame counts are the labels'
# duration times the rate, rounded (docs/SYNTHESIS.md).
. "$(dirname "$0")/lib.bash"
need_data
: "${EVS_MKMEDIA:?}"
S=$data/video/bbaf2n.mpg
mk() { "$EVS_MKMEDIA" "$@" 2> "$tmp/mk.err" || { echo "FAIL: mkmedia $*"; cat "$tmp/mk.err"; exit 1; }; }
"$EVS" build -q -o "$tmp/M.evsm" --labels "$data/align" "$S" "$data/video/bbbs4n.mpg" 2> "$err" \
  || { echo "FAIL: build"; cat "$err"; exit 1; }
"$EVS" align -q "$S" --words "$data/align/bbaf2n.align" -o "$tmp/ph.tsv" > /dev/null 2> "$err" \
  || { echo "FAIL: align"; cat "$err"; exit 1; }
printf 'MohoSwitch1\n1 MBP\n5 rest\n' > "$tmp/m.dat"

# ---- out of range: refused, whatever the subcommand
for v in 0 -5 0.5 241 1e400 nan; do
  expect_fail 2 "synth --fps $v" "$EVS" synth "$tmp/M.evsm" "$tmp/ph.tsv" --fps "$v" -o "$tmp/out/o.mp4"
done
for v in -1 241 nan; do
  expect_fail 2 "say --fps $v" "$EVS" say "$tmp/M.evsm" "bin blue" --fps "$v" -o "$tmp/out/o.mp4"
done
for v in -1 1001; do
  expect_fail 2 "frames --fps $v" "$EVS" frames "$S" --fps "$v" -o "$tmp/out/fr"
done
for v in 0 -25; do
  expect_fail 2 "build --fps $v" "$EVS" build -o "$tmp/out/b.evsm" --fps "$v" "$S"
  expect_fail 2 "cues --dat-fps $v" "$EVS" cues "$S" --labels "$tmp/ph.tsv" --dat-fps "$v" -o "$tmp/out/c.dat"
  expect_fail 2 "labels convert --fps $v" "$EVS" labels convert "$tmp/m.dat" --fps "$v" -o "$tmp/out/c.tsv"
  expect_fail 2 "visemes --fps $v" "$EVS" visemes "$tmp/ph.tsv" "$tmp/ph.tsv" --fps "$v"
done

# ---- fractional rates are exact
probe() { "$EVS" probe "$1" 2> "$err" | sed -n "s/^$2: //p"; }
dur=$(grep -v '^#' "$tmp/ph.tsv" | tail -1 | cut -f2)
"$EVS" synth -q "$tmp/M.evsm" "$tmp/ph.tsv" --fps 29.97 -o "$tmp/s2997.mp4" 2> "$err" \
  || { echo "FAIL: synth --fps 29.97"; cat "$err"; fail=1; }
want=$(awk -v d="$dur" 'BEGIN { printf "%d", d * 29.97 + 0.5 }')
fps=$(probe "$tmp/s2997.mp4" fps) frames=$(probe "$tmp/s2997.mp4" frames)
if [ "$fps" != 29.97 ] || [ "$frames" != "$want" ]; then
  echo "FAIL: synth --fps 29.97: $fps fps, $frames frames (want 29.97 and $want for $dur s)"; fail=1
else
  echo "ok: synth --fps 29.97: $fps fps, $frames frames"
fi
# MPEG-2 stores the rate as its code for 30000/1001 (an MP4 from mkmedia
# would give the mean over its timestamps)
mk -v mpeg2video "$tmp/ntsc.mpg" "movie=$S,fps=30000/1001,format=yuv420p"
src=$(probe "$tmp/ntsc.mpg" fps)
"$EVS" synth -q "$tmp/M.evsm" "$tmp/ph.tsv" --onto "$tmp/ntsc.mpg" -o "$tmp/onto.mp4" 2> "$err" \
  || { echo "FAIL: synth --onto a 30000/1001 clip"; cat "$err"; fail=1; }
fps=$(probe "$tmp/onto.mp4" fps)
if [ "${src%% *}" != 29.97002997 ] || [ "$fps" != "${src%% *}" ] ||
   [ "$(probe "$tmp/onto.mp4" frames)" != "$(probe "$tmp/ntsc.mpg" frames)" ]; then
  echo "FAIL: synth --onto a 30000/1001 clip: $fps fps from $src"; fail=1
else
  echo "ok: synth --onto a 30000/1001 clip: $fps fps"
fi
"$EVS" corpus design -q -o "$tmp/W.txt" --seed 1 --generations 5 --time-limit 0 --no-prompts \
  2> "$err" || { echo "FAIL: corpus design"; cat "$err"; exit 1; }
"$EVS" record -q --words "$tmp/W.txt" -o "$tmp/rec.mp4" -f lavfi \
  -i "testsrc=size=320x240:rate=12.5:d=2[out0];sine=d=2[out1]" < /dev/null > /dev/null 2> "$err" \
  || { echo "FAIL: record at 12.5 fps"; cat "$err"; fail=1; }
fps=$(probe "$tmp/rec.mp4" fps)
[ "$fps" = 12.5 ] && echo "ok: record at 12.5 fps: $fps fps" \
  || { echo "FAIL: record at 12.5 fps: $fps fps"; fail=1; }
exit $fail
