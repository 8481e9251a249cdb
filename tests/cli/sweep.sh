#!/usr/bin/env bash
# The CLI sweep: every subcommand over a corpus of hostile inputs (labels,
# media, models, output paths, signals). Whatever the input, a run exits
# 0, 1 or 2; a failing run prints exactly one `evs:` error line (after any
# `evs: warning:` lines) and no sanitizer
# report; no temporary (.part-*, .evs-tmp-*, .evs-old-*) is left; the
# inputs are unchanged (checksums before and after); /dev/null stays a
# device. The exact messages of known problems are in robust.sh; this is
# the broad net. EVS_SWEEP_TIMEOUT (default 120 s) bounds each run.
. "$(dirname "$0")/lib.bash"
need_data
: "${EVS_MKMEDIA:?}"
limit=${EVS_SWEEP_TIMEOUT:-120}
T=$EVS_SRC/tests/data
S=$data/video/bbaf2n.mpg
in=$tmp/in
o=$tmp/o
mkdir "$in" "$o"
mk() { "$EVS_MKMEDIA" "$@" 2> "$tmp/mk.err" || { echo "FAIL: mkmedia $*"; cat "$tmp/mk.err"; exit 1; }; }
nrun=0 nok=0 nfail=0
t0=$(date +%s)

# run WHAT CMD...: run under the limit and hold it to the convention.
run() {
  local what=$1 rc lines left
  shift
  nrun=$((nrun + 1))
  timeout -s KILL "$limit" "$@" > "$tmp/stdout" 2> "$tmp/stderr" < /dev/null
  rc=$?
  if [ $rc -gt 2 ]; then
    echo "FAIL: $what: exit $rc"; tail -5 "$tmp/stderr"; fail=1
  elif [ $rc -ne 0 ]; then
    # warnings ("evs: warning: ...", e.g. each mismatch of label-corpus) may
    # come before the error; the error itself is one line
    lines=$(grep -vc '^evs: warning: ' "$tmp/stderr")
    if [ "$lines" -ne 1 ] || ! grep -v '^evs: warning: ' "$tmp/stderr" | grep -q '^evs: '; then
      echo "FAIL: $what: exit $rc, stderr is not one 'evs:' line:"; head -5 "$tmp/stderr"; fail=1
    fi
  fi
  if grep -qiE 'sanitizer|runtime error|malloc|double free|corrupted' "$tmp/stderr"; then
    echo "FAIL: $what: memory error reported:"; head -5 "$tmp/stderr"; fail=1
  fi
  left=$(find "$tmp" \( -name '*.part-*' -o -name '*.evs-tmp-*' -o -name '*.evs-old-*' \) -print -quit)
  if [ -n "$left" ]; then
    echo "FAIL: $what: left $left"; fail=1
    find "$tmp" \( -name '*.part-*' -o -name '*.evs-tmp-*' -o -name '*.evs-old-*' \) -exec rm -rf {} +
  fi
  [ $rc -eq 0 ] && nok=$((nok + 1)) || nfail=$((nfail + 1))
  last_rc=$rc
  [ -n "${SWEEP_VERBOSE:-}" ] && echo "run: $what: exit $rc $(head -c 200 "$tmp/stderr")"
  return 0
}

# refuse WHAT OUT CMD...: run, and the run must fail with exit 1 and leave
# nothing at OUT (an output path, or "" for none).
refuse() {
  local what=$1 out=$2
  shift 2
  run "$what" "$@"
  [ "$last_rc" -eq 1 ] || { echo "FAIL: $what: exit $last_rc (want 1)"; head -3 "$tmp/stderr"; fail=1; }
  [ -z "$out" ] || [ ! -e "$out" ] || { echo "FAIL: $what: left $out"; fail=1; rm -rf "$out"; }
}

# ------------------------------------------------------------ the corpus
# good inputs, to pair with the hostile ones
cp "$S" "$in/good.mpg"
cp "$data/align/bbaf2n.align" "$in/good.align"
"$EVS" build -q -o "$in/M.evsm" --labels "$data/align" "$S" "$data/video/bbbs4n.mpg" 2> "$err" \
  || { echo "FAIL: build"; cat "$err"; exit 1; }
"$EVS" align -q "$S" --words "$data/align/bbaf2n.align" -o "$in/ph.tsv" > /dev/null 2> "$err" \
  || { echo "FAIL: align"; cat "$err"; exit 1; }
"$EVS" corpus design -q -o "$in/W.txt" --seed 1 --generations 5 --time-limit 0 --no-prompts \
  2> "$err" || { echo "FAIL: corpus design"; cat "$err"; exit 1; }
"$EVS" say -q "bin blue at f two now" -o "$in/say.tsv" --wav "$in/say.wav" 2> "$err" \
  || { echo "FAIL: say"; cat "$err"; exit 1; }

# labels
printf '' > "$in/l_empty.tsv"
head -c 3000 /dev/urandom > "$in/l_random.tsv"
printf '0\t0.5\tsil\n0.4\t0.9\tB\n' > "$in/l_overlap.tsv"
printf '0.5\t1.0\tB\n0\t0.5\tsil\n' > "$in/l_unsorted.tsv"
printf -- '-1\t0.5\tsil\n0.5\t1\tB\n' > "$in/l_negative.tsv"
printf 'nan\t0.5\tsil\n0.5\tinf\tB\n' > "$in/l_nan.tsv"
{ printf '0\t'; printf '9%.0s' $(seq 309); printf '\tsil\n'; } > "$in/l_digits.tsv"
{ printf '0\t0.5\tsil\n0.5\t1.0\t'; head -c 100000 /dev/zero | tr '\0' 'A'; printf '\n'; } > "$in/l_symbol.tsv"
printf '0\t2.4\tsil\n2.4\t2.5\tB\n2.5\t2.6\tIH\n2.6\t2.7\tN\n' > "$in/l_longsil.tsv"
printf '0\t0.01\tsil\n' > "$in/l_tiny.tsv"
printf '0\t0.5\tsil\n0.5\t1.0\tZZZQ\n' > "$in/l_unknown.tsv"
printf '0\t100000\tsil\n' > "$in/l_long.tsv"
printf '0 12500 sil\n12500 25000 bin\n' > "$in/l_words.align"
printf '\xff\xfe0\x00\t\x00' > "$in/l_utf16cut.tsv"
labels=("$in"/l_*)

# media
mk "$in/m_one.mp4" "testsrc=size=160x120:rate=25,trim=end_frame=1,format=yuv420p"
mk "$in/m_odd.mp4" "movie=$S,crop=359:287,scale=181:143,format=yuv444p"
mk -v ffv1 "$in/m_gray.mkv" "movie=$S,format=gray"
mk "$in/m_10bit.mp4" "movie=$S,format=yuv420p10le"
mk "$in/m_vfr.mp4" "movie=$S,settb=1/1000,setpts='floor(N/2)*80+mod(N,2)*20',format=yuv420p"
mk -r 90 "$in/m_rot.mp4" "movie=$S,setpts=N/25/TB,format=yuv420p"
mk "$in/m_noface.mp4" "testsrc=size=360x288:rate=25:d=2,format=yuv420p[out0];sine=d=2[out1]"
mk "$in/m_twofaces.mp4" "movie=$S[a];movie=$S[b];[a][b]hstack,format=yuv420p"
mk "$in/m_grey.mp4" "color=gray:size=360x288:rate=25:d=1,format=yuv420p"
mk "$in/m_audio.wav" "sine=f=300:d=2"
mk "$in/m_x.mp4" "movie=$S:loop=2,setpts=N/25/TB,format=yuv420p[out0];amovie=$S:loop=2,aformat=sample_fmts=flt,asetnsamples=n=1024,asetpts=N/SR/TB[out1]"
head -c $(($(stat -c %s "$in/m_x.mp4") / 2)) "$in/m_x.mp4" > "$in/m_cut.mp4"
head -c $(($(stat -c %s "$S") * 3 / 5)) "$S" > "$in/m_cut.mpg"
head -c 2000 /dev/urandom > "$in/m_random.mp4"
mkdir "$in/m_dir"
media=("$in"/m_*)

# models
head -c $(($(stat -c %s "$in/M.evsm") / 2)) "$in/M.evsm" > "$in/x_trunc.evsm"
cp "$in/M.evsm" "$in/x_flip.evsm"
printf '\x55' | dd of="$in/x_flip.evsm" bs=1 seek=$(($(stat -c %s "$in/M.evsm") / 3)) conv=notrunc 2> /dev/null
head -c 4096 /dev/urandom > "$in/x_random.evsm"
printf '' > "$in/x_empty.evsm"
models=("$in"/x_*)
# CRC-valid models with one value patched (NaN/Inf in a region's mean,
# basis, coefficients or singular values; fps 0 or NaN): only validation
# can refuse them
: "${EVS_MKMODEL:?}"
for w in fps0 fps-nan nan-mean inf-basis nan-coeffs inf-sv; do
  "$EVS_MKMODEL" "$in/M.evsm" "$in/v_$w.evsm" "$w" 2> "$err" || { echo "FAIL: mkmodel $w"; cat "$err"; exit 1; }
done
bad_models=("$in"/v_*)

# special inputs
mkfifo "$in/fifo"
specials=(/dev/zero "$in/fifo" "$in/m_dir" /dev/null)

sums() { find "$in" -type f -print0 | sort -z | xargs -0 cksum; }
sums > "$tmp/sums.before"
echo "sweep: corpus of ${#labels[@]} label files, ${#media[@]} media, $((${#models[@]} + ${#bad_models[@]})) models; $(($(date +%s) - t0)) s"

# ------------------------------------------------------------ the matrix
for m in "${media[@]}"; do
  b=$(basename "$m")
  run "probe $b" "$EVS" probe "$m"
  run "frames $b" "$EVS" frames -q "$m" -o "$o/fr_$b"
  run "audio $b" "$EVS" audio -q "$m" -o "$o/a_$b.wav"
  run "build $b" "$EVS" build -q --rank 5 -o "$o/b_$b.evsm" "$m"
  run "synth --onto $b" "$EVS" synth -q "$in/M.evsm" "$in/ph.tsv" --onto "$m" -o "$o/s_$b.mp4"
  run "synth --audio $b" "$EVS" synth -q "$in/M.evsm" "$in/ph.tsv" --audio "$m" -o "$o/sa_$b.mp4"
  run "align $b" "$EVS" align -q "$m" --words "$in/good.align" -o "$o/al_$b.tsv"
  run "strip $b" "$EVS" synth strip -q "$S" "$m" -o "$o/st_$b.png"
  run "label-corpus $b" "$EVS" label-corpus -q "$m" --words "$in/W.txt" -o "$o/lc_$b.tsv"
  run "record --input $b" "$EVS" record -q --words "$in/W.txt" -i "$m" -o "$o/r_$b.mp4"
done
# eval is the slow one: the media most likely to reach its inner loops
for m in "$in/m_one.mp4" "$in/m_noface.mp4" "$in/m_vfr.mp4" "$in/m_cut.mpg" "$in/m_twofaces.mp4"; do
  b=$(basename "$m")
  run "eval $b" "$EVS" eval -q "$in/M.evsm" "$m" --labels "$in/good.align" --alpha 0.5 -o "$o/ev_$b"
done
for l in "${labels[@]}"; do
  b=$(basename "$l")
  run "synth $b" "$EVS" synth -q "$in/M.evsm" "$l" -o "$o/s_$b.mp4"
  run "synth --onto $b" "$EVS" synth -q "$in/M.evsm" "$l" --onto "$T/media/video_only.mp4" -o "$o/so_$b.mp4"
  run "labels convert $b" "$EVS" labels convert -q "$l" -o "$o/c_$b.TextGrid"
  run "labels show $b" "$EVS" labels show "$l"
  run "align --words $b" "$EVS" align -q "$S" --words "$l" -o "$o/al_$b.tsv"
  run "align --transcript $b" "$EVS" align -q "$S" --transcript "$l" -o "$o/at_$b.tsv"
  run "cues --labels $b" "$EVS" cues -q "$S" --labels "$l" -o "$o/cu_$b.tsv"
  run "visemes $b" "$EVS" visemes "$in/ph.tsv" "$l"
done
run "eval bad labels" "$EVS" eval -q "$in/M.evsm" "$S" --labels "$in/l_longsil.tsv" --alpha 0.5 -o "$o/ev_l"
for x in "${models[@]}"; do
  b=$(basename "$x")
  run "info $b" "$EVS" info "$x"
  run "synth $b" "$EVS" synth -q "$x" "$in/ph.tsv" -o "$o/s_$b.mp4"
  run "say $b" "$EVS" say -q "$x" "bin blue" -o "$o/say_$b.mp4"
  run "eval $b" "$EVS" eval -q "$x" "$S" --labels "$in/good.align" -o "$o/ev_$b"
done
# every subcommand that reads a model refuses the patched ones
for x in "${bad_models[@]}"; do
  b=$(basename "$x" .evsm)
  refuse "info $b" "" "$EVS" info "$x"
  refuse "synth $b" "$o/v_$b.mp4" "$EVS" synth -q "$x" "$in/ph.tsv" -o "$o/v_$b.mp4"
  refuse "synth --onto $b" "$o/vo_$b.mp4" "$EVS" synth -q "$x" "$in/ph.tsv" \
    --onto "$T/media/video_only.mp4" -o "$o/vo_$b.mp4"
  refuse "synth --batch $b" "$o/vb_$b" "$EVS" synth --batch -q "$x" "$in/ph.tsv" -o "$o/vb_$b"
  refuse "say $b" "$o/vs_$b.mp4" "$EVS" say -q "$x" "bin blue" -o "$o/vs_$b.mp4"
  refuse "eval $b" "$o/ve_$b" "$EVS" eval -q "$x" "$S" --labels "$in/good.align" --alpha 0.5 \
    -o "$o/ve_$b"
  refuse "align --speaker $b" "$o/va_$b.tsv" "$EVS" align -q "$S" --speaker "$x" -o "$o/va_$b.tsv"
done
for sp in "${specials[@]}"; do
  b=$(basename "$sp")
  run "probe $b" "$EVS" probe "$sp"
  run "info $b" "$EVS" info "$sp"
  run "synth labels $b" "$EVS" synth -q "$in/M.evsm" "$sp" -o "$o/sp_$b.mp4"
  run "align --dict $b" "$EVS" align -q "$S" --words "$in/good.align" --dict "$sp" -o "$o/ad_$b.tsv"
  run "corpus score $b" "$EVS" corpus score "$sp"
  run "record --words $b" "$EVS" record -q --words "$sp" -f lavfi -i "testsrc=d=1[out0];sine=d=1[out1]" -o "$o/rw_$b.mp4"
done

# ------------------------------------------------------------ output paths
run "synth -o its model" "$EVS" synth -q "$in/M.evsm" "$in/ph.tsv" -o "$in/M.evsm"
run "synth -o its labels" "$EVS" synth -q "$in/M.evsm" "$in/ph.tsv" -o "$in/ph.tsv"
run "build -o its video" "$EVS" build -q -o "$in/good.mpg" "$in/good.mpg"
run "align -o its words" "$EVS" align -q "$in/good.mpg" --words "$in/good.align" -o "$in/good.align"
run "labels convert -o itself" "$EVS" labels convert -q "$in/good.align" -o "$in/good.align"
run "record -o = --timeline-out" "$EVS" record -q --words "$in/W.txt" -o "$o/c.mp4" --timeline-out "$o/c.mp4" \
  -f lavfi -i "testsrc=d=1[out0];sine=d=1[out1]"
mkdir "$o/ro" && chmod 555 "$o/ro"
if [ "$(id -u)" -ne 0 ]; then
  run "synth into a read-only folder" "$EVS" synth -q "$in/M.evsm" "$in/ph.tsv" -o "$o/ro/x.mp4"
  [ -z "$(ls -A "$o/ro")" ] || { echo "FAIL: wrote into a read-only folder"; fail=1; }
fi
chmod 755 "$o/ro"
mkfifo "$o/outfifo"
cat "$o/outfifo" > /dev/null &
reader=$!
run "labels convert -o a FIFO" "$EVS" labels convert -q "$in/good.align" -o "$o/outfifo"
kill $reader 2> /dev/null; wait $reader 2> /dev/null
[ -p "$o/outfifo" ] || { echo "FAIL: the FIFO was replaced"; fail=1; }
run "labels convert -o /dev/null" "$EVS" labels convert -q "$in/good.align" -o /dev/null --to tsv
run "synth -o /dev/null" "$EVS" synth -q "$in/M.evsm" "$in/ph.tsv" -o /dev/null
[ -c /dev/null ] || { echo "FAIL: /dev/null is no longer a character device"; fail=1; }
ln -s "$o/nowhere/x.tsv" "$o/dangling"
run "labels convert -o a dangling link" "$EVS" labels convert -q "$in/good.align" -o "$o/dangling"
ln -s "$o/target.tsv" "$o/link.tsv" && : > "$o/target.tsv"
run "labels convert -o a link" "$EVS" labels convert -q "$in/good.align" -o "$o/link.tsv" --to tsv
[ -L "$o/link.tsv" ] && [ -s "$o/target.tsv" ] || { echo "FAIL: -o a symlink did not write its target"; fail=1; }
long=$(printf 'n%.0s' $(seq 250)).tsv
run "labels convert -o a 254-byte name" "$EVS" labels convert -q "$in/good.align" -o "$o/$long" --to tsv
[ -s "$o/$long" ] || { echo "FAIL: no output under a 254-byte name"; fail=1; }
full=$o/full
mkdir "$full"
if mount -t tmpfs -o size=1m evs-sweep "$full" 2> /dev/null; then
  trap 'umount "$full" 2>/dev/null; chmod -R u+w "$tmp" 2>/dev/null; rm -rf "$tmp"' EXIT
  head -c 1000000 /dev/zero > "$full/fill" 2> /dev/null
  run "synth onto a full disk" "$EVS" synth -q "$in/M.evsm" "$in/ph.tsv" -o "$full/x.mp4" --frames "$full/fr"
  run "frames onto a full disk" "$EVS" frames -q "$S" -o "$full/fr2"
  run "build onto a full disk" "$EVS" build -q --rank 5 -o "$full/m.evsm" --report "$full/rep" "$S"
  run "align onto a full disk" "$EVS" align -q "$S" --words "$in/good.align" -o "$full/p.TextGrid"
  run "audio onto a full disk" "$EVS" audio -q "$S" -o "$full/a.wav"
  left=$(ls -A "$full" | grep -v '^fill$' || true)
  for f in $left; do
    [ -d "$full/$f" ] || [ -s "$full/$f" ] || { echo "FAIL: empty $f left on the full disk"; fail=1; }
  done
  umount "$full"
else
  echo "note: cannot mount a tmpfs here; the full-disk runs are skipped"
fi

# ------------------------------------------------------------ signals
mk "$in/s_long.mp4" "testsrc=size=640x480:rate=25:d=30,format=yuv420p"
sums > "$tmp/sums.before" # the long clip is an input too
for sig in INT TERM HUP; do
  for c in frames build synth; do
    case $c in
      frames) set -- "$EVS" frames -q "$in/s_long.mp4" -o "$o/sig_fr" ;;
      build) set -- "$EVS" build -q --rank 5 -o "$o/sig.evsm" --report "$o/sig_rep" "$in/s_long.mp4" ;;
      synth) set -- "$EVS" synth -q "$in/M.evsm" "$in/l_long.tsv" -o "$o/sig.mp4" --frames "$o/sig_sfr" ;;
    esac
    nrun=$((nrun + 1))
    "$@" 2> "$tmp/stderr" < /dev/null &
    pid=$!
    sleep 1
    kill -$sig $pid 2> /dev/null
    wait $pid
    rc=$?
    case $rc in 0 | 1 | 2 | 129 | 130 | 143) ;; *) echo "FAIL: $c killed by SIG$sig: exit $rc"; fail=1 ;; esac
    left=$(find "$tmp" \( -name '*.part-*' -o -name '*.evs-tmp-*' -o -name '*.evs-old-*' \) -print)
    [ -z "$left" ] || { echo "FAIL: $c killed by SIG$sig left $left"; fail=1; rm -rf $left; }
    rm -rf "$o"/sig*
  done
done

sums > "$tmp/sums.after"
if ! cmp -s "$tmp/sums.before" "$tmp/sums.after"; then
  echo "FAIL: inputs changed:"; diff "$tmp/sums.before" "$tmp/sums.after" | head; fail=1
fi
[ -c /dev/null ] || { echo "FAIL: /dev/null is no longer a character device"; fail=1; }
echo "sweep: $nrun runs ($nok exit 0, $nfail refused) in $(($(date +%s) - t0)) s"
exit $fail
