#!/usr/bin/env bash
# Load a sitstand report in headless Chromium and fail on a JavaScript error, on an
# animation without frames, or when the time cursor does not move every plot;
# optionally save screenshots.
#
#   scripts/check-report-in-browser.sh REPORT.html [shot.png]
#   scripts/check-report-in-browser.sh REPORT.html --3d-shots docs/report-3d
#
# The page reads `#t=…&yaw=…&pitch=…&zoom=…&solo=…` (a paused view at that time and
# camera, showing only that element) and writes each plot's cursor position into its
# canvas's `data-cursor-x`; this script loads it at two times and compares.
# `--3d-shots PREFIX` writes PREFIX-t<time>-yaw<angle>.png: the 3D view at two times
# and two camera angles. Needs Debian's chromium (apt-get install chromium). Not part
# of .ci/run: the report's content is tested in crates/sitstand-core/tests/report.rs;
# this checks that a real browser runs its script.
set -euo pipefail
report=$(realpath "$1")
shot=${2:-}
t1=${T1:-0.3}
t2=${T2:-1.2}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
chrome=(chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run
  --disable-background-networking --disable-component-update --disable-sync
  --user-data-dir="$profile")
dom() { "${chrome[@]}" --virtual-time-budget="${2:-3000}" --dump-dom "file://$report$1" 2>/dev/null || true; }
body=$(dom "" | grep -o '<body[^>]*>' || true)
echo "$body"
if [[ -z "$body" ]]; then
  echo "error: the page did not load" >&2
  exit 1
fi
if [[ "$body" == *data-js-error* ]]; then
  echo "error: JavaScript error in the report" >&2
  exit 1
fi
if [[ "$body" != *data-frames-drawn=* ]]; then
  echo "error: the animation drew no frame" >&2
  exit 1
fi
attr() { local v; v=$(sed -n "s/.* $1=\"\([0-9]*\)\".*/\1/p" <<<"$body"); echo "${v:-0}"; }
frames=$(attr data-frames)
frames3d=$(attr data-frames3d)
if ((frames + frames3d == 0)); then
  echo "error: the animation has no frames (planar $frames, 3D $frames3d)" >&2
  exit 1
fi
echo "animation frames: planar $frames, 3D $frames3d"
# the cursor of every plot at two times: `id cursor-x` per plot
cursors() {
  dom "#t=$1" 1500 | grep -o '<canvas class="plot"[^>]*>' |
    sed -E 's/.*data-id="([^"]*)".*data-cursor-x="([^"]*)".*/\1 \2/'
}
a=$(cursors "$t1")
b=$(cursors "$t2")
n=$(grep -c . <<<"$a" || true)
if ((n == 0)); then
  echo "error: no interactive plot" >&2
  exit 1
fi
paste -d' ' <(echo "$a") <(echo "$b") | while read -r id x1 id2 x2; do
  if [[ -z "$x1" || -z "$x2" || "$id" != "$id2" || "$x1" == "$x2" ]]; then
    echo "error: plot $id: the cursor did not move between t = $t1 s ($x1) and t = $t2 s ($x2)" >&2
    exit 1
  fi
  echo "plot $id: cursor at x = $x1 px (t = $t1 s), $x2 px (t = $t2 s)"
done
echo "the time cursor moves in all $n plots"
window=(--window-size=1300,1500)
if [[ "$shot" == --3d-shots ]]; then
  prefix=$(realpath -m "$3")
  if ((frames3d == 0)); then
    echo "error: no 3D view in this report" >&2
    exit 1
  fi
  for t in $t1 $t2; do
    for yaw in -35 60; do
      out="$prefix-t$t-yaw$yaw.png"
      "${chrome[@]}" --virtual-time-budget=1500 --window-size=800,720 --screenshot="$out" \
        "file://$report#t=$t&yaw=$yaw&pitch=15&solo=view3d" 2>/dev/null
      echo "screenshot: $out"
    done
  done
elif [[ -n "$shot" ]]; then
  "${chrome[@]}" --virtual-time-budget=1500 "${window[@]}" --screenshot="$(realpath -m "$shot")" "file://$report" 2>/dev/null
  echo "screenshot: $shot"
fi
echo "ok: the report runs in Chromium without error"
