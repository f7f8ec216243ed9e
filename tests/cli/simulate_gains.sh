#!/usr/bin/env bash
# Whole-program test of `tuner simulate JOB --gains gains.json` (the gain file is read by the
# runtime library's parser): the quick-start job plus a sensor-noise scenario is tuned with a
# tiny budget, then every tuning and held-out scenario is re-simulated from the exported
# gains.json. simulate meets the draws of the final scoring of the gain file's seed, so every
# metric must equal the run's result.json exactly, the noisy scenario's too; another --seed
# draws other noise. A bad gain file exits 2 naming the field.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
JOB="$tmp/noisy_quickstart.json"
python3 - "$SRC/jobs/examples/quickstart.json" "$JOB" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["scenarios"].append({"name": "noisy", "sensor_noise": {"joint_angle": 0.001, "joint_rate": 0.01}})
json.dump(j, open(sys.argv[2], "w"))
PY

"$TUNER" run "$JOB" --budget 12 --out "$tmp/runs" --json > "$tmp/run.json" 2> "$tmp/run.log"
folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/run.json")
sim() {  # sim OUT ARGS...: simulate, accepting exit 3 (the rollout stopped early: still data)
  local out=$1
  shift
  set +e
  "$TUNER" simulate "$JOB" --gains "$folder/gains.json" "$@" --json > "$out"
  local code=$?
  set -e
  test "$code" -eq 0 -o "$code" -eq 3
}
scenarios=$(python3 -c 'import json, sys; j = json.load(open(sys.argv[1]))
print(" ".join(s["name"] for s in j["scenarios"] + j.get("validation_scenarios", [])))' "$JOB")
for scenario in $scenarios; do
  sim "$tmp/$scenario.json" --scenario "$scenario"
done
sim "$tmp/noisy_seed999.json" --scenario noisy --seed 999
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
assert checked > 80, checked
assert json.load(open(f"{sys.argv[2]}/noisy.json"))["draws"] == {"final_scoring_seed": 1}
other = json.load(open(f"{sys.argv[2]}/noisy_seed999.json"))
assert other["draws"] == {"final_scoring_seed": 999}
noisy = json.load(open(f"{sys.argv[2]}/noisy.json"))["result"]["metrics"]
assert other["result"]["metrics"]["joint_rmse"] != noisy["joint_rmse"]  # other noise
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
