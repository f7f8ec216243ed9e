#!/usr/bin/env bash
# Bounded attempts of `tuner serve`: a job whose runs never finish (here: the server is killed
# with SIGKILL while it runs, twice) is started at most --max-attempts times; at the next start
# it becomes FAILED with the reason, instead of being picked up at every restart. Another job
# submitted behind it still runs. A server cap below a job's own /limits applies to it: a job
# whose estimate exceeds the server's --max-job-memory is answered 400 naming the field.
set -euo pipefail
TUNER=$1
SRC=$2
. "$SRC/tests/cli/serve_lib.bash"  # sets tmp; on exit kills the server, removes tmp
"$PY" - "$SRC/tests/cli/serve_job.json" "$tmp" <<'PY'
import json, sys
base = json.load(open(sys.argv[1]))
json.dump(dict(base, name="long", budget={"evaluations": 20000}), open(sys.argv[2] + "/long.json", "w"))
json.dump(dict(base, name="short", budget={"evaluations": 20}), open(sys.argv[2] + "/short.json", "w"))
json.dump(dict(base, name="wide", scenarios=[{"name": "s%d" % i} for i in range(400)]),
          open(sys.argv[2] + "/wide.json", "w"))
PY
id_of() { body_of "$1" | json_get 'j["id"]'; }
start_server "$tmp/s1.log" --db "$tmp/jobs.db" --data "$tmp/data" --workers 1 --max-attempts 2
long=$(id_of "$(api POST /jobs --data-binary "@$tmp/long.json")")
short=$(id_of "$(api POST /jobs --data-binary "@$tmp/short.json")")
for round in 1 2; do
  wait_state "$long" RUNNING 30
  sleep 0.3
  kill -9 "$SERVER_PID"
  wait "$SERVER_PID" 2>/dev/null || true
  start_server "$tmp/s$((round + 1)).log" --db "$tmp/jobs.db" --data "$tmp/data" --workers 1 \
    --max-attempts 2
done
wait_state "$short" SUCCEEDED 120
body_of "$(api GET "/jobs/$long")" |
  json_get 'j["state"] == "FAILED" and j["attempts"] == 2 and "started 2 times without finishing" in j["error"]' |
  grep -qx True || { api GET "/jobs/$long"; exit 1; }
stop_server
SERVER_PID=""

start_server "$tmp/s4.log" --db "$tmp/jobs2.db" --data "$tmp/data2" --workers 0 --max-job-memory 256
out=$(api POST /jobs --data-binary "@$tmp/wide.json")
test "$(status_of "$out")" = 400
body_of "$out" | json_get '[i["line"] for i in j["issues"]]' | grep -q "/scenarios: the job needs an estimated .* above /limits/memory_mib = 256 MiB" ||
  { body_of "$out"; exit 1; }
test "$(status_of "$(api POST /jobs --data-binary "@$tmp/short.json")")" = 202
stop_server
SERVER_PID=""
echo "1 passed, 0 failed"
