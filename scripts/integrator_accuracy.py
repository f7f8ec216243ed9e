#!/usr/bin/env python3
"""Integration error of a job's closed loop: each integrator and plant step against a fine RK4.

  scripts/integrator_accuracy.py JOB.json [--scenario NAME ...] [--tuner PATH] [--fine N]

Runs `tuner simulate` on the job (its controller and gains as written) with the plant stepped
by RK4 and by semi-implicit Euler at the job's dt and at dt/10, and by RK4 at dt/N (N = --fine,
default 50) as the reference; the controller period stays the job's. Prints, per scenario and
variant, the largest deviation of the arm joints (rad) and of the base position (m) from the
reference over the recorded samples, and the relative difference of the main metrics. Use it to
choose `simulation.integrator` and `simulation.dt` (docs/plant.md, Choosing the integrator).
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

METRICS = ["joint_rmse", "ee_rmse", "base_rmse", "effort", "chattering"]


def simulate(tuner, job, variant, scenario, workdir):
    integrator, dt = variant
    j = dict(job)
    sim = dict(j.get("simulation", {}))
    sim["integrator"] = integrator
    sim["dt"] = dt
    j["simulation"] = sim
    tag = f"{integrator}_{dt:.3e}_{scenario}"
    job_path = os.path.join(workdir, f"job_{tag}.json")
    trace_path = os.path.join(workdir, f"trace_{tag}.csv")
    with open(job_path, "w") as f:
        json.dump(j, f)
    out = subprocess.run([tuner, "simulate", job_path, "--scenario", scenario, "--trace",
                          trace_path, "--json"], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"tuner simulate failed for {integrator} dt = {dt} s, scenario {scenario}:\n"
                 f"{out.stderr}")
    metrics = json.loads(out.stdout)["result"]["metrics"]
    with open(trace_path) as f:
        rows = list(csv.reader(f))
    header = rows[0]
    data = [[float(v) for v in r] for r in rows[1:]]
    return metrics, header, data


def max_deviation(header, a, b, names):
    cols = [header.index(n) for n in names if n in header]
    if not cols:
        return float("nan")
    return max(abs(ra[c] - rb[c]) for ra, rb in zip(a, b) for c in cols)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("job", help="job file (JSON)")
    ap.add_argument("--scenario", action="append", help="scenario name (default: all tuning)")
    ap.add_argument("--tuner", default="build/bin/tuner", help="tuner binary")
    ap.add_argument("--fine", type=int, default=50, help="reference step = dt / FINE")
    args = ap.parse_args()
    with open(args.job) as f:
        job = json.load(f)
    sim = job.get("simulation", {})
    dt = float(sim.get("dt", 1e-3))
    period = float(sim.get("control_period", 1e-3))
    job.setdefault("simulation", {})["control_period"] = period
    scenarios = args.scenario or [s["name"] for s in job.get("scenarios", [{"name": "nominal"}])]
    variants = [("rk4", dt), ("rk4", dt / 10), ("semi_implicit_euler", dt),
                ("semi_implicit_euler", dt / 10)]
    with tempfile.TemporaryDirectory() as work:
        for sc in scenarios:
            ref_m, header, ref = simulate(args.tuner, job, ("rk4", dt / args.fine), sc, work)
            print(f"scenario {sc}: reference RK4 dt = {dt / args.fine:.3g} s, "
                  f"control period {period:.3g} s")
            print(f"  {'variant':32s} {'max|dq_arm| rad':>16s} {'max|dxy| m':>11s} " +
                  " ".join(f"{m:>11s}" for m in METRICS))
            for v in variants:
                m, h, d = simulate(args.tuner, job, v, sc, work)
                arm = [n for n in h if n.startswith("q") and n.endswith("_rad")
                       and n[1:-4].isdigit()]
                dq = max_deviation(h, d, ref, arm)
                dxy = max_deviation(h, d, ref, ["x_m", "y_m"])
                rel = []
                for k in METRICS:
                    r = ref_m.get(k)
                    rel.append(abs(m[k] - r) / abs(r) if r else float("nan"))
                print(f"  {v[0] + ' dt = ' + format(v[1], '.3g') + ' s':32s} {dq:16.1e} "
                      f"{dxy:11.1e} " + " ".join(f"{x:11.1e}" for x in rel))
            print("  (metric columns: |metric - reference| / |reference|)")


if __name__ == "__main__":
    main()
