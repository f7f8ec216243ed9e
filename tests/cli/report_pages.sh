#!/usr/bin/env bash
# The three HTML pages the tuner writes (a run's report.html, `tuner compare --html`, an
# experiment's report.html) render in headless Chromium: the DOM after rendering has the key
# elements and Chromium logs no console error nor failed load (the pages reference nothing
# outside themselves; this machine has no network, so a reference would fail and show here).
# Skipped (77) where Chromium is not installed.
set -euo pipefail
TUNER=$1
SRC=$2
CHROMIUM=$(command -v chromium || command -v chromium-browser || true)
[ -n "$CHROMIUM" ] || { echo "chromium not installed: skipped"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

step() {  # step LOG COMMAND...: run it, print its log if it fails
  local log=$1
  shift
  "$@" > "$log" 2>&1 || { echo "failed: $*"; cat "$log"; exit 1; }
}
step "$tmp/q.log" "$TUNER" run "$SRC/jobs/examples/quickstart.json" --budget 60 --out "$tmp/runs"
step "$tmp/o.log" "$TUNER" run "$SRC/jobs/examples/optimizer-comparison.json" --budget 60 --seed 1 \
  --out "$tmp/runs"
step "$tmp/c.log" "$TUNER" compare "$tmp/runs/optimizer-comparison" --html "$tmp/compare.html"
step "$tmp/e.log" "$TUNER" experiment "$SRC/jobs/paper/ablation.json" --budget-scale 0.005 \
  --seeds 1 --out "$tmp/exp"

render() {  # render PAGE: the DOM after loading, console messages in $tmp/console.log
  timeout 90 "$CHROMIUM" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --user-data-dir="$tmp/profile" --enable-logging=stderr --v=0 \
    --dump-dom "file://$1" 2> "$tmp/console.log"
}
check() {  # check PAGE ELEMENT...: every element marker is in the rendered DOM
  local page=$1
  shift
  render "$page" > "$tmp/dom.html"
  for marker in "$@"; do
    grep -qF -- "$marker" "$tmp/dom.html" || { echo "$page: '$marker' missing after rendering"; exit 1; }
  done
  if grep -E "CONSOLE|Uncaught|net::ERR" "$tmp/console.log"; then
    echo "$page: console errors"; exit 1
  fi
  grep -q "<svg" "$tmp/dom.html"
  echo "$page: rendered with $# key elements"
}
report=$(ls -d "$tmp"/runs/quickstart/[0-9]*/)report.html
check "$report" 'id="summary"' 'id="verdict"' 'class="verdict' 'id="gains"' 'id="convergence"' \
  'id="tracking"' 'id="errors"' 'id="torques"' 'id="metrics"' 'id="provenance"' 'Wheel torques' \
  'Joint errors'
check "$tmp/compare.html" 'id="anytime"' 'id="statistics"' 'id="tests"' 'Final cost per optimizer (box' \
  'p (Holm, all pairs)'
check "$tmp/exp/report.html" '<h1>' 'Plots' '<figure>'
