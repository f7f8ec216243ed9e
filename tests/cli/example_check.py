#!/usr/bin/env python3
"""Asserts that a shipped example's real run gives gains a control engineer would ship.

Usage: example_check.py RESULT_JSON [--best-per-optimizer]

For every run of result.json (or, with --best-per-optimizer, the best run of each optimizer by
tuning cost: the gains a user of a comparison would take), from its diagnostics block:
  - no tuned parameter within 1 % of a bound (log space for log-scaled parameters);
  - held-out cost / tuning cost <= 1.5;
  - tuning cost < 1 and held-out cost < 1 (better than the reference PID, which costs 1 on a
    scenario that excites every term), and no worse than the untuned defaults;
  - on every tuning and held-out scenario, every channel: time at saturation <= 5 %, share of
    steps whose torque increment reverses sign <= 0.2, speed within its rated speed (plant
    velocity_limit, where the plant gives one); every rollout completed;
  - no term left unexcited by every tuning scenario;
  - a delay margin: with every drive one control period late, every tuning rollout completes
    and the tuning cost is at most twice the tuned one (gains at the loop's stability limit
    fail this);
  - stability under excitation: with 1e-6 rad of noise on every wheel and joint angle, every
    tuning rollout completes and no tuning scenario's error terms grow more than twice (an
    unstable loop whose unstable mode only round-off seeds fails this).
Prints one line per run and exits 1 listing every failed check.
"""
import json
import sys


def check(run):
    d = run.get("diagnostics")
    who = f'{run["optimizer"]} seed {run["seed"]}'
    if not isinstance(d, dict):
        return [f"{who}: no diagnostics block"]
    bad = []
    for p in d["parameters"]:
        if p["near_bound"]:
            bad.append(f'{who}: {p["name"]} = {p["value"]:.4g} within 1 % of a bound '
                       f'[{p["lower"]}, {p["upper"]}] (position {p["position"]:.4f})')
    t, v, ratio = d["tuning_cost"], d["validation_cost"], d["heldout_ratio"]
    if v is not None and not ratio <= 1.5:
        bad.append(f"{who}: held-out / tuning = {ratio:.3g} > 1.5")
    if not t < 1:
        bad.append(f"{who}: tuning cost {t:.4g} >= 1 (the reference controller's)")
    if v is not None and not v < 1:
        bad.append(f"{who}: held-out cost {v:.4g} >= 1 (the reference controller's)")
    if not t <= d["default_tuning_cost"]:
        bad.append(f'{who}: tuning cost {t:.4g} > defaults {d["default_tuning_cost"]:.4g}')
    for s in d["scenarios"]:
        where = f'{who}, {"held-out" if s["held_out"] else "tuning"} "{s["scenario"]}"'
        if not s["completed"]:
            bad.append(f'{where}: rollout stopped early ({s["stop_reason"]})')
        for c in s["channels"]:
            if not c["saturation_fraction"] <= 0.05:
                bad.append(f'{where}: {c["channel"]} saturated {c["saturation_fraction"]:.3f}')
            if not c["reversal_fraction"] <= 0.2:
                bad.append(f'{where}: {c["channel"]} reversal fraction {c["reversal_fraction"]:.3f}')
            speed = c["peak_velocity_ratio"]  # None: not finite
            if speed is None or not speed <= 1.0:
                bad.append(f'{where}: {c["channel"]} at {speed} x its rated speed')
    late = d["late_drives_cost"]
    if late is None or not late <= 2 * t:
        bad.append(f"{who}: with drives one period late the tuning cost is {late}, more than "
                   f"twice the tuned {t:.4g}")
    for s in d["scenarios"]:
        if not s["held_out"] and not s["late_drives_completed"]:
            bad.append(f'{who}: "{s["scenario"]}" with drives one period late stopped early')
    exc = d["excitation_ratio"]
    if exc is None or not exc <= 2:
        bad.append(f"{who}: with the excitation the error terms grow x{exc} (limit 2)")
    for s in d["scenarios"]:
        if not s["held_out"] and not s["excited_completed"]:
            bad.append(f'{who}: "{s["scenario"]}" with the excitation stopped early')
    for f in d["flags"]:
        if f["code"] == "not_excited" and f["severity"] == "warning":
            bad.append(f'{who}: {f["message"]}')
    sat = max(c["saturation_fraction"] for s in d["scenarios"] for c in s["channels"])
    rev = max(c["reversal_fraction"] for s in d["scenarios"] for c in s["channels"])
    edge = min(min(p["position"], 1 - p["position"]) for p in d["parameters"])
    step = d["thresholds"]["sensitivity_step"]
    worst = max((c for p in d["sensitivity"] for c in (p["cost_down"], p["cost_up"])
                 if c is not None), default=t) / t
    print(f"{who}: tuning {t:.4g}, held-out {v if v is None else format(v, '.4g')}, ratio "
          f"{ratio if ratio is None else format(ratio, '.3g')}, defaults "
          f'{d["default_tuning_cost"]:.4g}, closest to a bound {100 * edge:.1f} %, max time at '
          f"limit {sat:.3f}, max reversal {rev:.3f}, late drives x{(late or float('nan')) / t:.3g}, "
          f"excited x{exc if exc is None else format(exc, '.3g')}, "
          f"worst {100 * step:.0f} % move of one parameter x{worst:.3g}: "
          f"{'ok' if not bad else 'FAILED'}")
    return bad


def main():
    record = json.load(open(sys.argv[1]))
    runs = record["runs"]
    if "--best-per-optimizer" in sys.argv[2:]:
        best = {}
        for r in runs:
            k = r["optimizer"]
            if k not in best or r["tuning_cost"] < best[k]["tuning_cost"]:
                best[k] = r
        runs = list(best.values())
    if not runs:
        print("no runs in", sys.argv[1])
        return 1
    failures = [b for r in runs for b in check(r)]
    for f in failures:
        print("FAILED:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
