#!/usr/bin/env bash
# Whole-program test of the delay margin (docs/metrics.md, delay_margin) through a job file:
#  - a scenario that restates the job's drives is moved one period late, one whose drives differ
#    (a margin case of the job's own) keeps them. Without normalisation and without noise, the
#    job's nominal scenario moved one period late is the same rollout as a scenario whose drives
#    are one period late by construction: equal costs, exactly;
#  - a job whose every tuning scenario has drives of its own has no margin to measure (null);
#  - a fixed log-scaled gain outside its default box (k_y 0.05, box [0.1, 1000]) runs, and the run
#    folder's job.resolved.json states it in a way the validator accepts.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 - "$SRC/jobs/examples/quickstart.json" "$tmp" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j.pop("validation_scenarios", None)
j["simulation"]["duration"] = 1.0
j["objective"]["normalise"] = "none"
j["controller"]["parameters"] = {"k_y": 0.05}
late = {"wheels": {"delay": 2}, "joints": {"delay": 2}}
j["scenarios"] = [
    {"name": "nominal"},
    {"name": "restated", "actuation": {"wheels": {"delay": 1}, "joints": {"delay": 1}}},
    {"name": "late", "actuation": late},
]
json.dump(j, open(f"{sys.argv[2]}/mixed.json", "w"))
j["scenarios"] = [{"name": "late", "actuation": late}]
json.dump(j, open(f"{sys.argv[2]}/own_only.json", "w"))
PY
for job in mixed own_only; do
  "$TUNER" run "$tmp/$job.json" --budget 4 --out "$tmp/runs_$job" --json > "$tmp/$job.out" 2> "$tmp/$job.log"
done
python3 - "$tmp" <<'PY'
import json, sys
tmp = sys.argv[1]
def diagnostics(job):
    folder = json.load(open(f"{tmp}/{job}.out"))["run_folder"]
    return folder, json.load(open(f"{folder}/result.json"))["runs"][0]["diagnostics"]
folder, d = diagnostics("mixed")
by = {s["scenario"]: s for s in d["scenarios"]}
assert by["late"]["late_drives_cost"] is None, by["late"]  # its own drives: not moved
assert by["nominal"]["late_drives_cost"] == by["late"]["cost"], (by["nominal"], by["late"])
assert by["restated"]["late_drives_cost"] == by["late"]["cost"], by["restated"]
late = d["late_drives_cost"]
assert late is not None and d["delay_margin_ratio"] == late / d["tuning_cost"], d
print("mixed:", d["tuning_cost"], late)
_, own = diagnostics("own_only")
assert own["late_drives_cost"] is None and own["delay_margin_ratio"] is None, own
assert not any(f["code"] == "delay_margin" for f in own["flags"])
open(f"{tmp}/folder", "w").write(folder)
PY
# The resolved job is a valid job file: the fixed k_y outside the default box, and the job's own
# outputs.dir, not the absolute --out folder.
"$TUNER" validate "$(cat "$tmp/folder")/job.resolved.json"
echo "delay margin: ok"
