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
expected_verdict = {}
all_tests = []


def mann_whitney_p(a, b):
    """Two-sided Mann-Whitney U p-value, written independently of results/stats.cpp: exact
    by enumerating every split of the pooled ranks (no ties, both samples <= 8), else the
    normal approximation with tie and continuity correction (scipy's "asymptotic")."""
    import itertools, math
    na, nb = len(a), len(b)
    u = sum((x > y) + 0.5 * (x == y) for x in a for y in b)
    pooled = a + b
    if len(set(pooled)) == len(pooled) and na <= 8 and nb <= 8:
        big = max(u, na * nb - u)
        hits = total = 0
        for chosen in itertools.combinations(range(na + nb), na):
            uu = sum(chosen) - na * (na - 1) // 2
            total += 1
            hits += uu >= big - 1e-9
        return min(1.0, 2.0 * hits / total)
    n = na + nb
    tie = sum(c ** 3 - c for c in (pooled.count(v) for v in set(pooled)))
    var = na * nb / 12.0 * ((n + 1) - tie / (n * (n - 1)))
    if var <= 0:
        return 1.0
    z = (max(u, na * nb - u) - na * nb / 2 - 0.5) / math.sqrt(var)
    return min(1.0, math.erfc(z / math.sqrt(2.0)))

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
    if not round_off and sum(p is not None for p in paper) > 1:
        pairs = [(a, b) for a in range(len(members)) for b in range(len(members))
                 if paper[a] is not None and paper[b] is not None and paper[a] < paper[b]]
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
    expected_verdict[g] = "; ".join(verdict)
    # The claimed pairs (lower, higher) the report must test: the paper's full ordering, else
    # its best against every other variant; none when ours are round-off.
    claimed = set()
    if not round_off:
        if sum(p is not None for p in paper) > 1:
            claimed |= {(members[a]["variant"], members[b]["variant"]) for a in range(len(members))
                        for b in range(len(members))
                        if paper[a] is not None and paper[b] is not None and paper[a] < paper[b]}
        for cl in claims[-1:]:
            for c in members:
                if c["variant"] != cl["best"]:
                    claimed.add((cl["best"], c["variant"]) if cl["direction"] == "lowest"
                                else (c["variant"], cl["best"]))
    got = [(t["lower"], t["higher"]) for t in o["tests"]]
    assert got == sorted(claimed), (g, got, sorted(claimed))
    for t in o["tests"]:
        # A seed without a value ranks last (+inf) on the errors, times and overshoot (worse
        # than any value); on the speeds it is left out.
        censored = g[1] not in ("final_x_speed", "mean_x_speed")
        def side(name):
            vals = cells[(name,) + g]["ours"]["values"]
            if censored:
                return [math.inf if v is None else v for v in vals], sum(v is None for v in vals)
            return [v for v in vals if v is not None], 0
        (a, la), (b, lb) = side(t["lower"]), side(t["higher"])
        assert t["ranked_last"] == [la, lb], (t, la, lb)
        want_p = mann_whitney_p(a, b) if a and b and (len(a) > la or len(b) > lb) else None
        assert (t["p"] is None) == (want_p is None), t
        if want_p is not None:
            assert abs(t["p"] - want_p) <= 1e-12 * max(1.0, want_p), (t, want_p)
            u = sum((x > y) + 0.5 * (x == y) for x in a for y in b)
            assert t["u"] == u, (t, u)
            t["_a_lower"] = u < len(a) * len(b) / 2
            assert t["a_tends_lower"] == t["_a_lower"], t
        all_tests.append((o, t, verdict))

# Holm over every tested claim of the experiment, then each verdict.
ps = [t["p"] for _, t, _ in all_tests if t["p"] is not None]
order = sorted(range(len(ps)), key=lambda i: ps[i])
holm, running = [0.0] * len(ps), 0.0
for r, i in enumerate(order):
    running = max(running, min(1.0, (len(ps) - r) * ps[i]))
    holm[i] = running
k = 0
summary = {}
for o, t, verdict in all_tests:
    if t["p"] is None:
        want = "not decided (no value of ours for one side)"
    else:
        assert abs(t["p_holm"] - holm[k]) <= 1e-12, (t, holm[k])
        if holm[k] >= 0.05:
            want = "not decided at p < 0.05"
        else:
            want = "reproduced" if t["_a_lower"] else "reversed"
        k += 1
    assert t["verdict"] == want, (t, want)
    key = (o["scenario"], o["metric"])
    summary.setdefault(key, [0, 0, 0])[["reproduced", "reversed"].index(want) if want in ("reproduced", "reversed") else 2] += 1
for o in res["orderings"]:
    key = (o["scenario"], o["metric"])
    base = o["verdict"].split("; tested: ")[0]
    assert base == expected_verdict[key], (key, o["verdict"], expected_verdict[key])
    if key in summary:
        r_, v_, u_ = summary[key]
        assert o["verdict"] == base + f"; tested: {r_} reproduced, {v_} reversed, {u_} not decided (Mann-Whitney, Holm, p < 0.05)", o["verdict"]
    else:
        assert o["verdict"] == base, o["verdict"]
tot = [sum(v[i] for v in summary.values()) for i in range(3)]
assert res["claims"]["reproduced"] == tot[0] and res["claims"]["reversed"] == tot[1] and res["claims"]["not_decided"] == tot[2], (res["claims"], tot)
assert f"our numbers support {tot[0]}, contradict {tot[1]} and cannot decide {tot[2]}" in md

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
