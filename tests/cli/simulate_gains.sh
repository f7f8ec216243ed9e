#!/usr/bin/env bash
# Whole-program test of `tuner simulate JOB --gains gains.json` (the gain file is read by the
# runtime library's parser): the quick-start job is tuned with a tiny budget, then every tuning
# and held-out scenario is re-simulated from the exported gains.json; the quick-start scenarios
# have no random draws, so every metric must equal the run's result.json exactly. A bad gain
# file exits 2 naming the field.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
JOB="$SRC/jobs/examples/quickstart.json"

"$TUNER" run "$JOB" --budget 12 --out "$tmp/runs" --json > "$tmp/run.json" 2> "$tmp/run.log"
folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/run.json")
for scenario in nominal payload wind; do
  set +e
  "$TUNER" simulate "$JOB" --gains "$folder/gains.json" --scenario "$scenario" --json > "$tmp/$scenario.json"
  code=$?
  set -e
  test "$code" -eq 0 -o "$code" -eq 3  # 3 = the rollout stopped early (still data)
done
python3 - "$folder/result.json" "$tmp" <<'PY'
import json, math, sys
record = json.load(open(sys.argv[1]))
run = record["runs"][0]
checked = 0
for s in run["tuning"] + run["validation"]:
    sim = json.load(open(f"{sys.argv[2]}/{s['scenario']}.json"))["result"]
    got = sim["metrics"]
    for name, want in s["metrics"].items():
        value = got[name]
        if want is None:
            assert value is None or not math.isfinite(value), (s["scenario"], name, value)
        else:
            assert value == want, (s["scenario"], name, value, want)
        checked += 1
assert checked > 60, checked
PY

# Bad gain files: exit 2, "FILE: POINTER: rule".
python3 - "$folder/gains.json" "$tmp" <<'PY'
import json, sys
g = json.load(open(sys.argv[1]))
bad = dict(g); bad["parameters"] = g["parameters"][1:]
json.dump(bad, open(f"{sys.argv[2]}/missing.json", "w"))
bad = dict(g); bad["controller_type"] = "pid"
json.dump(bad, open(f"{sys.argv[2]}/type.json", "w"))
PY
for case in missing type; do
  set +e
  "$TUNER" simulate "$JOB" --gains "$tmp/$case.json" 2> "$tmp/$case.err" > /dev/null
  code=$?
  set -e
  test "$code" -eq 2 || { echo "$case: exit $code"; cat "$tmp/$case.err"; exit 1; }
done
grep -q "missing.json: /parameters: missing parameter \"alpha\"" "$tmp/missing.err"
grep -q "type.json: /controller_type: the gains are for \"pid\"" "$tmp/type.err"
echo "1 passed, 0 failed"
