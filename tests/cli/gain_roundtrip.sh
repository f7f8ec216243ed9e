#!/usr/bin/env bash
# Round trip of the gain files, for every shipped example and every closed-loop controller type
# (the quick-start job with that controller, 1 s): a run with a tiny budget, every export
# format, then
#   1. `tuner verify RUN`: the JSON loaded by the runtime library (RuntimeController) and every
#      tuning and held-out scenario re-simulated under the final scoring's draws; every metric
#      must equal result.json exactly (change 0, nothing flagged, exit 0);
#   2. gain_formats_check.py: the YAML (read with a YAML parser), the C header in double and
#      float (compiled as C and C++ with -Wall -Wextra -Werror, values printed) and the CSV
#      hold exactly the values of the JSON.
# Then on the quick start: a job whose plant differs is refused by simulate --gains naming the
# field (exit 2) and accepted with --allow-other-plant; verify --precision float32, --delay 1
# and --jitter report changes (and flag the large ones, exit 4).
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

jobs=()
for example in quickstart robustness sensor-noise optimizer-comparison; do
  # The examples as shipped, at a tiny budget and one seed, each optimizer once.
  python3 - "$SRC/jobs/examples/$example.json" "$tmp/$example.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["seeds"] = j["seeds"][:1]
json.dump(j, open(sys.argv[2], "w"))
PY
  jobs+=("$example")
done
for type in fosmc smc pid ct_pd fuzzy_pid ndobc mpc_smc aukf_nmpc; do
  python3 - "$SRC/jobs/examples/quickstart.json" "$tmp/type-$type.json" "$type" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["name"] = "type-" + sys.argv[3]
j["controller"] = {"type": sys.argv[3]}
j["simulation"]["duration"] = 1.0
json.dump(j, open(sys.argv[2], "w"))
PY
  jobs+=("type-$type")
done

for name in "${jobs[@]}"; do
  budget=6
  test "$name" = optimizer-comparison && budget=40  # SSA starts with a population of 30
  "$TUNER" run "$tmp/$name.json" --budget "$budget" --out "$tmp/runs" --json > "$tmp/$name.out" 2> "$tmp/$name.log" ||
    { echo "$name: run failed"; cat "$tmp/$name.log"; exit 1; }
  folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/$name.out")
  dir="$tmp/formats-$name"
  mkdir -p "$dir"
  prefix=$(echo "$name" | tr -c 'A-Za-z0-9\n' '_')
  "$TUNER" export "$folder" --format json > "$dir/gains.json"
  "$TUNER" export "$folder" --format ros2 > "$dir/gains.yaml"
  "$TUNER" export "$folder" --format header --prefix "$prefix" > "$dir/gains.h"
  "$TUNER" export "$folder" --format header --prefix "${prefix}_f" --float > "$dir/gains_float.h"
  "$TUNER" export "$folder" --format csv > "$dir/gains.csv"
  cmp "$dir/gains.json" "$folder/gains.json"  # the run's own file is the export's
  "$TUNER" verify "$folder" --json > "$dir/verify.json" ||
    { echo "$name: verify exit $?"; cat "$dir/verify.json"; exit 1; }
  python3 - "$dir/verify.json" "$folder/result.json" "$name" <<'PY'
import json, sys
v = json.load(open(sys.argv[1]))
record = json.load(open(sys.argv[2]))
assert v["flagged"] == 0, v["flagged"]
scenarios = len(record["job_resolved"]["scenarios"]) + len(record["job_resolved"]["validation_scenarios"])
assert len(v["scenarios"]) == scenarios, (len(v["scenarios"]), scenarios)
n = 0
for s in v["scenarios"]:
    assert s["completed"] == s["run_completed"], s["scenario"]
    for m in s["metrics"]:
        assert m["run"] == m["verify"], (sys.argv[3], s["scenario"], m)  # bit-identical
        n += 1
assert n == v["compared"] and n > 20 * scenarios, n
print(f"{sys.argv[3]}: {len(v['scenarios'])} scenarios, {n} metrics equal", end="; ")
PY
  python3 "$SRC/tests/cli/gain_formats_check.py" "$dir" "$prefix"
done

# A plant other than the one the gains were tuned on.
qs=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/quickstart.out")
python3 - "$tmp/quickstart.json" "$tmp/heavier.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["plant"] = {"preset": "default", "base": {"chassis_mass": 18.0}}
json.dump(j, open(sys.argv[2], "w"))
PY
set +e
"$TUNER" simulate "$tmp/heavier.json" --gains "$qs/gains.json" > /dev/null 2> "$tmp/plant.err"
code=$?
set -e
test "$code" -eq 2 || { echo "other plant: exit $code"; cat "$tmp/plant.err"; exit 1; }
grep -q "gains.json: /plant: the gains were tuned on plant [0-9a-f]\{16\}, the nominal model given is [0-9a-f]\{16\}: first difference at /plant/base/chassis_mass (16.0 in the file, 18.0 given)" "$tmp/plant.err" ||
  { cat "$tmp/plant.err"; exit 1; }
set +e
"$TUNER" simulate "$tmp/heavier.json" --gains "$qs/gains.json" --allow-other-plant > /dev/null 2>&1
code=$?
set -e
test "$code" -eq 0 -o "$code" -eq 3

# Deployment drift: each condition changes the metrics; verify says which and by how much.
for condition in "--precision float32" "--delay 1" "--jitter 0.0002"; do
  set +e
  # shellcheck disable=SC2086
  "$TUNER" verify "$qs" $condition --json > "$tmp/drift.json"
  code=$?
  set -e
  test "$code" -eq 0 -o "$code" -eq 4 || { echo "verify $condition: exit $code"; exit 1; }
  python3 - "$tmp/drift.json" "$code" "$condition" <<'PY'
import json, sys
v = json.load(open(sys.argv[1]))
changed = [m for s in v["scenarios"] for m in s["metrics"] if m["change"] not in (0, None)]
assert changed, "nothing changed under " + sys.argv[3]
flagged = [m for s in v["scenarios"] for m in s["metrics"] if m["flagged"]]
for m in flagged:
    assert abs(m["change"]) > v["conditions"]["tolerance"] * abs(m["run"]), m
assert (int(sys.argv[2]) == 4) == (v["flagged"] > 0), (sys.argv[2], v["flagged"])
print(f"verify {sys.argv[3]}: {len(changed)} metrics changed, {v['flagged']} flagged")
PY
done
set +e
"$TUNER" verify "$qs" --jitter 0.5 > /dev/null 2> "$tmp/jitter.err"
code=$?
set -e
test "$code" -eq 2 && grep -q "must be below the control period" "$tmp/jitter.err"
echo "1 passed, 0 failed"
