#!/usr/bin/env bash
# evs eval streams a held-out clip: its peak memory does not grow with the
# clip's length. The same sentence looped to 15 s and to 30 s (both longer
# than the frames eval keeps in memory) must peak within 40 MB of each
# other; holding every frame of the clip costs about 10 MB per second.
# (ASan's allocator keeps freed memory in quarantine: no RSS budget there.)
. "$(dirname "$0")/lib.bash"
need_data
: "${EVS_MKMEDIA:?}"
if [ ! -x /usr/bin/time ] || ldd "$EVS" 2> /dev/null | grep -q libasan; then
  echo "SKIP: the memory bound of eval is checked in release builds with /usr/bin/time"
  exit 77
fi
S=$data/video/bgahzn.mpg
"$EVS" build -q -o "$tmp/M.evsm" --labels "$data/align" "$data/video/bbaf2n.mpg" \
  "$data/video/bbbs4n.mpg" 2> "$err" || { echo "FAIL: build"; cat "$err"; exit 1; }
"$EVS" align -q "$S" --words "$data/align/bgahzn.align" -o "$tmp/ph.tsv" > /dev/null 2> "$err" \
  || { echo "FAIL: align"; cat "$err"; exit 1; }
mkdir "$tmp/L"
# loop N: the 3 s sentence N times over (concatenated: movie's own loop
# drops a GOP at each turn), and its phones shifted to match
for n in 5 10; do
  graph="" pads=""
  for i in $(seq $n); do graph="${graph}movie=$S[v$i];" pads="$pads[v$i]"; done
  "$EVS_MKMEDIA" "$tmp/loop$n.mp4" "$graph${pads}concat=n=$n:v=1:a=0,setpts=N/25/TB,format=yuv420p" \
    2> "$err" || { echo "FAIL: mkmedia"; cat "$err"; exit 1; }
  grep -v '^#' "$tmp/ph.tsv" | awk -F'\t' -v n=$n '
    { s[NR] = $1; e[NR] = $2; p[NR] = $3 }
    END { for (k = 0; k < n; k++) for (j = 1; j <= NR; j++)
            printf "%.6f\t%.6f\t%s\n", s[j] + 3 * k, (j == NR ? 3 : e[j]) + 3 * k, p[j] }' \
    > "$tmp/L/loop$n.tsv"
done
kb() { /usr/bin/time -f '%M' -o "$tmp/rss" "$@" > /dev/null 2> "$err" && cat "$tmp/rss"; }
for n in 5 10; do
  rss[$n]=$(kb "$EVS" eval -q "$tmp/M.evsm" "$tmp/loop$n.mp4" --labels "$tmp/L" --alpha 0.5 \
    --mismatches 0 -o "$tmp/ev$n") || { echo "FAIL: eval of the $((n * 3)) s clip"; cat "$err"; exit 1; }
  grep -q '"registered": true' "$tmp/ev$n/report.json" \
    || { echo "FAIL: the $((n * 3)) s clip was not scored"; grep -i reason "$tmp/ev$n/report.json"; fail=1; }
done
growth=$((rss[10] - rss[5]))
if [ $growth -gt 40960 ]; then
  echo "FAIL: eval peak RSS grows with the clip: ${rss[5]} KB for 15 s, ${rss[10]} KB for 30 s"
  fail=1
else
  echo "ok: eval peak RSS ${rss[5]} KB for 15 s, ${rss[10]} KB for 30 s"
fi
exit $fail
