#!/usr/bin/env bash
# `tuner experiment jobs/paper/robustness.json` with a reduced budget: the report is complete (every
# cell of the paper with our number beside it, every plot a valid SVG) and the orderings it
# prints follow from the numbers in results.json (recomputed by experiment_check.py).
set -euo pipefail
source "$(dirname "$0")/experiment_lib.bash"
run_reduced_experiment "$1" "$2" robustness 1 0.0002
