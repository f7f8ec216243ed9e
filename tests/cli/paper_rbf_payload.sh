#!/usr/bin/env bash
# Whole-program test of the seed experiments' RBF compensator (jobs/paper/*.json, choice "RBF"):
# the seed's reaching law (no integral action) leaves the 300 g payload to the RBF network, so
# with each file's default gains and its RBF scales the arm must hold its pose under the load
# scenario (every arm joint within 1e-3 rad over the last second), while the same rollout with
# the product's default RBF scales lets the arm fall (an arm-joint error above 0.5 rad; the
# wrist falls 1.57 rad): the check can fail, and the files' scales are what carries the load.
# The second half depends on the product's default FOSMC gains and RBF scales, on purpose.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 - "$TUNER" "$SRC" "$tmp" <<'PY'
import copy, csv, json, subprocess, sys
tuner, src, tmp = sys.argv[1:4]
checked = 0
worst_of = {}  # job and scenario -> largest arm-joint error over the last second
for name in ["ablation", "comparison", "robustness", "response"]:
    doc = json.load(open(f"{src}/jobs/paper/{name}.json"))
    load = next(s["name"] for s in doc["base_job"]["scenarios"] if "payload" in s)
    for variant in doc["variants"]:
        rbf = variant.get("controller", {}).get("settings", {}).get("rbf")
        if not (isinstance(rbf, dict) and rbf.get("enabled")):
            continue
        for label in ["file", "product"]:
            job = copy.deepcopy(doc["base_job"])
            job["name"] = "payload"
            job["controller"] = copy.deepcopy(variant["controller"])
            if label == "product":
                for key in ["input_scale", "output_scale", "leakage"]:
                    job["controller"]["settings"]["rbf"].pop(key)
            key = json.dumps([job, load], sort_keys=True)
            if key not in worst_of:  # variants that build the same job share one rollout
                json.dump(job, open(f"{tmp}/job.json", "w"))
                run = subprocess.run([tuner, "simulate", f"{tmp}/job.json", "--scenario", load,
                                      "--trace", f"{tmp}/trace.csv"],
                                     capture_output=True, text=True)
                if run.returncode != 0:
                    sys.exit(f"{name} / {variant['name']}: tuner simulate exited "
                             f"{run.returncode}:\n" + run.stderr)
                rows = list(csv.DictReader(open(f"{tmp}/trace.csv")))
                end = float(rows[-1]["time_s"])
                worst_of[key] = max(abs(float(r[f"error_q{j}_rad"])) for r in rows
                                    if float(r["time_s"]) >= end - 1.0 for j in (1, 2, 3))
            worst = worst_of[key]
            where = f"{name} / {variant['name']} / {load} with the {label}'s RBF scales"
            if label == "file" and not worst < 1e-3:
                sys.exit(f"{where}: joint error {worst:.3g} rad in the last second, limit 1e-3")
            if label == "product" and not worst > 0.5:
                sys.exit(f"{where}: joint error {worst:.3g} rad, expected the arm to fall (> 0.5)")
            print(f"paper_rbf_payload: {where}: largest joint error in the last second "
                  f"{worst:.3g} rad")
        checked += 1
if checked < 5:
    sys.exit(f"expected 5 RBF variants in the paper files, found {checked}")
PY
