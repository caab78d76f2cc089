#!/usr/bin/env bash
# Load a sitstand report in headless Chromium, let the animation run, and fail on a
# JavaScript error or if no frame was drawn; optionally save a screenshot.
#
#   scripts/check-report-in-browser.sh results/ddp_maximal_assist_a/report.html [shot.png]
#
# Needs Debian's chromium (apt-get install chromium). Not part of .ci/run: the
# report's content is tested in crates/sitstand-core/tests/report.rs; this checks
# that a real browser runs its script.
set -euo pipefail
report=$(realpath "$1")
shot=${2:-}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
chrome=(chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run
  --disable-background-networking --disable-component-update --disable-sync
  --user-data-dir="$profile")
body=$("${chrome[@]}" --virtual-time-budget=3000 --dump-dom "file://$report" 2>/dev/null | grep -o '<body[^>]*>' || true)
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
if [[ -n "$shot" ]]; then
  "${chrome[@]}" --virtual-time-budget=1500 --window-size=1300,1500 --screenshot="$(realpath -m "$shot")" "file://$report" 2>/dev/null
  echo "screenshot: $shot"
fi
echo "ok: the report runs in Chromium without error"
