#!/usr/bin/env bash
# Whole-program tests of `tuner serve` (real server on loopback, curl, real SQLite file):
# submit, poll, fetch result / gains / report; cancel (queued and running); invalid jobs return
# the same pointer errors as `tuner validate`; idempotent resubmission; security (non-loopback
# bind without token refused, 401 on a wrong token, 413 on an oversized body, path-like job
# names and outputs.dir cannot write outside the data folder, one server per database).
set -euo pipefail
TUNER=$1
SRC=$2
. "$SRC/tests/cli/serve_lib.bash"  # sets tmp; on exit kills the server, removes tmp
JOB=$SRC/tests/cli/serve_job.json
passed=0
ok() { passed=$((passed + 1)); echo "ok: $1 (${SECONDS}s)"; }

mkdir "$tmp/cwd"
cd "$tmp/cwd"  # the server's working folder: must stay empty
start_server "$tmp/server.log" --db "$tmp/jobs.db" --data "$tmp/data" --workers 1
api GET /health | head -n -1 | json_get 'j["status"]' | grep -qx ok
ok "health"

# 1. Submit, poll, fetch result, gains and report. The job names a relative outputs.dir, which
# the service ignores: the run folder is <data>/jobs/<id>/, the server's cwd stays empty.
with_dir() { "$PY" -c 'import json,sys; j=json.load(open(sys.argv[1])); j["outputs"]={"dir": sys.argv[2]}; print(json.dumps(j))' "$JOB" "$1"; }
with_dir "outside" > "$tmp/outdir.json"
out=$(api POST /jobs --data-binary "@$tmp/outdir.json" -D "$tmp/h1")
test "$(status_of "$out")" = 202
id=$(body_of "$out" | json_get 'j["id"]')
grep -qi "^Location: /jobs/$id" "$tmp/h1"
wait_state "$id" SUCCEEDED 120
job=$(api GET "/jobs/$id")
test "$(status_of "$job")" = 200
body_of "$job" | json_get 'j["progress"]["evaluations"] == 120 and j["progress"]["iteration"] == 12 and j["progress"]["best_cost"] > 0 and "eta_s" in j["progress"] and j["attempts"] == 1' | grep -qx True
res=$(api GET "/jobs/$id/result")
test "$(status_of "$res")" = 200
body_of "$res" | json_get 'len(j["runs"]) == 1 and j["runs"][0]["summary"]["evaluations"] == 120' | grep -qx True
test -z "$(ls -A "$tmp/cwd")"
test -s "$tmp/data/jobs/$id/result.json"
ok "submit, poll, result (outputs.dir ignored, run folder in the data folder)"
# Gains in every format; JSON equals `tuner export` of the job's run folder.
g=$(api GET "/jobs/$id/gains?format=json")
test "$(status_of "$g")" = 200
diff <(body_of "$g" | json_get 'json.dumps(j["parameters"], sort_keys=True)') \
  <("$TUNER" export "$tmp/data/jobs/$id" --format json | json_get 'json.dumps(j["parameters"], sort_keys=True)')
api GET "/jobs/$id/gains?format=ros2" | grep -c "ros__parameters:" >/dev/null
api GET "/jobs/$id/gains?format=header" | grep -c "static const double" >/dev/null
csv=$(api GET "/jobs/$id/gains?format=csv")
test "$(printf '%s\n' "$csv" | head -n 1)" = "name,value,unit"
test "$(status_of "$(api GET "/jobs/$id/gains?format=pdf")")" = 400
api GET "/jobs/$id/report" | grep -c "<svg" >/dev/null
ok "gains (json = tuner export, ros2, header, csv), report"

# 2. Idempotency: the same key returns the first job; a different body with it is a conflict.
# (A job too long to finish during the test: it is cancelled afterwards.)
"$PY" -c 'import json,sys; j=json.load(open(sys.argv[1])); j["budget"]["evaluations"]=1000000; print(json.dumps(j))' "$JOB" > "$tmp/long.json"
a=$(api POST /jobs -H 'Idempotency-Key: key-1' --data-binary "@$tmp/long.json")
b=$(api POST /jobs -H 'Idempotency-Key: key-1' --data-binary "@$tmp/long.json")
test "$(status_of "$a")" = 202
test "$(status_of "$b")" = 200
ida=$(body_of "$a" | json_get 'j["id"]')
test "$ida" = "$(body_of "$b" | json_get 'j["id"]')"
c=$(api POST /jobs -H 'Idempotency-Key: key-1' --data-binary '{"name": "other"}')
test "$(status_of "$c")" = 409
test "$(api GET /jobs | head -n -1 | json_get 'sum(1 for x in j["jobs"] if x.get("idempotency_key") == "key-1")')" = 1
api DELETE "/jobs/$ida" > /dev/null
wait_state "$ida" CANCELLED 60
ok "idempotent resubmission"

# 3. Invalid jobs: 400 with the lines of `tuner validate` (after its "FILE: " prefix).
bad_jobs=$(ls "$SRC"/tests/jobs/bad/*.json | grep -v '/expected.json$')
"$TUNER" validate $bad_jobs 2> "$tmp/validate.txt" || true
"$PY" - "$BASE" "$tmp/validate.txt" $bad_jobs <<'PY'
import collections, json, sys, urllib.error, urllib.request
base, lines_file, files = sys.argv[1], sys.argv[2], sys.argv[3:]
expected = collections.defaultdict(list)
for line in open(lines_file).read().splitlines():
    f, rest = line.split(": ", 1)
    expected[f].append(rest)
for f in files:
    req = urllib.request.Request(base + "/jobs", data=open(f, "rb").read(), method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        urllib.request.urlopen(req)
        sys.exit(f + ": accepted")
    except urllib.error.HTTPError as e:
        assert e.code == 400, (f, e.code)
        got = [i["line"] for i in json.load(e)["issues"]]
    assert got == expected[f], (f, got, expected[f])
print(len(files), "bad jobs")
PY
test "$(status_of "$(api POST /jobs --data-binary '{"name": 3')")" = 400
# A URDF path outside the service's working directory is refused before any file is read.
for path in /etc/passwd ../robot.urdf; do
  out=$(api POST /jobs --data-binary "{\"plant\": {\"urdf\": {\"file\": \"$path\", \"tip_link\": \"t\"}}}")
  test "$(status_of "$out")" = 400
  grep -q '/plant/urdf/file' <<< "$out"
done
test "$(status_of "$(api GET /jobs?state=DONE)")" = 400
test "$(status_of "$(api GET /jobs/0123456789abcdef0123456789abcdef)")" = 404
ok "invalid jobs give the pointer errors of tuner validate ($(echo "$bad_jobs" | wc -l) bad jobs)"

# 4. Cancel: a long job while RUNNING, a second one while QUEUED behind it.
long=$(api POST /jobs --data-binary "@$tmp/long.json" | head -n -1 | json_get 'j["id"]')
queued=$(api POST /jobs --data-binary "@$tmp/long.json" | head -n -1 | json_get 'j["id"]')
wait_state "$long" RUNNING 60
test "$(api GET "/jobs/$queued" | head -n -1 | json_get 'j["state"]')" = QUEUED
out=$(api DELETE "/jobs/$queued")
test "$(status_of "$out")" = 200
test "$(body_of "$out" | json_get 'j["state"]')" = CANCELLED
out=$(api DELETE "/jobs/$long")
test "$(status_of "$out")" = 202
wait_state "$long" CANCELLED 30
test "$(status_of "$(api DELETE "/jobs/$long")")" = 409
test "$(status_of "$(api GET "/jobs/$long/result")")" = 409
test "$(api GET '/jobs?state=CANCELLED' | head -n -1 | json_get 'j["count"]')" = 3
ok "cancel queued and running jobs"

# 5. Path-like names and absolute output folders are rejected (as by `tuner validate`); ids in
# paths must be 32 hex digits.
out=$(api POST /jobs --data-binary '{"name": "../../escape"}')
test "$(status_of "$out")" = 400
body_of "$out" | json_get '[i["pointer"] for i in j["issues"]]' | grep -q "'/name'"
with_dir "$tmp/outside" > "$tmp/outdir.json"
out=$(api POST /jobs --data-binary "@$tmp/outdir.json")
test "$(status_of "$out")" = 400
body_of "$out" | json_get '[i["pointer"] for i in j["issues"]]' | grep -q "'/outputs/dir'"
test "$(status_of "$(curl -sS -o /dev/null -w '%{http_code}' --path-as-is "$BASE/jobs/../../etc/passwd"; echo)")" = 404
test "$(status_of "$(api GET "/jobs/..%2F..%2Fetc%2Fpasswd/result")")" = 404
ok "path-like names and absolute outputs.dir rejected, no path outside the data folder"

# Bytes that are not UTF-8 in an id or a query: a 4xx whose body is valid UTF-8 JSON.
for path in "/jobs/%ff" "/jobs?state=%ff" "/jobs/%ff/gains?format=%ff" "/jobs/x/gains?format=%ff"; do
  out=$(api GET "$path")
  code=$(status_of "$out")
  test "$code" -ge 400 -a "$code" -lt 500 || { echo "$path: $code"; exit 1; }
  body_of "$out" | "$PY" -c 'import json, sys; json.loads(sys.stdin.buffer.read().decode("utf-8"))["error"]'
done
ok "bytes that are not UTF-8 in ids and queries: 4xx with a UTF-8 JSON body"

# 6. One server per database.
set +e
"$TUNER" serve --db "$tmp/jobs.db" --port 0 2> "$tmp/second.log"
code=$?
set -e
test "$code" -eq 2
grep -q "another tuner serve uses this database" "$tmp/second.log"
stop_server
ok "second server on the same database refused; clean stop"

# 7. Security: non-loopback bind without a token, tokens, body size.
set +e
"$TUNER" serve --db "$tmp/open.db" --host 0.0.0.0 --port 0 2> "$tmp/open.log"
code=$?
set -e
test "$code" -eq 2
grep -q "non-loopback address without --token" "$tmp/open.log"
test ! -e "$tmp/open.db"
set +e
"$TUNER" serve --db "$tmp/open.db" --host 127.example.com --port 0 2> "$tmp/open.log"
code=$?
set -e
test "$code" -eq 2
start_server "$tmp/secure.log" --db "$tmp/secure.db" --workers 0 --token s3cret --max-body 4096
test "$(status_of "$(api GET /health)")" = 401
test "$(status_of "$(api GET /health -H 'Authorization: Bearer wrong')")" = 401
test "$(status_of "$(api GET /jobs -H 'Authorization: Bearer s3cre')")" = 401
test "$(status_of "$(api GET /health -H 'Authorization: Bearer s3cret')")" = 200
"$PY" -c 'import json; print(json.dumps({"name": "big", "description": "x" * 10000}))' > "$tmp/big.json"
test "$(status_of "$(api POST /jobs -H 'Authorization: Bearer s3cret' --data-binary "@$tmp/big.json")")" = 413
test "$(status_of "$(api POST /jobs -H 'Authorization: Bearer s3cret' --data-binary "@$JOB")")" = 202
stop_server
SERVER_PID=""
ok "non-loopback without token refused, 401 on wrong token, 413 on oversized body"
echo "$passed passed, 0 failed"
