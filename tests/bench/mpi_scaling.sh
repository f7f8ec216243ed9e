#!/usr/bin/env bash
# MPI parallel efficiency of `tuner run` (docs/mpi.md): the fixed real-rollout job
# tests/bench/mpi_bench.json at 1 process x 1 thread (no mpirun) and at 2 ranks x 1 thread,
# alternating, REPS times each; medians side by side.
#   efficiency = T(1 process) / (2 * T(2 ranks))
# for the tuning loop (summary.wall_time_s of result.json: from the first ask to the last
# tell) and for the whole command (start-up, final scoring and files included).
# Also prints the single-thread cost of one rollout (loop time / rollouts) for the model.
# usage: tests/bench/mpi_scaling.sh [build/bin/tuner] [REPS]
set -euo pipefail
cd "$(dirname "$0")/../.."
TUNER=${1:-build/bin/tuner}
REPS=${2:-5}
JOB=tests/bench/mpi_bench.json
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
MPIRUN=(mpirun --bind-to none --mca btl_vader_single_copy_mechanism none)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
one() {  # one LABEL CMD... -> appends "command_s loop_s rollouts" to $tmp/LABEL
  local label=$1
  shift
  local t0 t1
  t0=$(date +%s.%N)
  "$@" run "$JOB" --threads 1 --out "$tmp/runs" --json > "$tmp/out.json" 2> "$tmp/err.log" ||
    { cat "$tmp/err.log"; exit 1; }
  t1=$(date +%s.%N)
  python3 - "$tmp/out.json" "$t0" "$t1" >> "$tmp/$label" <<'PY'
import json, sys
out = json.load(open(sys.argv[1]))
r = json.load(open(out["run_folder"] + "/result.json"))
loop = sum(x["summary"]["wall_time_s"] for x in r["runs"])
rollouts = sum(x["work"]["rollouts"] for x in r["runs"])
print(float(sys.argv[3]) - float(sys.argv[2]), loop, rollouts)
PY
}
for i in $(seq 1 "$REPS"); do
  one p1 "$TUNER"
  one np2 "${MPIRUN[@]}" -np 2 "$TUNER"
done
python3 - "$tmp/p1" "$tmp/np2" "$(nproc)" <<'PY'
import statistics, sys
def load(p):
    rows = [list(map(float, l.split())) for l in open(p)]
    return [r[0] for r in rows], [r[1] for r in rows], rows[0][2]
c1, l1, n = load(sys.argv[1])
c2, l2, _ = load(sys.argv[2])
m = statistics.median
print(f"job tests/bench/mpi_bench.json: {int(n)} rollouts of 2 s (RK4, dt 1 ms), {len(c1)} runs each, {sys.argv[3]} cores")
print(f"{'':28}{'1 process x 1 thread':>22}{'2 ranks x 1 thread':>20}{'efficiency':>12}")
print(f"{'tuning loop (median s)':28}{m(l1):22.3f}{m(l2):20.3f}{m(l1) / (2 * m(l2)):12.1%}")
print(f"{'whole command (median s)':28}{m(c1):22.3f}{m(c2):20.3f}{m(c1) / (2 * m(c2)):12.1%}")
print(f"one rollout, 1 thread: {1000 * m(l1) / n:.2f} ms (loop time / rollouts)")
print("loop times, 1 process:", " ".join(f"{x:.3f}" for x in l1))
print("loop times, 2 ranks:  ", " ".join(f"{x:.3f}" for x in l2))
PY
