#!/usr/bin/env bash
# Crash test of `tuner serve`: jobs are submitted (with Idempotency-Keys, resubmitted when a
# submission got no answer) while the server is killed with SIGKILL at random moments, at least
# 10 times, and restarted; then it runs to the end. Every accepted job must end SUCCEEDED
# exactly once (one row per key, no duplicates) with the numeric content of result.json
# (tests/cli/result_numbers.py: gains, costs, history, metrics, work counters) identical to an
# uninterrupted `tuner run` of the same job. SERVE_CRASH_SEED fixes the random moments.
set -euo pipefail
TUNER=$1
SRC=$2
. "$SRC/tests/cli/serve_lib.bash"  # sets tmp; on exit kills the server, removes tmp
seed=${SERVE_CRASH_SEED:-$$}
RANDOM=$seed
echo "random seed $seed"
KILLS=12

# Four jobs (400 evaluations each): PSO with one seed, PSO with two seeds, PSO + random search, SSA.
"$PY" - "$SRC/tests/cli/serve_job.json" "$tmp" <<'PY'
import json, sys
base = json.load(open(sys.argv[1]))
variants = [
    {"seeds": [1]},
    {"seeds": [2, 3]},
    {"seeds": [4], "optimizers": [{"type": "pso", "population": 10}, {"type": "random", "batch": 10}]},
    {"seeds": [5], "optimizers": [{"type": "ssa", "population": 10}]},
]
for k, v in enumerate(variants):
    # 400 evaluations: long enough (about a second each) for the kills to land inside jobs.
    j = dict(base, name="crash-%d" % k, budget={"evaluations": 400}, **v)
    json.dump(j, open("%s/job%d.json" % (sys.argv[2], k), "w"), indent=1)
PY
NJOBS=4

# References: uninterrupted runs (in the background, while the crash loop runs).
(
  for k in $(seq 0 $((NJOBS - 1))); do
    "$TUNER" run "$tmp/job$k.json" --out "$tmp/ref" --json > "$tmp/ref$k.json" 2>/dev/null
  done
) &
REF_PID=$!

declare -A ID
submit() {  # submit K: POST job K with key crash-K; records its id once accepted
  local k=$1 out code
  out=$(curl -sS -m 5 -X POST -H "Idempotency-Key: crash-$k" --data-binary "@$tmp/job$k.json" \
    -w '\n%{http_code}' "$BASE/jobs" 2>/dev/null) || return 0
  code=$(status_of "$out")
  if [ "$code" = 202 ] || [ "$code" = 200 ]; then
    local id
    id=$(body_of "$out" | json_get 'j["id"]')
    if [ -n "${ID[$k]:-}" ] && [ "${ID[$k]}" != "$id" ]; then
      echo "key crash-$k returned two ids: ${ID[$k]} $id"
      exit 1
    fi
    ID[$k]=$id
  fi
}

kills=0
for round in $(seq 1 $KILLS); do
  start_server "$tmp/server$round.log" --db "$tmp/jobs.db" --data "$tmp/data" --workers 2 --job-threads 1 --max-attempts 1000
  # Submit the next job(s) not yet accepted (one new job per round, then resubmissions of all).
  for k in $(seq 0 $((NJOBS - 1))); do
    if [ -z "${ID[$k]:-}" ]; then
      submit "$k"
      break
    fi
  done
  [ $((round % 3)) -eq 0 ] && for k in "${!ID[@]}"; do submit "$k"; done
  # Kill at a random moment 0.2 .. 1.4 s later.
  sleep "$(printf '0.%d' $((2 + RANDOM % 10)))"
  [ $((RANDOM % 4)) -eq 0 ] && sleep 0.4
  kill -9 "$SERVER_PID"
  wait "$SERVER_PID" 2>/dev/null || true
  kills=$((kills + 1))
done

# Final life: submit what is left (the same keys), wait for every job.
start_server "$tmp/final.log" --db "$tmp/jobs.db" --data "$tmp/data" --workers 2 --job-threads 1 --max-attempts 1000
for k in $(seq 0 $((NJOBS - 1))); do submit "$k"; done
for k in $(seq 0 $((NJOBS - 1))); do
  test -n "${ID[$k]:-}" || { echo "job $k never accepted"; exit 1; }
  wait_state "${ID[$k]}" SUCCEEDED 180
done
stop_server
SERVER_PID=""

# Exactly once: one row per key, every row SUCCEEDED; at least one job resumed after a kill.
"$PY" - "$tmp/jobs.db" "$NJOBS" <<'PY'
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
rows = db.execute("SELECT idempotency_key, state, attempts FROM jobs ORDER BY seq").fetchall()
n = int(sys.argv[2])
keys = [r[0] for r in rows]
assert len(rows) == n and sorted(keys) == sorted("crash-%d" % k for k in range(n)), rows
assert all(r[1] == "SUCCEEDED" for r in rows), rows
attempts = sum(r[2] for r in rows)
assert attempts > n, "no job was interrupted: %s" % rows
print("jobs", n, "attempts", attempts, [r[2] for r in rows])
PY
wait "$REF_PID"
for k in $(seq 0 $((NJOBS - 1))); do
  ref=$(json_get 'j["run_folder"]' < "$tmp/ref$k.json")
  "$PY" "$SRC/tests/cli/result_numbers.py" "$tmp/data/jobs/${ID[$k]}/result.json" "$ref/result.json"
done
resumed=$(cat "$tmp"/server*.log "$tmp/final.log" | grep -c "resume from their checkpoints" || true)
echo "$kills kills, $resumed restarts found RUNNING jobs; $NJOBS jobs SUCCEEDED once, results identical"
