#!/usr/bin/env bash
# Parallel speed-up of `tuner run` on the seed's job (jobs/bench/seed-full.json: PSO 100
# particles, 4 scenarios, 2 s rollouts, pruning on) at a fixed budget, three ways:
#   1x1  one process, one thread (the baseline)
#   1x2  one process, two threads
#   2x1  mpirun -np 2, one thread per rank
# interleaved over ROUNDS rounds (1x1, 1x2, 2x1, 1x1, ...) so that the machine's drift hits
# every configuration alike. Prints per configuration the median and range of the tuning-loop
# time (summary.wall_time_s: first ask to last tell) and of the whole command, the speed-up
# S = T(1x1) / T and the efficiency S / 2 from the medians and from each round's own 1x1 run,
# the MPI ranks' idle fraction (tuner run --json: mpi.idle_fraction), and the load average.
# It also checks that every run found the same best cost and did the same work (rollouts,
# abandoned rollouts, simulated seconds): pruning decides alike whatever runs the pairs.
# usage: tests/bench/scaling.sh [build/bin/tuner] [ROUNDS=3] [BUDGET=3000]
set -euo pipefail
cd "$(dirname "$0")/../.."
TUNER=${1:-build/bin/tuner}
ROUNDS=${2:-3}
BUDGET=${3:-3000}
JOB=jobs/bench/seed-full.json
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
MPIRUN=(mpirun --bind-to none --mca btl_vader_single_copy_mechanism none)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$TUNER" --version | grep -q "with MPI" || { echo "scaling.sh: $TUNER has no MPI" >&2; exit 1; }
one() {  # one LABEL THREADS CMD... -> appends a JSON line to $tmp/runs.jsonl
  local label=$1 threads=$2
  shift 2
  local t0 t1
  t0=$(date +%s.%N)
  "$@" run "$JOB" --budget "$BUDGET" --threads "$threads" --out "$tmp/runs" --json \
    > "$tmp/out.json" 2> "$tmp/err.log" || { cat "$tmp/err.log"; exit 1; }
  t1=$(date +%s.%N)
  python3 - "$tmp/out.json" "$label" "$t0" "$t1" >> "$tmp/runs.jsonl" <<'PY'
import json, sys
out = json.load(open(sys.argv[1]))
r = json.load(open(out["run_folder"] + "/result.json"))
run = r["runs"][0]
print(json.dumps({
    "label": sys.argv[2], "command_s": float(sys.argv[4]) - float(sys.argv[3]),
    "loop_s": run["summary"]["wall_time_s"], "best_cost": run["summary"]["best_cost"],
    "work": run["work"], "idle": out.get("mpi", {}).get("idle_fraction")}))
PY
}
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
for _ in $(seq 1 "$ROUNDS"); do
  one 1x1 1 "$TUNER"
  one 1x2 2 "$TUNER"
  one 2x1 1 "${MPIRUN[@]}" -np 2 "$TUNER"
done
python3 - "$tmp/runs.jsonl" "$BUDGET" "$ROUNDS" "$(nproc)" "$load_before" \
  "$(cut -d' ' -f1-3 /proc/loadavg)" <<'PY'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
budget, rounds, cores = sys.argv[2], int(sys.argv[3]), sys.argv[4]
labels = ["1x1", "1x2", "2x1"]
by = {k: [r for r in runs if r["label"] == k] for k in labels}
print(f"seed job, {budget} evaluations, {rounds} rounds interleaved, {cores} cores; "
      f"load average before {sys.argv[5]}, after {sys.argv[6]}")
ref = runs[0]
same = all(r["best_cost"] == ref["best_cost"] and r["work"] == ref["work"] for r in runs)
w = ref["work"]
print(f"every run: best cost {ref['best_cost']}, {w['rollouts']} rollouts, "
      f"{w['rollouts_abandoned']} abandoned, {w['simulated_seconds']:.1f} s simulated: "
      + ("identical in all runs" if same else "DIFFERENT between runs"))
med = lambda xs: statistics.median(xs)
base_loop = med([r["loop_s"] for r in by["1x1"]])
base_cmd = med([r["command_s"] for r in by["1x1"]])
print(f"{'config':8}{'loop median':>13}{'loop range':>18}{'command':>10}{'speed-up':>10}"
      f"{'efficiency':>12}{'per-round speed-up':>24}{'idle':>8}")
for k in labels:
    loops = [r["loop_s"] for r in by[k]]
    cmds = [r["command_s"] for r in by[k]]
    s = base_loop / med(loops)
    # Each round's configuration against the same round's 1x1 run.
    per = [a["loop_s"] / b["loop_s"] for a, b in zip(by["1x1"], by[k])]
    idle = [r["idle"] for r in by[k] if r["idle"] is not None]
    print(f"{k:8}{med(loops):12.2f}s{min(loops):8.2f}-{max(loops):7.2f}s{med(cmds):9.2f}s"
          f"{s:9.2f}x{100 * s / (1 if k == '1x1' else 2):11.1f}%"
          f"{min(per):11.2f}-{max(per):.2f}x (med {med(per):.2f})"
          + (f"{100 * med(idle):7.1f}%" if idle else "       -"))
print(f"whole command: 1x2 {base_cmd / med([r['command_s'] for r in by['1x2']]):.2f}x, "
      f"2x1 {base_cmd / med([r['command_s'] for r in by['2x1']]):.2f}x")
sys.exit(0 if same else 1)
PY
