#!/usr/bin/env bash
# The issue's bad-input list, through the CLI: random bytes, a real clip
# cut at half its size, a zero-byte file, a missing file, audio asked of a
# video without audio, an unwritable output. Each must print exactly one
# line `evs: ...` on stderr, exit 1, and leave no output (or temporary).
. "$(dirname "$0")/lib.bash"
need_data
noise_extra='ffmpeg|\[' # libav* log lines
clip=$data/video/bbaf2n.mpg
mkdir "$tmp/in"
head -c 200000 /dev/urandom > "$tmp/in/random.mpg"
head -c $(( $(stat -c %s "$clip") / 2 )) "$clip" > "$tmp/in/half.mpg"
: > "$tmp/in/empty.mpg"
cp "$EVS_SRC/tests/data/media/video_only.mp4" "$tmp/in/"

for f in random half empty missing; do
  in=$tmp/in/$f.mpg
  expect_fail 1 "probe $f" "$EVS" probe "$in"
  expect_fail 1 "audio $f" "$EVS" audio "$in" -o "$tmp/out/a.wav"
  # frames opens its input the same way; one run per input kind is kept
  # where output could be left behind (after decoding starts).
  [ "$f" = half ] && expect_fail 1 "frames $f" "$EVS" frames "$in" -o "$tmp/out/frames"
done
grep -q "truncated" <("$EVS" probe "$tmp/in/half.mpg" 2>&1) || { echo "FAIL: half clip not reported as truncated"; fail=1; }

expect_fail 1 "audio of a video without audio" "$EVS" audio "$tmp/in/video_only.mp4" -o "$tmp/out/a.wav"
expect_msg "says no audio" "no audio"
# An image sequence (generated here) is also a video without audio.
"$EVS" frames "$clip" -o "$tmp/in/seq" -q 2>/dev/null || { echo "FAIL: frames"; fail=1; }
expect_fail 1 "audio of an image sequence" "$EVS" audio "$tmp/in/seq" -o "$tmp/out/a.wav"
expect_msg "says no audio" "no audio"

# Unwritable outputs: a path under a regular file (fails even as root) and,
# when not root, a read-only folder.
expect_fail 1 "audio to path under a file" "$EVS" audio "$clip" -o "$tmp/in/empty.mpg/a.wav"
expect_fail 1 "frames to path under a file" "$EVS" frames "$clip" -o "$tmp/in/empty.mpg/fr"
expect_fail 1 "audio to missing folder" "$EVS" audio "$clip" -o "$tmp/nodir/sub/a.wav"
if [ "$(id -u)" -ne 0 ]; then
  chmod a-w "$tmp/out"
  expect_fail 1 "audio to read-only folder" "$EVS" audio "$clip" -o "$tmp/out/a.wav"
  expect_fail 1 "frames into read-only folder" "$EVS" frames "$clip" -o "$tmp/out"
  chmod u+w "$tmp/out"
else
  echo "note: running as root, read-only folder case not testable"
fi
# A clip damaged in the middle (bytes of another clip pasted over it, same
# size) decodes for 24 frames and then fails: the frames already written
# are removed, an existing target folder is left empty, a new one removed.
cp "$clip" "$tmp/in/damaged.mpg"; chmod u+w "$tmp/in/damaged.mpg"
dd if="$EVS_SRC/tests/data/grid_s1/video/lgaf6p.mpg" of="$tmp/in/damaged.mpg" bs=1 skip=150011 \
   seek=150000 count=3000 conv=notrunc 2>/dev/null
expect_fail 1 "frames of damaged clip" "$EVS" frames "$tmp/in/damaged.mpg" -o "$tmp/out/fr"
expect_msg "damage reported as corrupt video" "corrupt video"
mkdir "$tmp/keep"
"$EVS" frames "$tmp/in/damaged.mpg" -o "$tmp/keep" 2>/dev/null
[ $? -eq 1 ] && [ -d "$tmp/keep" ] && [ -z "$(ls -A "$tmp/keep")" ] || { echo "FAIL: frames into existing folder"; fail=1; }
expect_fail 1 "audio of damaged clip" "$EVS" audio "$tmp/in/damaged.mpg" -o "$tmp/out/a.wav"
exit $fail
