#!/usr/bin/env python3
"""Interleaved A/B timing of Google Benchmark binaries on a noisy shared machine.

  scripts/bench_ab.py BEFORE AFTER [--filter REGEX] [--rounds N] [--copies K] [--min-time S]

Why this exists: on the 2-vCPU development VM a process runs in one of two speed modes for its
whole life (the same binary: about 4.0 or 5.5 ms for the 2 s rollout), and which mode a process
gets varies from process to process and, for a while, from one copy of a binary file to another
(docs/controllers.md, Performance). A single before/after pair therefore means little. This
script copies each binary K times (fresh files), runs every copy once per round in a fixed
interleaved order, and reports per benchmark and binary the median, the smallest and the
largest real time over all its processes. Compare medians when both binaries saw a similar mix
of modes, and the smallest values (the fast mode) otherwise.
"""
import argparse
import collections
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("binaries", nargs="+", help="benchmark executables to compare")
    ap.add_argument("--filter", default=".", help="--benchmark_filter regex (default: all)")
    ap.add_argument("--rounds", type=int, default=7, help="rounds (default 7)")
    ap.add_argument("--copies", type=int, default=2, help="fresh copies per binary (default 2)")
    ap.add_argument("--min-time", default="0.2", help="--benchmark_min_time per run (s)")
    args = ap.parse_args()
    if args.rounds < 1 or args.copies < 1:
        sys.exit("bench_ab: --rounds and --copies must be >= 1")
    for b in args.binaries:
        if not (os.path.isfile(b) and os.access(b, os.X_OK)):
            sys.exit(f"bench_ab: {b}: not an executable file")

    times = collections.defaultdict(list)  # (benchmark, binary) -> real times
    units = {}
    with tempfile.TemporaryDirectory(prefix="bench_ab.") as tmp:
        copies = []  # (label, path)
        for i, b in enumerate(args.binaries):
            for k in range(args.copies):
                path = os.path.join(tmp, f"{i}_{k}_{os.path.basename(b)}")
                shutil.copy2(b, path)
                copies.append((b, path))
        for r in range(args.rounds):
            for label, path in copies:
                out = subprocess.run(
                    [path, f"--benchmark_filter={args.filter}",
                     f"--benchmark_min_time={args.min_time}", "--benchmark_format=json"],
                    capture_output=True, text=True)
                if out.returncode != 0:
                    sys.exit(f"bench_ab: {label} failed (exit {out.returncode}):\n{out.stderr}")
                if not out.stdout.strip():
                    sys.exit(f"bench_ab: {label}: no benchmark matches --filter {args.filter!r}")
                for x in json.loads(out.stdout)["benchmarks"]:
                    times[(x["name"], label)].append(x["real_time"])
                    units[x["name"]] = x["time_unit"]
            print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)

    names = sorted({n for n, _ in times})
    if not names:
        sys.exit(f"bench_ab: no benchmark matches --filter {args.filter!r}")
    width = max(len(b) for b in args.binaries)
    for n in names:
        print(f"{n} ({units[n]}, {args.rounds * args.copies} processes per binary)")
        for b in args.binaries:
            v = times[(n, b)]
            if not v:  # a benchmark this binary does not have
                print(f"  {b:{width}s}  (absent)")
                continue
            print(f"  {b:{width}s}  median {statistics.median(v):10.3f}  "
                  f"min {min(v):10.3f}  max {max(v):10.3f}")


if __name__ == "__main__":
    main()
