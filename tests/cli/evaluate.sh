#!/usr/bin/env bash
# `tuner evaluate JOB` for outside optimizers: the best gains of a run, sent as one JSON line,
# get exactly the run's tuning and held-out costs and every scenario's metrics of its
# result.json (the draws of that seed's final scoring); a bad line (out of bounds, unknown or
# missing parameter, malformed JSON) is an error line naming the problem, the others are
# still scored; a bad job exits 2.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
JOB="$SRC/jobs/examples/quickstart.json"
"$TUNER" run "$JOB" --budget 12 --seed 3 --out "$tmp/runs" --json > "$tmp/run.json" 2> /dev/null
folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/run.json")
python3 - "$folder/result.json" > "$tmp/in.jsonl" <<'PY'
import json, sys
best = json.load(open(sys.argv[1]))["runs"][0]["best_tuned"]
print(json.dumps(best))
print(json.dumps(dict(best, alpha=2.0)))
print(json.dumps(dict(best, colour=1.0)))
print(json.dumps({k: v for k, v in best.items() if k != "k_arm"}))
print("{not json")
print("")
print(json.dumps(best))
PY
"$TUNER" evaluate "$JOB" --seed 3 --held-out < "$tmp/in.jsonl" > "$tmp/out.jsonl" 2> /dev/null
python3 - "$folder/result.json" "$tmp/out.jsonl" <<'PY'
import json, sys
run = json.load(open(sys.argv[1]))["runs"][0]
out = [json.loads(l) for l in open(sys.argv[2])]
assert [o["line"] for o in out] == [1, 2, 3, 4, 5, 7], [o["line"] for o in out]
for o in (out[0], out[5]):
    assert o["cost"] == run["tuning_cost"] and o["held_out_cost"] == run["validation_cost"], o["cost"]
    for got, want in zip(o["scenarios"] + o["held_out"], run["tuning"] + run["validation"]):
        assert got["scenario"] == want["scenario"] and got["metrics"] == want["metrics"], got["scenario"]
assert "outside its bounds [0.1, 1.0]" in out[1]["error"], out[1]
assert '"colour" is not a tuned parameter' in out[2]["error"], out[2]
assert '"k_arm" is missing' in out[3]["error"], out[3]
assert out[4]["error"].startswith("malformed JSON"), out[4]
print("evaluate: the run's best gains give its costs and metrics exactly; 4 bad lines answered")
PY
# Batches: candidates that arrive together are scored together, in parallel, with exactly the
# answers of one at a time; an interactive client gets each answer before it sends the next.
python3 - "$folder/result.json" > "$tmp/many.jsonl" <<'PY'
import json, sys
best = json.load(open(sys.argv[1]))["runs"][0]["best_tuned"]
for f in (1.0, 0.9, 1.1, 0.95, 1.05, 0.8, 1.2):
    print(json.dumps(dict(best, k_arm=best["k_arm"] * f)))
print(json.dumps(dict(best, alpha=2.0)))
PY
"$TUNER" evaluate "$JOB" --seed 3 --held-out --threads 2 < "$tmp/many.jsonl" > "$tmp/batch.jsonl" 2> "$tmp/batch.err"
"$TUNER" evaluate "$JOB" --seed 3 --held-out --threads 1 --batch 1 < "$tmp/many.jsonl" > "$tmp/single.jsonl" 2> "$tmp/single.err"
grep -q "7 candidates scored in 1 batches" "$tmp/batch.err" || { cat "$tmp/batch.err"; exit 1; }
grep -q "7 candidates scored in 7 batches" "$tmp/single.err" || { cat "$tmp/single.err"; exit 1; }
cmp "$tmp/batch.jsonl" "$tmp/single.jsonl"
python3 - "$TUNER" "$JOB" "$tmp/many.jsonl" <<'PY'
import json, subprocess, sys
p = subprocess.Popen([sys.argv[1], "evaluate", sys.argv[2], "--seed", "3"], stdin=subprocess.PIPE,
                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
lines = open(sys.argv[3]).read().splitlines()[:3]
for i, line in enumerate(lines):
    p.stdin.write(line + "\n"); p.stdin.flush()
    answer = json.loads(p.stdout.readline())  # arrives while stdin is still open
    assert answer["line"] == i + 1 and "cost" in answer, answer
p.stdin.close()
assert p.wait() == 0
PY
echo "evaluate: 7 candidates piped together are one parallel batch, identical to one at a time; interactive answers arrive at once"
# A candidate inside the bounds that the controller refuses (Oustaloup on the seed surface needs
# alpha < 1) is an error line; the candidates beside it in its batch are still scored.
python3 - "$JOB" "$folder/result.json" "$tmp/oust.json" "$tmp/oust.jsonl" <<'PY'
import json, sys
job = json.load(open(sys.argv[1]))
job["controller"]["settings"].update({"fractional": {"method": "oustaloup"}, "surface": "seed"})
json.dump(job, open(sys.argv[3], "w"))
best = json.load(open(sys.argv[2]))["runs"][0]["best_tuned"]
with open(sys.argv[4], "w") as f:
    for alpha in (0.5, 1.0, 0.6):
        print(json.dumps(dict(best, alpha=alpha)), file=f)
PY
"$TUNER" evaluate "$tmp/oust.json" < "$tmp/oust.jsonl" > "$tmp/oust.out" 2> /dev/null
python3 - "$tmp/oust.out" <<'PY'
import json, sys
out = [json.loads(l) for l in open(sys.argv[1])]
assert [o["line"] for o in out] == [1, 2, 3], out
assert "cost" in out[0] and "cost" in out[2], out
assert "needs alpha < 1" in out[1]["error"], out[1]
print("evaluate: a candidate the controller refuses is an error line; its batch is still scored")
PY
echo '{"optimizers": [{"type": "pso", "population": 1}]}' > "$tmp/bad.json"
set +e
"$TUNER" evaluate "$tmp/bad.json" < /dev/null > /dev/null 2> "$tmp/bad.err"
code=$?
set -e
test "$code" -eq 2 && grep -q "/optimizers/0/population" "$tmp/bad.err"
echo "1 passed, 0 failed"
