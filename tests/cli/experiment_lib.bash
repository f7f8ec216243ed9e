# Shared by tests/cli/experiment_*.sh: runs one paper experiment with a reduced budget and
# checks its report folder with experiment_check.py (completeness, medians, orderings, plots).
# usage: run_reduced_experiment TUNER SRC NAME SEEDS BUDGET_SCALE
run_reduced_experiment() {
  local tuner=$1 src=$2 name=$3 seeds=$4 scale=$5
  local tmp
  tmp=$(mktemp -d)
  # shellcheck disable=SC2064
  trap "rm -rf '$tmp'" EXIT
  local file="$src/jobs/paper/$name.json"
  local start=$SECONDS
  "$tuner" experiment "$file" --seeds "$seeds" --budget-scale "$scale" --threads 1 \
    --out "$tmp/report" --json > "$tmp/out.json" 2> "$tmp/log" || { cat "$tmp/log"; return 1; }
  echo "$name: $((SECONDS - start)) s"
  grep -q "tuner: report folder" "$tmp/log"
  python3 - "$tmp/out.json" "$tmp/report" <<'PY'
import json, sys
out = json.load(open(sys.argv[1]))
assert out["report_folder"] == sys.argv[2], out["report_folder"]
PY
  # Nothing but the report is left behind (no temporary folder).
  test "$(ls -A "$tmp" | sort | tr '\n' ' ')" = "log out.json report "
  python3 "$src/tests/cli/experiment_check.py" "$file" "$tmp/report" "$seeds"
  rm -rf "$tmp"
  trap - EXIT
}
