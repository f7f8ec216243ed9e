#!/usr/bin/env bash
# The optimizer-comparison example's real run: the best run of every optimizer passes the
# deployability checks (example_check.py --best-per-optimizer).
source "$(dirname "$0")/example_lib.bash"
run_example "$1" "$2" optimizer-comparison --best-per-optimizer
