#!/usr/bin/env python3
"""Renders docs/jobs.md from jobs/schema/job.schema.json (descriptions = unit, default, rule).

Run from the repository root after changing the schema:  python3 tests/jobs/gen_jobs_md.py
The test JobSchema.EmbeddedTextMatchesTheSourceFileAndEveryFieldIsDescribed checks that every
schema property name appears in docs/jobs.md.
"""
import json
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
schema = json.loads((ROOT / "jobs/schema/job.schema.json").read_text())
defs = schema["definitions"]


def resolve(node):
    while isinstance(node, dict) and "$ref" in node:
        node = defs[node["$ref"].split("/")[-1]]
    return node


def kind(node):
    n = resolve(node)
    if "enum" in n:
        return " \\| ".join(f'`"{v}"`' if isinstance(v, str) else f"`{v}`" for v in n["enum"])
    t = n.get("type", "")
    if isinstance(t, list):
        return " or ".join(t)
    if t == "array" and "items" in n:
        return f"array of {kind(n['items'])}"
    return t


def desc(node):
    d = node.get("description") or resolve(node).get("description", "")
    return d.replace("|", "\\|").replace("\n", " ")


def table(node, prefix, out, sections):
    node = resolve(node)
    props = node.get("properties", {})
    if not props:
        return
    out.append("| field | type | unit, default, rule |")
    out.append("| --- | --- | --- |")
    for name, sub in props.items():
        out.append(f"| `{name}` | {kind(sub)} | {desc(sub)} |")
        r = resolve(sub)
        if r.get("properties"):
            sections.append((f"{prefix}/{name}", sub))
        elif r.get("type") == "array" and resolve(r.get("items", {})).get("properties"):
            sections.append((f"{prefix}/{name}/N", r["items"]))


out = [
    "# Job files (format version 1)",
    "",
    "<!-- Generated from jobs/schema/job.schema.json by tests/jobs/gen_jobs_md.py: edit the"
    " schema's descriptions, then re-run the script. -->",
    "",
    "A job is one JSON file: which plant, which controller and which of its parameters to tune",
    "within which bounds, which disturbance scenarios the gains must survive, what \"good\" means",
    "(the objective), which optimizers to run and with which budget. Every field is optional;",
    "the defaults make a short job work (`{}` tunes every FOSMC parameter with PSO on the",
    "nominal scenario). Units are SI: m, s, rad, kg, N, N m.",
    "",
    "- `tuner validate JOB...` reports every problem at once as `FILE: /json/pointer: message`",
    "  and exits with status 2 (0 when every file is valid). Unknown fields get the closest",
    "  known name (\"did you mean ...\").",
    "- `tuner schema` prints the JSON Schema (draft 7), `jobs/schema/job.schema.json`.",
    "- The job \"as resolved\" (every default explicit) is what a run records; its hash",
    "  (FNV-1a 64 of the canonical dump) identifies it.",
    "",
    "Rules beyond the schema (checked by `tuner validate`):",
    "",
    "- `simulation.control_period` >= `dt` and an integer multiple of it (within 1e-9 s);",
    "  `duration` >= `control_period`.",
    "- Scenario names are unique across `scenarios` and `validation_scenarios`; optimizer",
    "  names (the `name`, else the nlopt `algorithm`, else the `type`) are unique; `seeds` are unique.",
    "- `controller.parameters` and `controller.tune` name parameters of the chosen controller",
    "  type (docs/controllers.md lists them with units and default bounds); bounds must lie",
    "  within the controller's admissible range (a log-scaled parameter, i.e. a gain or a weight:",
    "  any finite value > 0, so its default search box can be widened; a PID's integral and",
    "  derivative gains also 0, their term switched off, as a fixed value; a linear one such as",
    "  the fractional order: its default bounds), `lower` < `upper`, `value` within them,",
    "  `log_scale` needs `lower` > 0. A parameter fixed by a plain number cannot be in `tune`.",
    "- `objective.terms[].metric` is a metric name of the tuner (`joint_rmse`, `lateral_rmse`,",
    "  `ee_rmse`, `chattering`, ... ; docs/metrics.md); weights sum to > 0; a penalty with",
    "  weight > 0 needs threshold > 0.",
    "- Surface segments are ordered by `start`, do not overlap and have `end` > `start`;",
    "  `direction` is nonzero.",
    "- `reference.arm.initial_guess` has one value per arm joint of the plant.",
    "- `rbf_fit.mode` other than `none` needs `controller.settings.rbf`.",
    "- Optimizer fields apply to the types named in their description only.",
    "- `outputs.dir` is relative and has no `..` component.",
    "- The `plant` section is checked by the plant parser (docs/plant.md).",
    "- JSON itself: duplicate keys in an object, numbers beyond the double range (`1e400`) and",
    "  files above 64 MiB are refused.",
    "",
    "Checks of the engine, made by `tuner validate` exactly as by `tuner run`, `tuner serve`",
    "and `tuner experiment` (one path: whatever `validate` accepts runs):",
    "",
    "- the arm reference is reachable by the plant's arm (`/reference/arm`: the IK's message,",
    "  with the distance and the reach);",
    "- each optimizer's options are consistent with the budget (`/optimizers/i`, e.g. an SSA",
    "  budget that does not exceed its initial population);",
    "- the job's estimated peak memory and plant steps are within `/limits` (the pointer names",
    "  the field that drives the estimate: `/optimizers/i/population`,",
    "  `/controller/settings/rbf/hidden`, `/scenarios`, `/simulation/duration`,",
    "  `/simulation/control_period`, `/seeds`, `/budget/evaluations`, ...). `tuner run` prints the",
    "  estimate when it starts and records it with the measured peak (`memory` in the `--json`",
    "  summary); above `/limits/memory_mib` at run time a run stops after its batch, keeps its",
    "  checkpoint and says so (exit 1).",
    "",
    "## Top level",
    "",
]
sections = []
table(schema, "", out, sections)
i = 0
while i < len(sections):
    path, node = sections[i]
    i += 1
    out += ["", f"## `{path}`", ""]
    d = desc(node)
    if d:
        out += [d, ""]
    table(node, path, out, sections)
(ROOT / "docs/jobs.md").write_text("\n".join(out) + "\n")
print("wrote docs/jobs.md:", len(out), "lines")
