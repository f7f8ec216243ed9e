#!/usr/bin/env bash
# One parse path: for every job of the bad-job catalogues (tests/jobs/bad: what the job layer
# refuses; tests/jobs/bad_run: what only the engine can check, such as an unreachable arm
# reference, optimizer options against the budget, the resource caps, and JSON that overflows),
# `tuner validate` and `tuner run` both exit 2 with exactly the same lines, and `run` creates
# no run folder. tests/jobs/bad_run/expected.json names each file's pointer and message, and
# `tuner validate` answers each in under 2 s. Every shipped job validates.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
n=0
for f in "$SRC"/tests/jobs/bad/*.json "$SRC"/tests/jobs/bad_run/*.json; do
  [ "$(basename "$f")" = expected.json ] && continue
  set +e
  start=$(date +%s.%N)
  "$TUNER" validate "$f" > /dev/null 2> "$tmp/validate.err"
  vcode=$?
  end=$(date +%s.%N)
  "$TUNER" run "$f" --out "$tmp/runs" > /dev/null 2> "$tmp/run.err"
  rcode=$?
  set -e
  test "$vcode" -eq 2 || { echo "$f: validate exit $vcode"; cat "$tmp/validate.err"; exit 1; }
  test "$rcode" -eq 2 || { echo "$f: run exit $rcode"; cat "$tmp/run.err"; exit 1; }
  cmp -s "$tmp/validate.err" "$tmp/run.err" ||
    { echo "$f: validate and run disagree"; diff "$tmp/validate.err" "$tmp/run.err"; exit 1; }
  test ! -e "$tmp/runs" || { echo "$f: run wrote $tmp/runs"; exit 1; }
  python3 -c 'import sys; assert float(sys.argv[2]) - float(sys.argv[1]) < 2.0, sys.argv[3]' "$start" "$end" "$f"
  n=$((n + 1))
done
python3 - "$SRC/tests/jobs/bad_run" "$TUNER" <<'PY'
import json, os, subprocess, sys
folder, tuner = sys.argv[1], sys.argv[2]
expected = json.load(open(os.path.join(folder, "expected.json")))
files = sorted(f for f in os.listdir(folder) if f.endswith(".json") and f != "expected.json")
assert sorted(expected) == files, (sorted(expected), files)
for name, want in expected.items():
    path = os.path.join(folder, name)
    err = subprocess.run([tuner, "validate", path], capture_output=True, text=True).stderr
    pointer = want["pointer"] or "(document)"
    lines = [l[len(path) + 2:] for l in err.splitlines()]
    assert any(l.startswith(pointer + ": ") and want["contains"] in l for l in lines), (name, err)
PY
for f in "$SRC"/jobs/examples/*.json "$SRC"/jobs/bench/*.json; do
  "$TUNER" validate "$f" || { echo "$f: a shipped job does not validate"; exit 1; }
done
echo "$n bad jobs: validate and run agree; 1 passed, 0 failed"
