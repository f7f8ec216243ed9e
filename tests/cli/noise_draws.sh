#!/usr/bin/env bash
# Whole-program test of a scenario's `draws` (docs/jobs.md): a noisy scenario with draws 3 is
# run as three scenarios NAME, NAME#2, NAME#3 with independent noise, each of weight 1/3:
#  - the first draw, and every other scenario (the one after it too), have exactly the metrics
#    and costs they have in the same job without draws; the three draws differ;
#  - the run's tuning cost is the weighted mean (the noisy scenario counts once) and
#    `tuner evaluate` of the run's best gains gives it exactly;
#  - draws on a scenario without random content, and draws outside [1, 64], are refused with
#    the field's pointer (exit 2).
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 - "$SRC/jobs/examples/quickstart.json" "$tmp" <<'PY'
import copy, json, sys
job = json.load(open(sys.argv[1]))
job.pop("validation_scenarios", None)
job["simulation"]["duration"] = 1.0
noisy = {"name": "noisy", "sensor_noise": {"joint_angle": 1e-3, "wheel_angle": 1e-3}}
out = sys.argv[2]
def write(name, scenarios):
    j = copy.deepcopy(job)
    j["scenarios"] = scenarios
    json.dump(j, open(f"{out}/{name}.json", "w"))
after = {"name": "after", "sensor_noise": {"joint_angle": 2e-3}}
write("draws", [{"name": "nominal"}, dict(noisy, draws=3), after])
write("single", [{"name": "nominal"}, noisy, after])
write("bad_quiet", [{"name": "nominal", "draws": 2}])
write("bad_zero", [{"name": "nominal"}, dict(noisy, draws=0)])
write("bad_many", [{"name": "nominal"}, dict(noisy, draws=65)])
write("bad_frac", [{"name": "nominal"}, dict(noisy, draws=1.5)])
PY
for bad in quiet:/scenarios/0/draws zero:/scenarios/1/draws many:/scenarios/1/draws frac:/scenarios/1/draws; do
  name=${bad%%:*}
  pointer=${bad#*:}
  set +e
  "$TUNER" validate "$tmp/bad_$name.json" > /dev/null 2> "$tmp/bad.err"
  rc=$?
  set -e
  [ "$rc" -eq 2 ] || { echo "bad_$name: exit $rc, expected 2"; cat "$tmp/bad.err"; exit 1; }
  grep -q -- "$pointer" "$tmp/bad.err" || { echo "bad_$name: no $pointer"; cat "$tmp/bad.err"; exit 1; }
done
grep -q "no sensor noise" <("$TUNER" validate "$tmp/bad_quiet.json" 2>&1 || true)
echo "noise_draws: 4 bad draws refused with the field's pointer"
"$TUNER" run "$tmp/draws.json" --budget 12 --seed 3 --out "$tmp/runs" --json > "$tmp/run.json" 2> /dev/null
folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/run.json")
python3 -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))["runs"][0]["best_tuned"]))' \
  "$folder/result.json" > "$tmp/best.jsonl"
"$TUNER" evaluate "$tmp/draws.json" --seed 3 < "$tmp/best.jsonl" > "$tmp/draws.out" 2> /dev/null
"$TUNER" evaluate "$tmp/single.json" --seed 3 < "$tmp/best.jsonl" > "$tmp/single.out" 2> /dev/null
python3 - "$folder/result.json" "$tmp/draws.out" "$tmp/single.out" <<'PY'
import json, sys
run = json.load(open(sys.argv[1]))["runs"][0]
draws = json.loads(open(sys.argv[2]).readline())
single = json.loads(open(sys.argv[3]).readline())
names = [s["scenario"] for s in run["tuning"]]
assert names == ["nominal", "noisy", "noisy#2", "noisy#3", "after"], names
d = {s["scenario"]: s for s in draws["scenarios"]}
assert list(d) == names
for s in single["scenarios"]:  # nominal, the first draw and the scenario after: unchanged
    assert d[s["scenario"]]["metrics"] == s["metrics"] and d[s["scenario"]]["cost"] == s["cost"], s["scenario"]
noisy = [d[n]["metrics"]["joint_rmse"] for n in ("noisy", "noisy#2", "noisy#3")]
assert len(set(noisy)) == 3, noisy  # independent draws
c = [d[n]["cost"] for n in names]
weighted = (c[0] + (c[1] + c[2] + c[3]) / 3 + c[4]) / 3
assert abs(draws["cost"] - weighted) <= 1e-14 * weighted, (draws["cost"], weighted)
assert draws["cost"] == run["tuning_cost"], (draws["cost"], run["tuning_cost"])
print(f"noise_draws: the first draw and the other scenarios are unchanged, 3 draws differ; cost "
      f"{weighted:.6g} is the weighted mean (the plain mean over 5 would be {sum(c) / 5:.6g})")
PY
