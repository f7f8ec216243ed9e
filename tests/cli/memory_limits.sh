#!/usr/bin/env bash
# Resource caps, checked against the process's peak resident memory:
#   1. three jobs that grow in different directions (the quick start; 300 scenarios, where
#      pruning keeps every scenario of a candidate in flight; an RBF network of 2,000 nodes)
#      run, and each one's peak RSS (VmHWM) stays below the estimate `tuner run` records
#      (`memory` in the --json summary);
#   2. jobs that would exhaust memory or run for days (10^8 RBF nodes, dt = 1e-5 s over 600 s,
#      a swarm of 5e7, 10,000 scenarios) and 1 MiB inputs that a quadratic check would take
#      minutes over (150,000 seeds, 250,000 empty links) are refused by `tuner validate` in
#      under 2 s each, with a peak RSS below 200 MiB.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 - "$SRC/jobs/examples/quickstart.json" "$tmp" <<'PY'
import json, sys
q = json.load(open(sys.argv[1]))
out = sys.argv[2]
def job(name, **change):
    j = json.loads(json.dumps(q))
    j["name"] = name
    j["limits"] = {"memory_mib": 4096}  # the default depends on the machine's memory
    for k, v in change.items():
        j[k] = v
    json.dump(j, open(f"{out}/{name}.json", "w"))
job("quickstart")
job("wide", scenarios=[{"name": f"s{i}", "payload": {"mass": 0.001 * i}} for i in range(300)],
    simulation={"duration": 0.8}, optimizers=[{"type": "pso", "population": 4}])
job("network", controller={"type": "fosmc", "settings": {"rbf": {"hidden": 2000}},
                           "tune": ["alpha", "k_arm"]}, simulation={"duration": 1.0})
job("hidden", controller={"type": "fosmc", "settings": {"rbf": {"hidden": 100000000}}})
job("tiny_dt", simulation={"dt": 1e-5, "control_period": 1e-5, "duration": 600})
job("swarm", optimizers=[{"type": "pso", "population": 50000000}])
job("scenarios", scenarios=[{"name": f"s{i}"} for i in range(10000)], simulation={"duration": 0.8})
job("seeds", seeds=list(range(1, 150001)))
json.dump({"plant": {"arm": {"links": [{} for _ in range(250000)]}}}, open(f"{out}/links.json", "w"))
PY
for name in quickstart wide network; do
  "$TUNER" run "$tmp/$name.json" --budget 8 --out "$tmp/runs" --json > "$tmp/$name.out" 2> "$tmp/$name.log" ||
    { cat "$tmp/$name.log"; exit 1; }
  python3 - "$tmp/$name.out" "$name" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["memory"]
est, peak = m["estimated_peak_bytes"], m["peak_resident_bytes"]
assert 0 < peak <= est, (sys.argv[2], peak, est)
print(f"{sys.argv[2]}: peak {peak / 2**20:.0f} MiB <= estimate {est / 2**20:.0f} MiB ({est / peak:.2f}x)")
PY
done
python3 - "$TUNER" "$tmp" <<'PY'
import os, resource, subprocess, sys, time
tuner, out = sys.argv[1], sys.argv[2]
expect = {"hidden": "/controller/settings/rbf/hidden", "tiny_dt": "/simulation/control_period",
          "swarm": "/optimizers/0/population", "scenarios": "/scenarios", "seeds": "/seeds",
          "links": "/plant/arm/links/0/a"}
for name, pointer in expect.items():
    path = f"{out}/{name}.json"
    # Each in its own child, so that RUSAGE_CHILDREN is that child's peak.
    code = ("import resource, subprocess, sys, time; t = time.monotonic(); "
            "r = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
            "print(r.returncode, time.monotonic() - t, "
            "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); print(r.stderr)")
    res = subprocess.run([sys.executable, "-c", code, tuner, "validate", path],
                         capture_output=True, text=True).stdout
    head, err = res.split("\n", 1)
    rc, seconds, rss_kb = head.split()
    assert int(rc) == 2, (name, res)
    assert f"{path}: {pointer}: " in err, (name, err[:400])
    assert float(seconds) < 2.0 and int(rss_kb) < 200 * 1024, (name, seconds, rss_kb)
    print(f"{name} ({os.path.getsize(path) / 2**20:.2f} MiB): refused at {pointer} in "
          f"{float(seconds):.2f} s, peak {int(rss_kb) / 1024:.0f} MiB")
PY
echo "1 passed, 0 failed"
