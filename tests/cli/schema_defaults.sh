#!/usr/bin/env bash
# The job schema editors read (`tuner schema`) states the defaults the tuner applies: every
# "default" of an object property (but lists of objects, which the resolved job expands) equals
# the value at the same place in job.resolved.json of
# an empty job (the defaults the run used); the schema has an $id; a "$schema" key is accepted.
set -euo pipefail
TUNER=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$TUNER" schema > "$tmp/schema.json"
# The defaults of a scenario's sub-objects show when they are given empty.
echo '{"$schema": "./job.schema.json", "scenarios": [{"name": "s", "wind": {}, "payload": {}}]}' > "$tmp/empty.json"
"$TUNER" validate "$tmp/empty.json"
"$TUNER" run "$tmp/empty.json" --budget 1 --out "$tmp/runs" > /dev/null 2>&1
python3 - "$tmp/schema.json" "$tmp/runs/job/latest/job.resolved.json" <<'PY'
import json, sys
schema = json.load(open(sys.argv[1]))
resolved = json.load(open(sys.argv[2]))
defs = schema["definitions"]
assert schema["$id"].startswith("urn:"), schema["$id"]

def resolve(node):
    while "$ref" in node:
        node = {**defs[node["$ref"].split("/")[-1]], **{k: v for k, v in node.items() if k != "$ref"}}
    return node

checked, compared = [], 0
def walk(node, value, path, skip=()):
    global compared
    node = resolve(node)
    for key, sub in node.get("properties", {}).items():
        sub_r = resolve(sub)
        if not isinstance(value, dict) or key not in value or key in skip:
            continue
        compact = isinstance(sub_r.get("default"), list) and any(
            isinstance(x, dict) for x in sub_r["default"])  # e.g. scenarios: resolved expands it
        # --budget 1 keeps this test short (--out moves the run folder but is not resolved).
        overridden = f"{path}/{key}" == "/budget/evaluations"
        if "default" in sub_r and not compact and not overridden:
            want, got = sub_r["default"], value[key]
            # A switch that is also an object of options (settings.rbf: false, resolved as
            # {"enabled": false, ...}): the switch's default decides "enabled".
            switch = isinstance(want, bool) and isinstance(got, dict) and "enabled" in got
            if switch:
                got = got["enabled"]
            same = (abs(want - got) <= 1e-12 * max(1.0, abs(want))
                    if isinstance(want, (int, float)) and isinstance(got, (int, float))
                    and not isinstance(want, bool) else want == got)
            assert same, f"{path}/{key}: schema default {want!r}, the tuner uses {got!r}"
            compared += 1
        if isinstance(value[key], list) and "items" in sub_r:  # scenarios, optimizers
            for i, element in enumerate(value[key]):
                walk(sub_r["items"], element, f"{path}/{key}/{i}")
        else:
            switch = isinstance(sub_r.get("default"), bool) and isinstance(value[key], dict)
            walk(sub, value[key], f"{path}/{key}", ("enabled",) if switch else ())

walk(schema, resolved, "")
assert compared >= 80, compared
print(f"schema defaults: {compared} compared with the resolved empty job, all equal")
PY
