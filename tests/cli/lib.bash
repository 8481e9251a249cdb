# Shared by the CLI tests: `. "$(dirname "$0")/lib.bash"` at the top of a
# tests/cli/*.sh script. Not a test itself: CMake registers only *.sh here.
#
# Gives the script: set -u, $data (the bundled GRID s1 clips), a scratch
# directory $tmp removed at exit with an empty $tmp/out for the outputs of
# commands that should fail, fail=0, and the checks below. The CLI
# convention they hold commands to: a failing command prints exactly one
# line `evs: <domain>: <message>` on stderr, exits 1 (2 for usage errors)
# and leaves no output or temporary behind.
set -u
: "${EVS:?}"
data=${EVS_SRC:-}/tests/data/grid_s1
fail=0
tmp=$(mktemp -d "${TMPDIR:-/tmp}/evs_cli.XXXXXX")
# chmod: a test may leave a read-only folder behind
trap 'chmod -R u+w "$tmp" 2>/dev/null; rm -rf "$tmp"' EXIT
mkdir "$tmp/out"
err=$tmp/stderr

# Exit 77 (skipped) when the bundled clips are not in the tree.
need_data() {
  [ -f "$data/video/bbaf2n.mpg" ] || { echo "SKIP: $data not bundled"; exit 77; }
}

# Extra stderr patterns (extended regex, any case) that count as library
# noise for this script, e.g. pocketsphinx's 'INFO:' or ffmpeg's '['.
noise_extra=

# expect_fail CODE WHAT CMD...: CMD exits CODE, its stderr is one line that
# starts `evs: ` and holds no sanitizer report or library noise, and
# $tmp/out is still empty afterwards. The stderr stays in $err for
# expect_msg.
expect_fail() {
  local want=$1 what=$2 rc lines msg noise='sanitizer|runtime error'
  shift 2
  "$@" > "$tmp/stdout" 2> "$err"
  rc=$?
  [ -n "$noise_extra" ] && noise="$noise|$noise_extra"
  lines=$(wc -l < "$err")
  msg=$(cat "$err")
  if [ "$rc" -ne "$want" ]; then echo "FAIL: $what: exit $rc (want $want)"; fail=1; fi
  if [ "$lines" -ne 1 ] || [ "${msg#evs: }" = "$msg" ]; then
    echo "FAIL: $what: stderr is not one 'evs:' line:"; cat "$err"; fail=1
  fi
  if grep -qiE "$noise" "$err"; then
    echo "FAIL: $what: library noise or sanitizer report"; fail=1
  fi
  if [ -n "$(ls -A "$tmp/out")" ]; then
    echo "FAIL: $what: left output behind: $(ls -A "$tmp/out")"; fail=1
    rm -rf "$tmp/out" && mkdir "$tmp/out"
  fi
  echo "ok: $what: $msg"
}

# expect_msg WHAT TEXT...: the last expect_fail's stderr holds one of the
# TEXTs (fixed strings).
expect_msg() {
  local what=$1 t args=()
  shift
  for t in "$@"; do args+=(-e "$t"); done
  grep -qF "${args[@]}" "$err" || { echo "FAIL: $what: message lacks '$*':"; cat "$err"; fail=1; }
}
