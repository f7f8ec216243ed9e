#!/usr/bin/env bash
# Whole-program tests of `mpirun -np N tuner run` (docs/mpi.md). Skipped (exit 77) when the
# tuner was built without MPI or mpirun is missing.
#  1. The same job and seed give identical results, pruning and work counters included, with
#     1 process (no mpirun), 2, 3 and 4 ranks (oversubscribed), also with the RBF fitted for
#     every evaluation (pairs handed out a whole candidate at a time).
#  2. A worker rank killed mid-run: the job exits non-zero with a message naming the resume
#     command; resuming (again on 2 ranks) finishes identical to the uninterrupted run.
# "Identical" (same_results below): result.json compared as parsed JSON, exactly (numbers are
# written in shortest round-trip form, so equal text = equal bits), after removing only
#   provenance.{host, threads, processes, started_utc, finished_utc, command},
#   job_resolved.threads (--threads, which the runs vary),
#   runs[*].summary.{wall_time_s, threads_requested, threads_used};
# history.csv byte for byte; gains.json exactly, without provenance.{run_folder,
# finished_utc, host, command}.
set -euo pipefail
TUNER=$1
SRC=$2
if ! "$TUNER" --version | grep -q "with MPI"; then
  echo "SKIP: $TUNER was built without MPI (-DTUNER_WITH_MPI=ON)"
  exit 77
fi
if ! command -v mpirun >/dev/null; then
  echo "SKIP: mpirun not found (Debian: openmpi-bin)"
  exit 77
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# No core binding (ranks x threads may exceed the cores here); Open MPI's shared-memory
# transport without the single-copy mechanism (CMA needs ptrace rights containers often lack).
MPIRUN=(mpirun --oversubscribe --bind-to none --mca btl_vader_single_copy_mechanism none)
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
JOB=$SRC/tests/cli/mpi_job.json
folder_of() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$1"; }

same_results() {  # same_results FOLDER_A FOLDER_B
  python3 - "$1" "$2" <<'PY'
import json, sys
def result(folder):
    r = json.load(open(folder + "/result.json"))
    for k in ("host", "threads", "processes", "started_utc", "finished_utc", "command"):
        r["provenance"].pop(k)
    r["job_resolved"].pop("threads")
    for run in r["runs"]:
        for k in ("wall_time_s", "threads_requested", "threads_used"):
            run["summary"].pop(k)
    return r
def gains(folder):
    g = json.load(open(folder + "/gains.json"))
    for k in ("run_folder", "finished_utc", "host", "command"):
        g["provenance"].pop(k, None)
    return g
a, b = sys.argv[1], sys.argv[2]
ok = True
if result(a) != result(b):
    print("result.json differs:", a, b); ok = False
if open(a + "/history.csv").read() != open(b + "/history.csv").read():
    print("history.csv differs:", a, b); ok = False
if gains(a) != gains(b):
    print("gains.json differs:", a, b); ok = False
sys.exit(0 if ok else 1)
PY
}

# 1. One process, 2 ranks, 4 ranks.
"$TUNER" run "$JOB" --threads 1 --out "$tmp/p1" --json > "$tmp/p1.json" 2> "$tmp/p1.log"
ref=$(folder_of "$tmp/p1.json")
python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); assert r["provenance"]["processes"] == 1' "$ref/result.json"
# Both optimizers prune here, so equal work counters below mean the ranks pruned alike.
python3 - "$ref/result.json" <<'PY'
import json, sys
for run in json.load(open(sys.argv[1]))["runs"]:
    assert run["work"]["rollouts_abandoned"] > 0, (run["optimizer"], run["work"])
PY
for np in 2 3 4; do
  "${MPIRUN[@]}" -np $np "$TUNER" run "$JOB" --threads 1 --out "$tmp/np$np" --json \
    > "$tmp/np$np.json" 2> "$tmp/np$np.log" || { cat "$tmp/np$np.log"; exit 1; }
  grep -q "x $np MPI ranks" "$tmp/np$np.log"
  f=$(folder_of "$tmp/np$np.json")
  python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); assert r["provenance"]["processes"] == int(sys.argv[2])' "$f/result.json" $np
  same_results "$ref" "$f"
  # Rank 0 alone writes: one run folder (and the latest link to it).
  test "$(ls -d "$tmp/np$np/mpi_tiny"/[0-9]*/ | wc -l)" -eq 1
  test "$(ls "$tmp/np$np/mpi_tiny" | wc -l)" -eq 2 -a -L "$tmp/np$np/mpi_tiny/latest"
  echo "np $np: identical to 1 process"
done
# Two threads per rank on 2 ranks, RBF fitted for every evaluation.
sed 's/"budget": { "evaluations": 72 }/"budget": { "evaluations": 24 }, "rbf_fit": { "mode": "every_evaluation" }/' "$JOB" > "$tmp/fit.json"
grep -q every_evaluation "$tmp/fit.json"
"$TUNER" run "$tmp/fit.json" --threads 1 --out "$tmp/fit1" --json > "$tmp/fit1.json" 2>/dev/null
"${MPIRUN[@]}" -np 2 "$TUNER" run "$tmp/fit.json" --threads 2 --out "$tmp/fit2" --json > "$tmp/fit2.json" 2> "$tmp/fit2.log" || { cat "$tmp/fit2.log"; exit 1; }
same_results "$(folder_of "$tmp/fit1.json")" "$(folder_of "$tmp/fit2.json")"
echo "every_evaluation fit: identical"

# 2. Kill rank 1 after a few checkpoints; the job stops with a clear error; resume.
BUDGET=(--budget 240)
"$TUNER" run "$JOB" "${BUDGET[@]}" --threads 1 --out "$tmp/full" --json > "$tmp/full.json" 2>/dev/null
full=$(folder_of "$tmp/full.json")
"${MPIRUN[@]}" -np 2 "$TUNER" run "$JOB" "${BUDGET[@]}" --threads 1 --out "$tmp/dead" \
  > "$tmp/dead.out" 2> "$tmp/dead.log" &
launcher=$!
pids+=("$launcher")
# Wait until the third batch is checkpointed.
# The batch of the run in progress in a checkpoint (compact JSON: "batch":N), 0 if none yet.
batch_of() { { grep -o '"batch":[0-9]*' "$1" 2>/dev/null || echo '"batch":0'; } | head -n 1 | cut -d: -f2; }
for _ in $(seq 1 1200); do
  cp=$(ls "$tmp"/dead/mpi_tiny/[0-9]*/checkpoint.json 2>/dev/null || true)
  [ -n "$cp" ] && [ "$(batch_of "$cp")" -ge 3 ] && break
  sleep 0.02
done
# Rank 1: the tuner process of this run (its command line names our folder) whose environment
# says OMPI_COMM_WORLD_RANK=1.
victim=""
for p in $(pgrep -f -- "--out $tmp/dead"); do
  if tr '\0' '\n' < /proc/$p/environ 2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=1; then victim=$p; fi
done
test -n "$victim" || { echo "rank 1 not found (did the run finish already?)"; cat "$tmp/dead.log"; exit 1; }
kill -KILL "$victim"
set +e
wait "$launcher"
code=$?
set -e
test "$code" -ne 0 || { echo "job exited 0 after a rank died"; exit 1; }
grep -q "terminated by the MPI launcher" "$tmp/dead.log" || { cat "$tmp/dead.log"; exit 1; }
grep -q -- "--resume" "$tmp/dead.log"
folder=$(ls -d "$tmp"/dead/mpi_tiny/[0-9]*/)
test ! -e "$folder/result.json"
echo "rank 1 killed: exit $code, checkpoint at batch $(batch_of "$folder/checkpoint.json")"
"${MPIRUN[@]}" -np 2 "$TUNER" run "$JOB" "${BUDGET[@]}" --threads 1 --out "$tmp/dead" \
  --resume "$folder" > /dev/null 2> "$tmp/resume.log" || { cat "$tmp/resume.log"; exit 1; }
same_results "$full" "$folder"
echo "resumed after the rank died: identical to the uninterrupted run"
echo "4 passed, 0 failed"
