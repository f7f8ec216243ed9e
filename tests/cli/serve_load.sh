#!/usr/bin/env bash
# Load test of `tuner serve`: 1,000 job submissions from 32 concurrent clients (Python
# http.client, one connection per request, an Idempotency-Key per submission) against a server
# with --workers 0, so every job stays QUEUED and can be counted. Checks 0 lost and 0
# duplicated (1,000 rows, 1,000 distinct ids and keys, also after a restart) and that a
# resubmission of 100 keys returns the same ids; prints p50 / p99 / max submit latency.
set -euo pipefail
TUNER=$1
SRC=$2
. "$SRC/tests/cli/serve_lib.bash"  # sets tmp; on exit kills the server, removes tmp

start_server "$tmp/server.log" --db "$tmp/jobs.db" --data "$tmp/data" --workers 0
"$PY" - "$BASE" "$SRC/tests/cli/serve_job.json" "$tmp/ids.json" <<'PY'
import http.client, json, sys, threading, time, urllib.parse
base, job_path, ids_path = sys.argv[1], sys.argv[2], sys.argv[3]
url = urllib.parse.urlparse(base)
job = json.load(open(job_path))
N, CLIENTS = 1000, 32
ids, latencies, errors = {}, [], []
lock = threading.Lock()

def post(i):
    body = json.dumps(dict(job, name="load-%d" % i, seeds=[i + 1]))
    conn = http.client.HTTPConnection(url.hostname, url.port, timeout=30)
    t0 = time.perf_counter()
    conn.request("POST", "/jobs", body=body, headers={"Idempotency-Key": "load-%d" % i,
                                                      "Content-Type": "application/json"})
    r = conn.getresponse()
    data = r.read()
    dt = time.perf_counter() - t0
    conn.close()
    return r.status, json.loads(data), dt

def client(c):
    for i in range(c, N, CLIENTS):
        try:
            status, body, dt = post(i)
            with lock:
                latencies.append(dt)
                if status != 202:
                    errors.append((i, status, body))
                else:
                    ids[i] = body["id"]
        except Exception as e:  # a lost submission
            with lock:
                errors.append((i, repr(e)))

t0 = time.perf_counter()
threads = [threading.Thread(target=client, args=(c,)) for c in range(CLIENTS)]
for t in threads: t.start()
for t in threads: t.join()
wall = time.perf_counter() - t0
assert not errors, errors[:5]
assert len(ids) == N and len(set(ids.values())) == N, (len(ids), len(set(ids.values())))
lat = sorted(latencies)
q = lambda p: lat[min(len(lat) - 1, int(p * len(lat)))] * 1000
print("%d submissions from %d clients in %.2f s (%.0f/s): latency p50 %.1f ms, p99 %.1f ms, "
      "max %.1f ms" % (N, CLIENTS, wall, N / wall, q(0.50), q(0.99), lat[-1] * 1000))
# Resubmissions with the same keys return the same jobs.
for i in range(0, N, 10):
    status, body, _ = post(i)
    assert status == 200 and body["id"] == ids[i], (i, status, body)
json.dump(ids, open(ids_path, "w"))
PY

count_check() {
  api GET '/jobs?state=QUEUED' | head -n -1 | "$PY" -c '
import json, sys
j = json.load(sys.stdin); ids = json.load(open(sys.argv[1]))
got = {x["idempotency_key"]: x["id"] for x in j["jobs"]}
assert j["count"] == 1000 and len(got) == 1000, j["count"]
assert sorted(got.values()) == sorted(ids.values()), "ids differ"
assert all(got["load-%s" % i] == v for i, v in ids.items()), "key -> id differs"
print("1000 queued, 0 lost, 0 duplicated")' "$tmp/ids.json"
}
count_check
stop_server
start_server "$tmp/server2.log" --db "$tmp/jobs.db" --data "$tmp/data" --workers 0
count_check
stop_server
SERVER_PID=""
