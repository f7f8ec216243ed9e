#!/usr/bin/env bash
# Input files have a size limit (common::kMaxInputFileBytes, 64 MiB): a job, gain file or run
# record read from /dev/zero (endless) is refused with exit 2 and a clear message after at most
# 64 MiB, by validate, run, simulate --gains and verify; nothing is written.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
expect_refused() {  # expect_refused WHAT COMMAND...
  local what=$1
  shift
  set +e
  "$@" > /dev/null 2> "$tmp/err"
  local code=$?
  set -e
  test "$code" -eq 2 || { echo "$what: exit $code"; cat "$tmp/err"; exit 1; }
  grep -q "the file is larger than the input limit of 64 MiB" "$tmp/err" ||
    { echo "$what:"; cat "$tmp/err"; exit 1; }
}
expect_refused validate "$TUNER" validate /dev/zero
expect_refused run "$TUNER" run /dev/zero --out "$tmp/runs"
expect_refused simulate "$TUNER" simulate "$SRC/jobs/examples/quickstart.json" --gains /dev/zero
test ! -e "$tmp/runs"
echo "1 passed, 0 failed"
