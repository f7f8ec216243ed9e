#!/usr/bin/env bash
# Whole-program tests of `tuner run`: every example job runs with a reduced budget and writes
# its run folder, whose job.resolved.json validates; the same job and seed give identical
# results whatever the thread count; a run stopped by Ctrl-C resumes and finishes identical to
# an uninterrupted one; a bad job exits 2 and writes nothing.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
best_values() { python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print(json.dumps([x["best_values"] for x in r["runs"]]), json.dumps([x["tuning_cost"] for x in r["runs"]]))' "$1"; }

# 1. Examples with a reduced budget.
for job in quickstart sensor-noise robustness optimizer-comparison; do
  extra=(--budget 6)
  # SSA needs a budget above its population (50 in this job).
  [ "$job" = optimizer-comparison ] && extra=(--seed 2 --budget 60)
  "$TUNER" run "$SRC/jobs/examples/$job.json" --out "$tmp/runs" --json "${extra[@]}" > "$tmp/$job.json" 2> "$tmp/$job.log"
  folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/$job.json")
  for f in job.json job.resolved.json result.json history.csv gains.json checkpoint.json; do
    test -s "$folder/$f" || { echo "missing $f for $job"; exit 1; }
  done
  head -n 1 "$folder/history.csv" | grep -qx 'optimizer,seed,evaluations,best_cost'
  # The resolved job is a job file that runs again (--out, absolute here, is not recorded).
  "$TUNER" validate "$folder/job.resolved.json" > /dev/null
done

# Export and compare read the run folder back.
folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/quickstart.json")
test -s "$folder/report.html"
grep -q "<svg" "$folder/report.html"
# (Exports go to a file first: grep -q stops reading at the first match.)
"$TUNER" export "$folder" --format ros2 > "$tmp/gains.yaml"
grep -q "ros__parameters:" "$tmp/gains.yaml"
# A job name with '-' exports a sanitised node name (as gains.yaml has it), or the one given.
cmp_folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/optimizer-comparison.json")
"$TUNER" export "$cmp_folder" --format ros2 > "$tmp/cmp.yaml"
grep -qx 'optimizer_comparison:' "$tmp/cmp.yaml"
"$TUNER" export "$cmp_folder" --format ros2 --node-name '/**' > "$tmp/any.yaml"
grep -qx '/\*\*:' "$tmp/any.yaml"
# The quick start's gains load in the runtime library (tuner simulate --gains reads them with it).
"$TUNER" simulate "$SRC/jobs/examples/quickstart.json" --gains "$folder/gains.json" > /dev/null
"$TUNER" export "$folder" --format header > "$tmp/gains.h"
grep -q "static const double" "$tmp/gains.h"
"$TUNER" export "$folder" --format json | python3 -c 'import json,sys; g=json.load(sys.stdin); assert g["controller_type"] == "fosmc", g.keys()'
"$TUNER" compare "$(dirname "$folder")" --json | python3 -c 'import json,sys; json.load(sys.stdin)'
# runs/<job>/latest links to the newest run folder; compare counts that run once.
test -L "$tmp/runs/quickstart/latest"
test "$(readlink "$tmp/runs/quickstart/latest")" = "$(basename "$folder")"
"$TUNER" compare "$tmp/runs/quickstart" "$folder" --json |
  python3 -c 'import json,sys; c=json.load(sys.stdin); n=sum(g["runs"] for g in c["optimizers"]); assert n == 1, c'
# The trace CSV names its units.
"$TUNER" simulate "$SRC/jobs/examples/quickstart.json" --gains "$folder/gains.json" --trace "$tmp/trace.csv" > /dev/null
head -n 1 "$tmp/trace.csv" | grep -q '^time_s,x_m,y_m,phi_rad,.*,cmd_tau_R_Nm,.*,tau_3_Nm,lateral_error_m,ee_error_m,traction_R,traction_L$'
# tuner validate names an experiment file and points to tuner experiment.
set +e
"$TUNER" validate "$SRC/jobs/paper/ablation.json" 2> "$tmp/exp.err"
code=$?
set -e
test "$code" -eq 2 && grep -q 'run it with `tuner experiment FILE`' "$tmp/exp.err"
test "$(wc -l < "$tmp/exp.err")" -eq 1

# 2. Thread count does not change a number.
"$TUNER" run "$SRC/jobs/examples/quickstart.json" --budget 60 --threads 1 --out "$tmp/t1" --json > "$tmp/t1.json" 2>/dev/null
"$TUNER" run "$SRC/jobs/examples/quickstart.json" --budget 60 --threads 2 --out "$tmp/t2" --json > "$tmp/t2.json" 2>/dev/null
r1=$(best_values "$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/t1.json")/result.json")
r2=$(best_values "$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/t2.json")/result.json")
test "$r1" = "$r2" || { echo "thread count changed the result"; echo "$r1"; echo "$r2"; exit 1; }

# 3. Ctrl-C after the first checkpoint, then resume: identical to an uninterrupted run.
"$TUNER" run "$SRC/jobs/examples/quickstart.json" --budget 150 --out "$tmp/full" --json > "$tmp/full.json" 2>/dev/null
r1=$(best_values "$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/full.json")/result.json")
"$TUNER" run "$SRC/jobs/examples/quickstart.json" --budget 150 --threads 2 --out "$tmp/int" > "$tmp/int.out" 2> "$tmp/int.log" &
pid=$!
for _ in $(seq 1 200); do
  ls "$tmp"/int/quickstart/[0-9]*/checkpoint.json >/dev/null 2>&1 && break
  sleep 0.05
done
kill -INT "$pid"
set +e
wait "$pid"
code=$?
set -e
folder=$(ls -d "$tmp"/int/quickstart/[0-9]*/)
if [ "$code" -eq 130 ]; then
  test ! -e "$folder/result.json"
  # The printed command works as printed: the folder alone (the checkpoint recorded the
  # --budget override and holds only the live state: no finished run in it).
  printed=$(grep -o -- 'tuner run --resume .*' "$tmp/int.log" | head -n 1)
  test "$printed" = "tuner run --resume ${folder%/}" || { echo "resume command: $printed"; exit 1; }
  python3 -c 'import json,sys; c=json.load(open(sys.argv[1])); assert c["overrides"] == {"budget": 150} and "completed" not in c, c.keys()' "$folder/checkpoint.json"
  "$TUNER" ${printed#tuner } --threads 1 2>/dev/null >/dev/null
  echo "interrupted and resumed"
else
  test "$code" -eq 0  # finished before the signal arrived: nothing to resume
fi
r3=$(best_values "$folder/result.json")
test "$r1" = "$r3" || { echo "resumed run differs"; echo "$r1"; echo "$r3"; exit 1; }

# 3b. A run killed before its first checkpoint (job files only, a stale temporary file of an
# interrupted write): --resume starts it over in that folder and removes the stale file; a
# folder that is not a run folder is refused.
early="$tmp/early/quickstart/x"
mkdir -p "$early"
cp "$folder/job.json" "$early/job.json"
touch "$early/.checkpoint.json.tmp-999-1"
"$TUNER" run "$SRC/jobs/examples/quickstart.json" --budget 30 --resume "$early" > /dev/null 2>&1
test -e "$early/result.json" && test -e "$early/checkpoint.json"
test ! -e "$early/.checkpoint.json.tmp-999-1"
mkdir -p "$tmp/not-a-run"
if "$TUNER" run "$SRC/jobs/examples/quickstart.json" --resume "$tmp/not-a-run" > /dev/null 2>&1; then
  echo "resumed a folder that is not a run folder"; exit 1
fi
# A checkpoint naming finished runs that are not there: a clear error, exit 1; the folder alone
# (no job file given) resumes the finished run again, identically.
cp -r "$early" "$tmp/damaged"
python3 -c 'import json,sys; p=sys.argv[1]; c=json.load(open(p)); c["completed_runs"]=3; json.dump(c, open(p,"w"))' "$tmp/damaged/checkpoint.json"
set +e
"$TUNER" run --resume "$tmp/damaged" > /dev/null 2> "$tmp/damaged.log"
code=$?
set -e
test "$code" -eq 1 && grep -q "cannot resume: .*checkpoint.json or its completed/ runs are damaged" "$tmp/damaged.log" ||
  { echo "damaged checkpoint: exit $code"; cat "$tmp/damaged.log"; exit 1; }
before=$(best_values "$early/result.json")
"$TUNER" run --resume "$early" > /dev/null 2>&1
test "$(best_values "$early/result.json")" = "$before"

# 4. Bad job: exit 2, nothing written.
echo '{"name": "../escape", "optimizers": [{"type": "pso", "populaton": 3}]}' > "$tmp/bad.json"
set +e
"$TUNER" run "$tmp/bad.json" --out "$tmp/bad_runs" 2> "$tmp/bad.log"
code=$?
set -e
test "$code" -eq 2
grep -q "bad.json: /name" "$tmp/bad.log"
grep -q "bad.json: /optimizers/0/populaton" "$tmp/bad.log"
test ! -e "$tmp/bad_runs"
echo "5 passed, 0 failed"
