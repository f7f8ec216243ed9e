#!/usr/bin/env bash
# MPI parallel efficiency of `tuner run` (docs/mpi.md): the fixed real-rollout job
# tests/bench/mpi_bench.json at 1 process x 1 thread (no mpirun) and at 2 ranks x 1 thread,
# alternating, REPS times each; medians side by side.
#   efficiency = T(1 process) / (2 * T(2 ranks))
# for the tuning loop (summary.wall_time_s of result.json: from the first ask to the last
# tell) and for the whole command (start-up, final scoring and files included).
# Also, for the scaling model (docs/mpi.md): the single-thread cost of one rollout (loop time /
# rollouts), and the per-batch overhead t_o (optimizer step, aggregation, checkpoint; plus
# messages at 2 ranks) from two variants with 2 ms rollouts and 100 candidates on 1 and on 2
# scenarios: per batch t1 = t_o + 100 c and t2 = t_o + 200 c, so t_o = 2 t1 - t2.
# And the same job with the seed's population (Table 1: 100 particles, so 200 pairs per batch
# instead of 40; 200 evaluations): the end-of-batch tail (the last pairs run while the other
# rank waits) is a fifth as large a share of a batch.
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
python3 - "$JOB" > "$tmp/overhead.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["name"] = "mpi_overhead"
j["scenarios"] = j["scenarios"][:1]
j["optimizers"] = [{"type": "pso", "population": 100}]
j["budget"] = {"evaluations": 2000}
j["simulation"]["duration"] = 0.002
print(json.dumps(j))
PY
python3 - "$JOB" > "$tmp/seed_population.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["name"] = "mpi_seed_population"
j["optimizers"] = [{"type": "pso", "population": 100, "prune": False}]
j["budget"] = {"evaluations": 200}
print(json.dumps(j))
PY
python3 - "$tmp/overhead.json" > "$tmp/overhead2.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["name"] = "mpi_overhead2"
j["scenarios"] = [{"name": "nominal"}, {"name": "nominal_again"}]
print(json.dumps(j))
PY
one() {  # one LABEL JOB CMD... -> appends "command_s loop_s rollouts batches" to $tmp/LABEL
  local label=$1 JOB=$2
  shift 2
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
batches = sum(x["summary"]["batches"] for x in r["runs"])
print(float(sys.argv[3]) - float(sys.argv[2]), loop, rollouts, batches)
PY
}
for i in $(seq 1 "$REPS"); do
  one p1 "$JOB" "$TUNER"
  one np2 "$JOB" "${MPIRUN[@]}" -np 2 "$TUNER"
  one s1 "$tmp/seed_population.json" "$TUNER"
  one s2 "$tmp/seed_population.json" "${MPIRUN[@]}" -np 2 "$TUNER"
  one o1 "$tmp/overhead.json" "$TUNER"
  one o2 "$tmp/overhead.json" "${MPIRUN[@]}" -np 2 "$TUNER"
  one q1 "$tmp/overhead2.json" "$TUNER"
  one q2 "$tmp/overhead2.json" "${MPIRUN[@]}" -np 2 "$TUNER"
done
python3 - "$tmp" "$(nproc)" "$(cut -d' ' -f1-3 /proc/loadavg)" <<'PY'
import statistics, sys
def load(p):
    rows = [list(map(float, l.split())) for l in open(p)]
    return [r[0] for r in rows], [r[1] for r in rows], rows[0][2], rows[0][3]
t = sys.argv[1]
c1, l1, n, _ = load(t + "/p1")
c2, l2, _, _ = load(t + "/np2")
_, o1, _, b = load(t + "/o1")
_, o2, _, _ = load(t + "/o2")
_, q1, _, _ = load(t + "/q1")
_, q2, _, _ = load(t + "/q2")
m = statistics.median
print(f"job tests/bench/mpi_bench.json: {int(n)} rollouts of 2 s (RK4, dt 1 ms), {len(c1)} runs each, {sys.argv[2]} cores, load average {sys.argv[3]}")
print(f"{'':28}{'1 process x 1 thread':>22}{'2 ranks x 1 thread':>20}{'efficiency':>12}")
print(f"{'tuning loop (median s)':28}{m(l1):22.3f}{m(l2):20.3f}{m(l1) / (2 * m(l2)):12.1%}")
print(f"{'whole command (median s)':28}{m(c1):22.3f}{m(c2):20.3f}{m(c1) / (2 * m(c2)):12.1%}")
print(f"one rollout, 1 thread: {1000 * m(l1) / n:.2f} ms (loop time / rollouts)")
print(f"fastest loop: {min(l1):.3f} s at 1 process, {min(l2):.3f} s at 2 ranks: efficiency {min(l1) / (2 * min(l2)):.1%}")
# The runs alternate (1 process, 2 ranks, ...): the ratio within each pair cancels the VM's slow
# drift, which the medians of the two columns do not.
pairs = [a / (2 * b) for a, b in zip(l1, l2)]
print(f"per-pair efficiency (tuning loop): median {m(pairs):.1%}, range {min(pairs):.1%} - {max(pairs):.1%}")
for label, a, c in (("1 process", o1, q1), ("2 ranks", o2, q2)):
    t1, t2 = 1000 * m(a) / b, 1000 * m(c) / b
    print(f"per batch, {label}: {t1:.2f} ms (100 pairs), {t2:.2f} ms (200 pairs) of 2 ms rollouts -> t_o = {2 * t1 - t2:.2f} ms")
print("loop times, 1 process:", " ".join(f"{x:.3f}" for x in l1))
print("loop times, 2 ranks:  ", " ".join(f"{x:.3f}" for x in l2))
_, s1, ns, _ = load(t + "/s1")
_, s2, _, _ = load(t + "/s2")
sp = [a / (2 * b) for a, b in zip(s1, s2)]
print(f"seed population (100 candidates, {int(ns)} rollouts): tuning loop median {m(s1):.3f} s at 1 process, "
      f"{m(s2):.3f} s at 2 ranks: efficiency {m(s1) / (2 * m(s2)):.1%}; per pair median {m(sp):.1%}, "
      f"range {min(sp):.1%} - {max(sp):.1%}")
PY
