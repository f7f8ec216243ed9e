#!/usr/bin/env bash
# `tuner experiment jobs/paper/ablation.json` with a reduced budget: the report is complete (every
# cell of the paper with our number beside it, every plot a valid SVG) and the orderings it
# prints follow from the numbers in results.json (recomputed by experiment_check.py). Then the
# same run on 2 threads gives the same numbers (determinism whatever the thread count).
set -euo pipefail
source "$(dirname "$0")/experiment_lib.bash"
run_reduced_experiment "$1" "$2" ablation 2 0.0005
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$1" experiment "$2/jobs/paper/ablation.json" --seeds 2 --budget-scale 0.0005 --threads 1 \
  --out "$out/a" > /dev/null 2>&1
"$1" experiment "$2/jobs/paper/ablation.json" --seeds 2 --budget-scale 0.0005 --threads 2 \
  --out "$out/b" > /dev/null 2>&1
python3 - "$out/a/results.json" "$out/b/results.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
strip = lambda r: [[{k: s[k] for k in ("seed", "tuning_cost", "gains", "scenarios")}
                    for s in v["seeds"]] for v in r["variants"]]
assert strip(a) == strip(b), "1 and 2 threads differ"
assert a["cells"] == b["cells"] and a["orderings"] == b["orderings"]
print("ablation: identical numbers on 1 and 2 threads")
PY
