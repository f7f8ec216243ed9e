#!/usr/bin/env python3
"""Prints the numeric content of a result.json (or compares two): every run's optimizer, seed,
summary (termination, evaluations, iterations, batches, best_x, best_cost, history), best gains
and values, tuning / held-out costs with per-scenario costs and metrics, RBF fit and work
counters. Left out: wall times, thread counts, parallelism, timestamps, host, command and paths
(provenance), which legitimately differ between runs.

usage: result_numbers.py A.json [B.json]   (exit 1 and a diff line when A and B differ)"""
import json
import sys

VOLATILE = {"wall_time_s", "threads_requested", "threads_used", "parallelism"}


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def numbers(path):
    with open(path) as f:
        r = json.load(f)
    return json.dumps(strip(r["runs"]), sort_keys=True)


a = numbers(sys.argv[1])
if len(sys.argv) == 2:
    print(a)
    sys.exit(0)
b = numbers(sys.argv[2])
if a != b:
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            print("differ at char %d:\n  %s\n  %s" % (i, a[max(0, i - 80):i + 80], b[max(0, i - 80):i + 80]))
            break
    else:
        print("differ in length")
    sys.exit(1)
