#!/usr/bin/env bash
# Regression checks for hostile inputs and outputs, one case per problem
# found by the CLI sweep (tests/cli/sweep.sh runs the broad matrix): each
# case states the exit status and message it expects, and that inputs stay
# unchanged. Fixtures are generated (tests/tools/mkmedia.c) and small.
. "$(dirname "$0")/lib.bash"
need_data
: "${EVS_MKMEDIA:?}"
T=$EVS_SRC/tests/data
S=$data/video/bbaf2n.mpg
mk() { "$EVS_MKMEDIA" "$@" 2> "$tmp/mk.err" || { echo "FAIL: mkmedia $*"; cat "$tmp/mk.err"; exit 1; }; }
sum() { cksum "$@" 2>/dev/null; }

# ---- synth strip: videos of different sizes, --crop near INT_MAX
mk "$tmp/small.mp4" "testsrc=size=160x120:rate=25:duration=1,format=yuv420p"
expect_fail 1 "strip small then big" "$EVS" synth strip "$tmp/small.mp4" "$S" -o "$tmp/out/s.png"
expect_msg "strip small then big" "first video's 160x120"
expect_fail 1 "strip big then small" "$EVS" synth strip "$S" "$tmp/small.mp4" -o "$tmp/out/s.png"
expect_fail 1 "strip crop at INT_MAX" "$EVS" synth strip "$S" --crop 2147483647,0,100,100 -o "$tmp/out/s.png"
expect_msg "strip crop at INT_MAX" "outside 360x288"
"$EVS" synth strip -q "$S" "$tmp/small.mp4" --crop 0,0,100,100 -o "$tmp/s.png" 2> "$err" \
  || { echo "FAIL: strip with a common --crop"; cat "$err"; fail=1; }

# ---- rotated phone video: frames stored sideways or upside down with a
# display matrix are turned upright (a face is found), and probe says so
mk -r 90 "$tmp/rot90.mp4" "movie=$S,setpts=N/25/TB,transpose=cclock,format=yuv420p"
mk -r 180 "$tmp/rot180.mp4" "movie=$S,setpts=N/25/TB,hflip,vflip,format=yuv420p"
# the clips have no sound to label them by (or to align words to): phones
mkdir "$tmp/rl"
for r in 90 180; do
  printf '0\t0.5\tsil\n0.5\t1.0\tAA\n' > "$tmp/rl/rot$r.tsv"
  "$EVS" probe "$tmp/rot$r.mp4" > "$tmp/probe" 2> "$err"
  grep -q "^rotation: $r " "$tmp/probe" && grep -q '^resolution: 360x288' "$tmp/probe" \
    || { echo "FAIL: probe of a $r-degree clip:"; cat "$tmp/probe" "$err"; fail=1; }
  "$EVS" build -q --rank 5 -o "$tmp/rot$r.evsm" --labels "$tmp/rl" "$tmp/rot$r.mp4" 2> "$err" \
    && echo "ok: build on a clip turned $r degrees for display" \
    || { echo "FAIL: build on a clip turned $r degrees for display:"; cat "$err"; fail=1; }
done

# ---- variable frame rate: labels go to frames by their stored times. The
# first 50 frames span 1 s, the last 25 the next 2 s; labels cover 1 s, so
# about 25 frames are unlabelled (by frame index at the mean rate, 48)
mk "$tmp/vfr.mp4" "movie=$S,settb=1/1000,setpts='if(lt(N,50),N*20,1000+(N-50)*80)',format=yuv420p"
mkdir "$tmp/vl" && printf '0\t0.5\tsil\n0.5\t1.0\tAA\n' > "$tmp/vl/vfr.tsv"
"$EVS" build -q -o "$tmp/vfr.evsm" --labels "$tmp/vl" --report "$tmp/vrep" "$tmp/vfr.mp4" 2> "$err"
nolab=$(grep -o '"frames_without_phone": [0-9]*' "$tmp/vrep/stats.json" 2> /dev/null | grep -o '[0-9]*$')
if [ -z "$nolab" ] || [ "$nolab" -lt 23 ] || [ "$nolab" -gt 26 ]; then
  echo "FAIL: VFR clip: ${nolab:-?} frames without a phone, want about 25"; cat "$err"; fail=1
else
  echo "ok: VFR clip: $nolab frames without a phone"
fi

# ---- a model, phone labels and a word list to be inputs below
"$EVS" build -q -o "$tmp/M.evsm" --labels "$data/align" "$S" "$data/video/bbbs4n.mpg" 2> "$err" \
  || { echo "FAIL: build"; cat "$err"; exit 1; }
"$EVS" align -q "$S" --words "$data/align/bbaf2n.align" -o "$tmp/ph.tsv" 2> "$err" \
  || { echo "FAIL: align"; cat "$err"; exit 1; }
"$EVS" corpus design -q -o "$tmp/W.txt" --seed 1 --generations 5 --time-limit 0 --no-prompts \
  2> "$err" || { echo "FAIL: corpus design"; cat "$err"; exit 1; }

# ---- an output that is an input (by inode) is refused, the input untouched
cp "$S" "$tmp/v.mpg"
cp "$data/align/bbaf2n.align" "$tmp/v.align"
ln "$tmp/M.evsm" "$tmp/hard.evsm"
before=$(sum "$tmp"/M.evsm "$tmp"/v.mpg "$tmp"/v.align "$tmp"/ph.tsv "$tmp"/W.txt)
expect_fail 2 "synth -o the model" "$EVS" synth "$tmp/M.evsm" "$tmp/ph.tsv" -o "$tmp/M.evsm"
expect_msg "synth -o the model" "is also an input"
expect_fail 2 "synth -o a hard link of the model" "$EVS" synth "$tmp/M.evsm" "$tmp/ph.tsv" -o "$tmp/hard.evsm"
expect_fail 2 "synth -o the labels, spelled differently" \
  "$EVS" synth "$tmp/M.evsm" "$tmp/ph.tsv" -o "$tmp/out/../ph.tsv"
expect_fail 2 "build -o its video" "$EVS" build -q -o "$tmp/v.mpg" "$tmp/v.mpg"
expect_fail 2 "align -o its words" "$EVS" align "$tmp/v.mpg" --words "$tmp/v.align" -o "$tmp/v.align"
expect_fail 2 "record -o = --timeline-out" "$EVS" record --words "$tmp/W.txt" -o "$tmp/out/c.mp4" \
  --timeline-out "$tmp/out/c.mp4" -f lavfi -i "testsrc=d=1[out0];sine=d=1[out1]"
expect_msg "record -o = --timeline-out" "is both -o and --timeline-out"
expect_fail 2 "record --labels-out = --words" "$EVS" record --words "$tmp/W.txt" -o "$tmp/out/c.mp4" \
  --labels-out "$tmp/W.txt" -f lavfi -i "testsrc=d=1[out0];sine=d=1[out1]"
after=$(sum "$tmp"/M.evsm "$tmp"/v.mpg "$tmp"/v.align "$tmp"/ph.tsv "$tmp"/W.txt)
[ "$before" = "$after" ] || { echo "FAIL: an input changed"; fail=1; }
ls "$tmp" | grep -q '\.part-' && { echo "FAIL: temporaries left: $(ls "$tmp")"; fail=1; }
# an output named once, existing from an earlier run, is still replaced
"$EVS" synth -q "$tmp/M.evsm" "$tmp/ph.tsv" -o "$tmp/o.mp4" && "$EVS" synth -q "$tmp/M.evsm" "$tmp/ph.tsv" -o "$tmp/o.mp4" \
  || { echo "FAIL: rewriting an earlier output"; fail=1; }

# ---- eval: a clip with no face beside a good one is reported, not a crash;
# a face after a second of grey frames is found; -o is checked before the
# run; two clips of one base name are refused
A="aformat=sample_fmts=flt:channel_layouts=mono,asetnsamples=n=1024"
mk "$tmp/noface.mp4" "testsrc=size=360x288:rate=25:d=3,format=yuv420p[out0];amovie=$S,$A[out1]"
mk -t 3 "$tmp/greystart.mp4" "color=gray:size=360x288:rate=25:d=1.2[g];movie=$S,setpts=N/25/TB,trim=duration=1.8[v];[g][v]concat=n=2:v=1:a=0,format=yuv420p[out0];amovie=$S,$A[out1]"
mkdir "$tmp/L" "$tmp/dup"
cp "$data/align/bgahzn.align" "$tmp/L/"
cp "$data/align/bbaf2n.align" "$tmp/L/noface.align"
cp "$data/align/bbaf2n.align" "$tmp/L/greystart.align"
cp "$tmp/noface.mp4" "$tmp/dup/noface.mp4"
"$EVS" eval -q "$tmp/M.evsm" "$data/video/bgahzn.mpg" "$tmp/noface.mp4" "$tmp/greystart.mp4" \
  --labels "$tmp/L" --alpha 0.5 -o "$tmp/ev" 2> "$err"
rc=$?
if [ $rc -ne 0 ] || ! grep -q "Not scored: noface (no face" "$tmp/ev/report.md" 2> /dev/null ||
   grep -q "Not scored:.*greystart" "$tmp/ev/report.md"; then
  echo "FAIL: eval with a face-less clip: exit $rc"; cat "$err"; grep "Not scored" "$tmp/ev/report.md"; fail=1
else
  echo "ok: eval with a face-less clip: $(grep 'Not scored' "$tmp/ev/report.md")"
fi
# one alpha: no fit over alpha is printed as numbers (it was "nan"), and the
# table runs unbroken from the header to the oracle row
if grep -qi "nan" "$tmp/ev/report.md" ||
   ! grep -A1 "^| real (held-out)" "$tmp/ev/report.md" | grep -q "^| oracle"; then
  echo "FAIL: eval report with one alpha"; grep -n -i "nan\|^| real\|^| oracle" "$tmp/ev/report.md"; fail=1
else
  echo "ok: eval report with one alpha: $(grep '^Emphasis' "$tmp/ev/report.md")"
fi
expect_fail 1 "eval -o into a missing folder" "$EVS" eval -q "$tmp/M.evsm" "$data/video/bgahzn.mpg" \
  --labels "$tmp/L" -o "$tmp/out/no/such/dir"
expect_fail 2 "eval of two clips named alike" "$EVS" eval -q "$tmp/M.evsm" "$tmp/noface.mp4" \
  "$tmp/dup/noface.mp4" --labels "$tmp/L" -o "$tmp/out/ev"
expect_msg "eval of two clips named alike" "share the base name"

# ---- synth: --batch with two label files of one base name is refused
# before any video; labels longer than --onto are cut with a warning, not
# silently (and write nothing past the clip); --frames replaces a folder
# of an earlier run whole
mkdir "$tmp/b1" "$tmp/b2"
cp "$tmp/ph.tsv" "$tmp/b1/s.tsv" && cp "$tmp/ph.tsv" "$tmp/b2/s.tsv"
expect_fail 2 "synth --batch, one base name twice" "$EVS" synth --batch "$tmp/M.evsm" "$tmp/b1/s.tsv" \
  "$tmp/b2/s.tsv" -o "$tmp/out/batch"
expect_msg "synth --batch, one base name twice" "would both be"
printf '0\t2.4\tsil\n2.4\t2.5\tB\n2.5\t2.6\tIH\n2.6\t2.7\tN\n' > "$tmp/longsil.tsv"
"$EVS" synth "$tmp/M.evsm" "$tmp/longsil.tsv" --onto "$T/media/video_only.mp4" -o "$tmp/onto.mp4" 2> "$err"
rc=$?
if [ $rc -ne 0 ] || ! grep -q "labels after its end are cut" "$err"; then
  echo "FAIL: labels longer than --onto: exit $rc, no warning"; cat "$err"; fail=1
else
  echo "ok: labels longer than --onto: $(grep warning "$err")"
fi
"$EVS" synth -q "$tmp/M.evsm" "$data/align/bbaf2n.align" --audio "$S" --frames "$tmp/sfr" -o "$tmp/s1.mp4" &&
  "$EVS" synth -q "$tmp/M.evsm" "$tmp/longsil.tsv" --frames "$tmp/sfr" -o "$tmp/s2.mp4" \
  || { echo "FAIL: synth --frames twice"; fail=1; }
n=$(ls "$tmp/sfr" | grep -c '\.png$')
[ "$n" = 68 ] || { echo "FAIL: synth --frames again: $n frames, want 68 (stale frames kept)"; fail=1; }

# ---- label-corpus: a bad --report is the error shown (the labeller's
# mismatch message masked it)
expect_fail 1 "label-corpus --partial --report into a missing folder" "$EVS" label-corpus -q "$S" \
  --words "$tmp/W.txt" --partial --report /nonexistent/r.tsv -o "$tmp/out/lc.tsv"
expect_msg "label-corpus --partial --report into a missing folder" "/nonexistent/r.tsv"

# ---- synth --audio decodes only what the video spans: 30 s of labels with
# 10 minutes of speech take within 20 MB of the run without audio
# (ASan's allocator keeps freed memory in quarantine: no RSS budget there)
if [ -x /usr/bin/time ] && ! ldd "$EVS" 2> /dev/null | grep -q libasan; then
  mk "$tmp/ten.wav" "sine=f=300:r=16000:d=600,aformat=sample_fmts=s16"
  grep -v '^#' "$tmp/ph.tsv" > "$tmp/p1.tsv"
  for k in $(seq 0 9); do
    awk -F'\t' -v o=$((k * 3)) '{ printf "%.6f\t%.6f\t%s\n", $1 + o, $2 + o, $3 }' "$tmp/p1.tsv"
  done > "$tmp/ph30.tsv"
  kb() { /usr/bin/time -f '%M' -o "$tmp/rss" "$@" > /dev/null 2>&1 && cat "$tmp/rss"; }
  without=$(kb "$EVS" synth -q "$tmp/M.evsm" "$tmp/ph30.tsv" -o "$tmp/m30.mp4")
  with=$(kb "$EVS" synth -q "$tmp/M.evsm" "$tmp/ph30.tsv" --audio "$tmp/ten.wav" -o "$tmp/m30a.mp4")
  if [ -z "$without" ] || [ -z "$with" ] || [ $((with - without)) -gt 20480 ]; then
    echo "FAIL: synth --audio of 10 min for 30 s: ${with:-?} KB against ${without:-?} KB without audio"; fail=1
  else
    echo "ok: synth --audio of 10 min for 30 s: $with KB, $without KB without audio"
  fi
  "$EVS" probe "$tmp/m30a.mp4" | grep -q '^audio: aac' || { echo "FAIL: no audio in the 30 s video"; fail=1; }
else
  echo "note: the memory bound of synth --audio is checked in release builds only"
fi

# ---- numbers: a negative rate is refused, not taken for "the model's";
# a huge symbol in a labels file is clipped in the message
expect_fail 2 "synth --fps -5" "$EVS" synth "$tmp/M.evsm" "$tmp/ph.tsv" --fps -5 -o "$tmp/out/o.mp4"
expect_msg "synth --fps -5" "outside [1, 240]"
{ printf '0\t0.5\tsil\n0.5\t1.0\t'; head -c 100000 /dev/zero | tr '\0' 'A'; printf '\n'; } > "$tmp/huge.tsv"
expect_fail 1 "a 100 000-character symbol" "$EVS" synth "$tmp/M.evsm" "$tmp/huge.tsv" -o "$tmp/out/o.mp4"
[ "$(wc -c < "$err")" -lt 400 ] || { echo "FAIL: the symbol is printed whole ($(wc -c < "$err") bytes)"; fail=1; }

# ---- every input is looked at, every output checked before the work
expect_fail 1 "probe good bad good" "$EVS" probe "$S" "$tmp/huge.tsv" "$T/media/video_only.mp4"
[ "$(grep -c '^file:' "$tmp/stdout")" = 2 ] || { echo "FAIL: probe stopped at the bad file"; cat "$tmp/stdout"; fail=1; }
expect_fail 1 "corpus design --prompts into a missing folder" "$EVS" corpus design -q -o "$tmp/out/w.txt" \
  --generations 2 --time-limit 0 --prompts /nonexistent/x
expect_msg "corpus design --prompts into a missing folder" "/nonexistent/x.txt"

# ---- transcripts are checked like label files
head -c 4000 /dev/urandom > "$tmp/random.txt"
expect_fail 1 "align --transcript of random bytes" "$EVS" align "$S" --transcript "$tmp/random.txt" -o "$tmp/out/p.tsv"
expect_fail 1 "align --text ''" "$EVS" align "$S" --text "" -o "$tmp/out/p.tsv"
expect_msg "align --text ''" "holds no words"
expect_fail 1 "align --text of punctuation" "$EVS" align "$S" --text " ... !! " -o "$tmp/out/p.tsv"
expect_fail 1 "build --transcript of random bytes" "$EVS" build -q --transcript "$tmp/random.txt" -o "$tmp/out/t.evsm" "$S"
expect_fail 1 "cues --transcript of random bytes" "$EVS" cues -q "$S" --transcript "$tmp/random.txt" -o "$tmp/out/c.tsv"

# ---- inputs with no size: refused at once, no hang, no growth
mkfifo "$tmp/fifo"
expect_fail 1 "--dict /dev/zero" timeout 20 "$EVS" align "$S" --words "$data/align/bbaf2n.align" --dict /dev/zero -o "$tmp/out/p.tsv"
expect_msg "--dict /dev/zero" "not a regular file"
expect_fail 1 "labels from a FIFO" timeout 20 "$EVS" synth "$tmp/M.evsm" "$tmp/fifo" -o "$tmp/out/o.mp4"
expect_fail 1 "info of a folder" "$EVS" info "$tmp/out"
expect_msg "info of a folder" "is a directory"

# ---- PNG outputs on a full disk (a 1 MiB tmpfs, when this shell may mount
# one): exit 1 and nothing left, where OpenImageIO reported success
full=$tmp/full
mkdir "$full"
if mount -t tmpfs -o size=1m evs-test "$full" 2> /dev/null; then
  trap 'umount "$full" 2>/dev/null; chmod -R u+w "$tmp" 2>/dev/null; rm -rf "$tmp"' EXIT
  head -c 900000 /dev/zero > "$full/fill"
  nofull() { [ -z "$(ls -A "$full" | grep -v '^fill$')" ] || { echo "FAIL: $1 left $(ls -A "$full")"; fail=1; rm -rf "${full:?}"/[!f]*; }; }
  expect_fail 1 "frames onto a full disk" "$EVS" frames "$S" -o "$full/fr"
  expect_msg "frames onto a full disk" "disk full"; nofull frames
  expect_fail 1 "strip onto a full disk" "$EVS" synth strip "$S" -o "$full/s.png"
  nofull strip
  expect_fail 1 "synth --frames onto a full disk" "$EVS" synth "$tmp/M.evsm" "$tmp/ph.tsv" -o "$tmp/out/o.mp4" --frames "$full/sf"
  nofull "synth --frames"
  expect_fail 1 "build --report onto a full disk" "$EVS" build -q -o "$tmp/out/m.evsm" --report "$full/rep" "$S"
  nofull "build --report"
  umount "$full"
else
  echo "note: cannot mount a tmpfs here; the full-disk cases are not run"
fi

# ---- output folders are written whole: no stale frames, no partial or
# temporary folder after a failure or a signal, other files never touched
"$EVS" frames -q "$S" -o "$tmp/fr" && "$EVS" frames -q "$tmp/small.mp4" -o "$tmp/fr" \
  || { echo "FAIL: frames twice"; fail=1; }
"$EVS" frames -q "$tmp/small.mp4" -o "$tmp/fr_ref"
n=$(ls "$tmp/fr" | grep -c '\.png$') want=$(ls "$tmp/fr_ref" | grep -c '\.png$')
[ "$n" = "$want" ] && [ "$n" -lt 75 ] || { echo "FAIL: frames again into a folder: $n frames, want $want (stale frames kept)"; fail=1; }
mkdir "$tmp/mine" && echo keep > "$tmp/mine/notes.txt"
expect_fail 1 "frames into a folder of other files" "$EVS" frames "$S" -o "$tmp/mine"
[ "$(ls "$tmp/mine")" = notes.txt ] || { echo "FAIL: a folder of other files was changed"; fail=1; }
mk "$tmp/long.mp4" "testsrc=size=640x480:rate=25:duration=40,format=yuv420p"
"$EVS" frames -q "$tmp/long.mp4" -o "$tmp/fr2" 2> /dev/null &
pid=$!
sleep 1
kill -TERM $pid
wait $pid
left=$(ls "$tmp" | grep -E '^fr2' || true)
[ -z "$left" ] || { echo "FAIL: frames killed by SIGTERM left: $left"; fail=1; }
ls "$tmp" | grep -q 'evs-tmp\|evs-old' && { echo "FAIL: temporary folders left: $(ls "$tmp")"; fail=1; }

# ---- record stopped by SIGINT, SIGTERM or SIGHUP keeps what it captured
# (the realtime filter makes the lavfi input run at the clock's pace)
for sig in INT TERM HUP; do
  rm -f "$tmp"/c.*
  "$EVS" record -q --words "$tmp/W.txt" -o "$tmp/c.mp4" -f lavfi --lead 0.5 \
    -i "testsrc=size=160x120:rate=25:d=60,realtime[out0];sine=d=60[out1]" < /dev/null 2> "$err" &
  pid=$!
  sleep 2
  kill -$sig $pid
  wait $pid
  rc=$?
  if [ $rc -ne 1 ] || ! grep -q "interrupted after" "$err" || [ ! -s "$tmp/c.mp4" ] ||
     [ ! -s "$tmp/c.timeline.tsv" ] || ! "$EVS" probe "$tmp/c.mp4" > /dev/null 2>&1; then
    echo "FAIL: record stopped by SIG$sig: exit $rc, $(ls "$tmp" | grep '^c\.' | tr '\n' ' ')"; cat "$err"; fail=1
  else
    echo "ok: record stopped by SIG$sig keeps $("$EVS" probe "$tmp/c.mp4" | grep duration)"
  fi
  ls "$tmp" | grep -q '\.part-' && { echo "FAIL: SIG$sig left a temporary"; fail=1; }
done

exit $fail
