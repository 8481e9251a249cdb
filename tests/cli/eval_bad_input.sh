#!/usr/bin/env bash
# `evs eval` bad input: held-out clips of other people (the model cannot
# explain their faces, so nothing is scored), missing labels, an alpha list
# out of range, a missing model. Each prints one `evs:` line, exits 1 (2 for
# a malformed command line) and leaves no report directory.
. "$(dirname "$0")/lib.bash"
need_data
others=$EVS_SRC/tests/data/grid_others

if ! "$EVS" build -q -o "$tmp/m.evsm" --rank 6 --labels "$data/align" \
     "$data/video/bbaf2n.mpg" "$data/video/bbbs4n.mpg"; then
  echo "FAIL: evs build"; exit 1
fi
# GRID-style word timings for the other speakers' sentences, so that only
# registration can reject them
mkdir "$tmp/lab"
cp "$data/align/bgahzn.align" "$tmp/lab/"
printf '0 12500 sil\n12500 20000 lay\n20000 30000 blue\n30000 35000 at\n35000 42000 x\n42000 52000 four\n52000 62000 now\n62000 75000 sil\n' > "$tmp/lab/lbax4n.align"
printf '0 12500 sil\n12500 20000 bin\n20000 30000 red\n30000 35000 by\n35000 42000 k\n42000 52000 seven\n52000 62000 now\n62000 75000 sil\n' > "$tmp/lab/brbk7n.align"

# ev MODEL ARGS...: `evs eval` with the report to $tmp/out/rep, where
# expect_fail checks that nothing is left.
ev() { local model=$1; shift; "$EVS" eval -q "$model" -o "$tmp/out/rep" "$@"; }
m=$tmp/m.evsm lab=$tmp/lab clip=$data/video/bgahzn.mpg
expect_fail 1 "other speakers only" ev "$m" --labels "$lab" "$others/lbax4n.mpg" "$others/brbk7n.mpg"
expect_msg "other speakers: message" "could be registered"
expect_fail 1 "missing labels" ev "$m" --labels "$lab" "$data/video/bras9a.mpg"
expect_msg "missing labels: message names the clip" "bras9a"
expect_fail 1 "alpha out of range" ev "$m" --labels "$lab" --alpha 0,1.5 "$clip"
expect_fail 1 "negative alpha" ev "$m" --labels "$lab" --alpha -0.2 "$clip"
expect_fail 2 "alpha not a number" ev "$m" --labels "$lab" --alpha 0,abc "$clip"
expect_fail 1 "no such model" ev "$tmp/none.evsm" --labels "$lab" "$clip"
expect_fail 1 "not a model" ev "$data/align/bgahzn.align" --labels "$lab" "$clip"
expect_fail 2 "no labels option" ev "$m" "$clip"

[ $fail -eq 0 ] && echo "eval bad input OK"
exit $fail
