#!/usr/bin/env bash
# evs probe / audio / frames on the bundled GRID clips: the numbers the
# issue asks for, resampling, PNG frames, and the sequence reader.
. "$(dirname "$0")/lib.bash"
need_data
check() { if ! eval "$1"; then echo "FAIL: $1"; fail=1; fi; }
clip=$data/video/bbaf2n.mpg

out=$("$EVS" probe "$clip") || { echo "FAIL: probe exit $?"; exit 1; }
echo "$out"
check '[[ "$out" == *"container: mpeg"* ]]'
check '[[ "$out" == *"frames: 75"* ]]'
check '[[ "$out" == *"fps: 25"$'"'"'\n'"'"'* ]]'   # constant rate: no VFR flag
check '[[ "$out" == *"resolution: 360x288"* ]]'
check '[[ "$out" == *"pix_fmt: yuv420p"* ]]'
check '[[ "$out" == *"audio_rate: 44100 Hz"* ]]'
check '[[ "$out" == *"audio_channels: 2"* ]]'
check '[[ "$out" == *"duration: 3.000 s"* ]]'

# Every bundled clip (one invocation: probe takes many files): 75 frames, 360x288.
clips=("$EVS_SRC"/tests/data/grid_s1/video/*.mpg "$EVS_SRC"/tests/data/grid_others/*.mpg)
o=$("$EVS" probe "${clips[@]}") || { echo "FAIL: probe of the bundled clips"; fail=1; }
check '[ "$(grep -c "^frames: 75$" <<<"$o")" -eq ${#clips[@]} ]'
check '[ "$(grep -c "^resolution: 360x288$" <<<"$o")" -eq ${#clips[@]} ]'
check '[ ${#clips[@]} -eq 64 ]'

# The issue's own acceptance line, on ../shared when it is there.
if [ -f "${EVS_SHARED:-/nonexistent}/data/grid_s1/video/bbaf2n.mpg" ]; then
  o=$("$EVS" probe "$EVS_SHARED/data/grid_s1/video/bbaf2n.mpg")
  check '[[ "$o" == *"frames: 75"* && "$o" == *"fps: 25"* && "$o" == *"360x288"* && "$o" == *"44100 Hz"* ]]'
else
  echo "note: ../shared absent, shared-clip probe not run"
fi

# Audio extraction with rate and channel conversion: 3.0 s within a frame.
check '"$EVS" audio "$clip" -o "$tmp/a.wav" --rate 16000 --channels 1'
check '"$EVS" audio "$clip" -o "$tmp/b.wav"'
size=$(stat -c %s "$tmp/a.wav")
dur=$(awk -v s="$size" 'BEGIN { printf "%.4f", (s - 44) / 2 / 16000 }')
echo "a.wav: $dur s"
check 'awk -v d="$dur" "BEGIN { exit !(d > 2.96 && d < 3.04) }"'

# Frames: 75 PNGs, gray when asked, and readable back as a sequence.
check '"$EVS" frames "$clip" -o "$tmp/fr" --gray -q'
check '[ "$(ls "$tmp/fr" | wc -l)" -eq 75 ]'
check '[ -f "$tmp/fr/frame00000.png" ] && [ -f "$tmp/fr/frame00074.png" ]'
check '"$EVS" frames "$tmp/fr" -o "$tmp/fr2" -p "img%03d.png"'
check '[ -f "$tmp/fr2/img074.png" ] && [ "$(ls "$tmp/fr2" | wc -l)" -eq 75 ]'
check '! ls "$tmp"/fr* | grep -q part-'

# One probe (it takes many inputs; blank line between) for the outputs above.
o=$("$EVS" probe "$tmp/a.wav" "$tmp/b.wav" "$tmp/fr" "$tmp/fr2/img%03d.png") || { echo "FAIL: probe outputs"; fail=1; }
blk() { awk -v n="$1" 'BEGIN { RS = "" } NR == n' <<<"$o"; }
check '[[ "$(blk 1)" == *"audio_rate: 16000 Hz"* && "$(blk 1)" == *"audio_channels: 1"* ]]'
check '[[ "$(blk 2)" == *"audio_rate: 44100 Hz"* && "$(blk 2)" == *"audio_channels: 2"* ]]'
check '[[ "$(blk 3)" == *"frames: 75"* && "$(blk 3)" == *"pix_fmt: gray"* && "$(blk 3)" == *"360x288"* ]]'
check '[[ "$(blk 4)" == *"frames: 75"* && "$(blk 4)" == *"container: image2"* ]]'

# Usage errors exit 2.
"$EVS" audio "$clip" 2>/dev/null; check '[ $? -eq 2 ]'
"$EVS" frames "$clip" -o "$tmp/x" --pattern nope.png 2>/dev/null; check '[ $? -eq 2 ]'
check '"$EVS" probe --help | grep -q "usage"'
exit $fail
