#!/usr/bin/env python3
"""Checks a `tuner experiment` report folder against its experiment file, independently of
the C++ code: every cell of the file is in results.json and report.md with our number beside
the paper's; every plot file exists and is an SVG document; every median is the median of the
per-seed values recorded under variants/seeds; every printed ordering and verdict follows from
those numbers.

usage: experiment_check.py EXPERIMENT.json REPORT_DIR SEEDS"""
import json
import math
import sys
import xml.etree.ElementTree as ET

spec = json.load(open(sys.argv[1]))
folder = sys.argv[2]
seeds = int(sys.argv[3])
res = json.load(open(f"{folder}/results.json"))
md = open(f"{folder}/report.md").read()
html = open(f"{folder}/report.html").read()


def quantile(values, q):  # type 7 (numpy's default), as results::quantile documents
    v = sorted(values)
    if not v:
        return None
    h = (len(v) - 1) * q
    lo = math.floor(h)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (h - lo) * (v[hi] - v[lo])


def human(x):  # results::human(x, 3): %.3g
    return "n/a" if x is None else "%.3g" % x


def close(a, b):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= 1e-12 * max(1.0, abs(a), abs(b))


assert res["experiment"] == spec["experiment"]
assert len(res["seeds"]) == seeds, res["seeds"]
for heading in ["## Cells", "## Orderings", "## Plots", "## Where and why ours differ", "## Choices"]:
    assert heading in md, heading
assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")

# Per-seed values straight from the variant records.
per_seed = {}
for v in res["variants"]:
    assert len(v["seeds"]) == seeds, (v["name"], len(v["seeds"]))
    for s in v["seeds"]:
        for sc, rec in s["scenarios"].items():
            for m, x in rec["metrics"].items():
                per_seed.setdefault((v["name"], sc, m), []).append(x)

# Every cell of the file, with the paper's number and ours.
cells = {(c["variant"], c["scenario"], c["metric"]): c for c in res["cells"]}
assert len(cells) == len(spec["cells"]), (len(cells), len(spec["cells"]))
md_rows = [line for line in md.splitlines() if line.startswith("| ")]
for c in spec["cells"]:
    key = (c["variant"], c["scenario"], c["metric"])
    got = cells[key]
    assert got["paper"] == c["paper"], key
    values = per_seed[key]
    assert len(values) == seeds
    assert got["ours"]["values"] == values, key
    finite = [x for x in values if x is not None]
    assert got["ours"]["failed"] == len(values) - len(finite), key
    assert close(got["ours"]["median"], quantile(finite, 0.5)), key
    assert close(got["ours"]["min"], min(finite) if finite else None), key
    assert close(got["ours"]["max"], max(finite) if finite else None), key
    # Verdict from the numbers.
    med, paper = got["ours"]["median"], c["paper"]
    if paper is None:
        assert got["verdict"] == "paper does not report it", got["verdict"]
    elif med is None:
        assert got["verdict"].startswith("no value"), got["verdict"]
    elif abs(med / paper - 1) <= 0.10:
        assert got["verdict"].startswith("about equal"), got["verdict"]
    else:
        want = "ours lower" if med < paper else "ours higher"
        assert got["verdict"].startswith(want), (key, got["verdict"], med, paper)
        assert got["verdict"].endswith("round-off level (< 1e-12)") == (abs(med) < 1e-12), key
    # The report row: variant, scenario, metric, the paper's value (or "not reported"), ours.
    paper_text = "not reported" if paper is None else human(paper)
    row = [r for r in md_rows
           if r.startswith(f"| {c['variant']} | {c['scenario']} | {c['metric']} |")]
    assert len(row) == 1, (key, row)
    cols = [x.strip() for x in row[0].strip("|").split(" | ")]
    assert cols[4] == paper_text, (key, cols)
    assert cols[5] == human(med), (key, cols, med)

# Orderings recomputed from the medians (ascending, undefined last, ties in cell order).
groups = []
for c in spec["cells"]:
    g = (c["scenario"], c["metric"])
    if g not in groups:
        groups.append(g)
orderings = {(o["scenario"], o["metric"]): o for o in res["orderings"]}
assert len(orderings) == len(groups)
for g in groups:
    members = [c for c in spec["cells"] if (c["scenario"], c["metric"]) == g]
    med = [cells[(c["variant"],) + g]["ours"]["median"] for c in members]
    order = sorted(range(len(members)),
                   key=lambda i: (med[i] is None, med[i] if med[i] is not None else 0.0, i))
    names = [members[i]["variant"] for i in order]
    o = orderings[g]
    assert o["ours"] == names, (g, o["ours"], names)
    text = " < ".join(f"{members[i]['variant']} ({human(med[i])})" for i in order)
    assert o["ours_text"] == text, (o["ours_text"], text)
    assert text in md, text
    paper = [c["paper"] for c in members]
    verdict = []
    round_off = all(m is not None and abs(m) < 1e-12 for m in med)
    if round_off:
        verdict.append("every value of ours is at round-off level (< 1e-12): no ordering")
    if not round_off and len(members) > 1 and all(p is not None for p in paper):
        pairs = [(a, b) for a in range(len(members)) for b in range(len(members)) if paper[a] < paper[b]]
        rev = sum(1 for a, b in pairs if not (med[a] is not None and med[b] is not None and med[a] < med[b]))
        verdict.append("ordering agrees" if rev == 0 else f"ordering differs ({rev} of {len(pairs)} pairs reversed)")
    claims = [cl for cl in spec.get("claims", []) if (cl["scenario"], cl["metric"]) == g]
    if round_off:
        claims = []
    for cl in claims[-1:]:
        finite = [(med[i], members[i]["variant"]) for i in range(len(members)) if med[i] is not None]
        best = None
        if finite:
            best = (min if cl["direction"] == "lowest" else max)(finite, key=lambda t: t[0])[1]
        if best == cl["best"]:
            verdict.append(f"paper's {cl['direction']} ({cl['best']}) is ours too")
        else:
            verdict.append(f"paper's {cl['direction']} is {cl['best']}, ours is {best or 'undefined'}")
    if not verdict:
        verdict.append("paper gives no ordering" if len(members) > 1 else "one variant: no ordering")
    assert o["verdict"] == "; ".join(verdict), (g, o["verdict"], verdict)

# Plots: every file exists, is an SVG document, and is referenced by both reports.
for p in spec["plots"]:
    root = ET.parse(f"{folder}/{p['file']}").getroot()
    assert root.tag.endswith("svg"), (p["file"], root.tag)
    assert len(list(root.iter())) > 10, p["file"]  # not an empty frame
    assert f"]({p['file']})" in md, p["file"]
    assert html.count("<svg") >= len(spec["plots"])
# Every choice is written down.
for ch in spec["choices"]:
    assert ch["what"] in md
print(f"{spec['experiment']}: {len(spec['cells'])} cells, {len(groups)} orderings, "
      f"{len(spec['plots'])} plots checked")
