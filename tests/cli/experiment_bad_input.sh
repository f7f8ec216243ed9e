#!/usr/bin/env bash
# Bad experiment files and options: exit 2, one "FILE: /pointer: message" line naming the field,
# and nothing written (no report folder, no temporary folder).
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
BASE="$SRC/jobs/paper/ablation.json"

# Every bad file is written by one Python process (each start costs time on a loaded machine).
python3 - "$BASE" "$tmp" <<'PY'
import json, sys
cases = {
    'unknown_field': 'd["variantz"] = d.pop("variants")',
    'missing_cells': 'del d["cells"]',
    'cell_variant': 'd["cells"][0]["variant"] = "PSO-FOSMCC"',
    'cell_scenario': 'd["cells"][1]["scenario"] = "windy"',
    'cell_metric': 'd["cells"][2]["metric"] = "error_bnd"',
    'cell_paper': 'd["cells"][0]["paper"] = "3e-4"',
    'duplicate_cell': 'd["cells"].append(dict(d["cells"][0]))',
    'base_controller': 'd["base_job"]["controller"] = {"type": "pid"}',
    'base_field': 'd["base_job"]["simulation"]["dt"] = -1',
    'variant_type': 'd["variants"][0]["controller"]["type"] = "fosmcc"',
    'variant_population': 'd["variants"][1]["optimizer"]["population"] = 1',
    'duplicate_variant': 'd["variants"][1]["name"] = "FOSMC"',
    'plot_kind': 'd["plots"][0]["kind"] = "errors"',
    'plot_file': 'd["plots"][0]["file"] = "../x.svg"',
    'plot_metric': 'del d["plots"][2]["metric"]',
    'feedback': 'd["feedback_error"] = "lateal"',
    'window': 'd["steady_window"] = 0',
    'seeds': 'd["seeds"] = [1, 1]',
    'claim': 'd["claims"] = [{"scenario": "nominal", "metric": "rise_time", "best": "FOSMC", "direction": "lowest", "source": "x"}]',
    'choice': 'd["choices"][0].pop("reason")',
    'many': 'd["cells"][0]["variant"] = "X"; d["plots"][0]["kind"] = "y"',
    "scale": "pass",
}
for name, edit in cases.items():
    d = json.load(open(sys.argv[1]))
    exec(edit)
    json.dump(d, open(f"{sys.argv[2]}/{name}.json", "w"))
PY

# expect_error NAME EXPECTED_TEXT [extra tuner options]: exit 2, the text on stderr, nothing written.
expect_error() {
  local name=$1 want=$2
  shift 2
  set +e
  "$TUNER" experiment "$tmp/$name.json" --out "$tmp/out-$name" "$@" > "$tmp/$name.out" 2> "$tmp/$name.err"
  local code=$?
  set -e
  if [ "$code" -ne 2 ]; then
    echo "$name: exit $code, expected 2"; cat "$tmp/$name.err"; exit 1
  fi
  if ! grep -qF -- "$want" "$tmp/$name.err"; then
    echo "$name: expected '$want' in:"; cat "$tmp/$name.err"; exit 1
  fi
  if [ -e "$tmp/out-$name" ] || ls -A "$tmp" | grep -q '^\.out-'; then
    echo "$name: something was written"; exit 1
  fi
}

expect_error unknown_field  '/variantz: unknown field; did you mean "variants"?'
expect_error missing_cells ': /cells: is required'
expect_error cell_variant  '/cells/0/variant: no variant named "PSO-FOSMCC"'
expect_error cell_scenario  '/cells/1/scenario: no scenario "windy" in base_job'
expect_error cell_metric  '/cells/2/metric: "error_bnd" is not one of'
expect_error cell_paper  '/cells/0/paper: must be a finite number, or null'
expect_error duplicate_cell 'duplicate cell (FOSMC, nominal, error_band)'
expect_error base_controller  '/base_job/controller: is set by the experiment (per variant)'
expect_error base_field '/base_job/simulation/dt:'
expect_error variant_type  '/variants/0/controller/type:'
expect_error variant_population  '/variants/1/optimizer/population: must be >= 2'
expect_error duplicate_variant  '/variants/1/name: duplicate variant name "FOSMC"'
expect_error plot_kind  '/plots/0/kind: "errors" is not one of'
expect_error plot_file '/plots/0/file: must be a plain file name'
expect_error plot_metric '/plots/2/metric: is required'
expect_error feedback  '/feedback_error: "lateal" is not one of "along_track", "lateral", "joint1"; did you mean "lateral"?'
expect_error window '/steady_window: must be in (0, 600], got 0'
expect_error seeds '/seeds/1: duplicate seed 1'
expect_error claim  '/claims/0: no cell (FOSMC, nominal, rise_time)'
expect_error choice '/choices/0/reason: is required'
# Every problem at once.
expect_error many '/plots/0/kind:'
grep -qF '/cells/0/variant:' "$tmp/many.err"

# Options and files.
expect_error scale '--budget-scale' --budget-scale 0
mkdir "$tmp/exists"
set +e
"$TUNER" experiment "$BASE" --out "$tmp/exists" 2> "$tmp/exists.err"
code=$?
"$TUNER" experiment "$tmp/missing.json" 2> "$tmp/missing.err"
code2=$?
echo '{"experiment": ' > "$tmp/malformed.json"
"$TUNER" experiment "$tmp/malformed.json" 2> "$tmp/malformed.err"
code3=$?
set -e
test "$code" -eq 2 && grep -qF 'already exists' "$tmp/exists.err"
test -z "$(ls -A "$tmp/exists")"
test "$code2" -eq 2 && grep -qF 'cannot open the file' "$tmp/missing.err"
test "$code3" -eq 2 && grep -qF 'malformed JSON' "$tmp/malformed.err"
echo "experiment bad input: all rejected with the field named"

# The schema file documents the format: the paper's files conform to it (when python3-jsonschema
# is installed), and docs/paper.md names every field of it.
python3 - "$SRC" <<'PY'
import json, sys
src = sys.argv[1]
schema = json.load(open(f"{src}/jobs/schema/experiment.schema.json"))
doc = open(f"{src}/docs/paper.md").read()
fields = set(schema["properties"])
for d in schema["definitions"].values():
    fields |= set(d.get("properties", {}))
missing = sorted(f for f in fields if f"`{f}`" not in doc)
assert not missing, f"docs/paper.md does not document {missing}"
try:
    import jsonschema
except ImportError:
    print("python3-jsonschema not installed: schema conformance of jobs/paper/*.json not checked")
    sys.exit(0)
jsonschema.Draft7Validator.check_schema(schema)
for name in ["ablation", "comparison", "robustness", "response"]:
    jsonschema.validate(json.load(open(f"{src}/jobs/paper/{name}.json")), schema)
print("jobs/paper/*.json conform to jobs/schema/experiment.schema.json")
PY
