#!/usr/bin/env bash
# The sensor-noise example's real run passes the deployability checks (example_check.py).
source "$(dirname "$0")/example_lib.bash"
run_example "$1" "$2" sensor-noise
