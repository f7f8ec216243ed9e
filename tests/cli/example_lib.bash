# Runs one shipped example (jobs/examples/NAME.json) with its own budget and seeds, as a user
# would, and asserts on its result with example_check.py. Sourced by tests/cli/example_*.sh.
set -euo pipefail
run_example() {
  local tuner=$1 src=$2 name=$3
  shift 3
  local tmp
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' RETURN
  "$tuner" run "$src/jobs/examples/$name.json" --out "$tmp/runs" --json > "$tmp/out.json" 2> "$tmp/log"
  local folder
  folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' "$tmp/out.json")
  python3 "$src/tests/cli/example_check.py" "$folder/result.json" "$@"
  grep -q 'id="verdict"' "$folder/report.html"
}
