# Helpers of the `tuner serve` whole-program tests (sourced; not a test itself).
# Needs TUNER (the binary). Makes the scratch folder $tmp; on exit, kills a server still
# running ($SERVER_PID) and removes $tmp.
tmp=$(mktemp -d)
cleanup() {
  [ -n "${SERVER_PID:-}" ] && kill -9 "$SERVER_PID" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

# The interpreter itself, not a version-manager shim (a pyenv shim costs ~1 s per start on a
# loaded machine).
PY=$(python3 -c 'import sys; print(sys.executable)')

# start_server LOG ARGS...: starts `tuner serve --port 0 ARGS...` in the background, waits for
# its "listening on" line and sets SERVER_PID and BASE (http://127.0.0.1:PORT).
start_server() {
  local log=$1
  shift
  "$TUNER" serve --port 0 "$@" 2> "$log" &
  SERVER_PID=$!
  local line=""
  for _ in $(seq 1 200); do
    line=$(grep -m1 -o 'listening on http://[^ ]*' "$log" 2>/dev/null || true)
    [ -n "$line" ] && break
    kill -0 "$SERVER_PID" 2>/dev/null || { echo "server exited:"; cat "$log"; return 1; }
    sleep 0.05
  done
  [ -n "$line" ] || { echo "server did not start:"; cat "$log"; return 1; }
  BASE=${line#listening on }
}

# stop_server: SIGTERM and wait (exit status 0 expected).
stop_server() {
  kill -TERM "$SERVER_PID"
  wait "$SERVER_PID"
}

# api METHOD PATH [curl args...]: prints the body, then a last line with the HTTP status.
# Bodies are sent as application/json (cpp-httplib caps form-encoded bodies, curl's default
# type for --data, at 8 KiB).
api() {
  local method=$1 path=$2
  shift 2
  curl -sS -X "$method" -H 'Content-Type: application/json' -w '\n%{http_code}' "$@" "$BASE$path"
}

# status_of OUTPUT / body_of OUTPUT: split what api printed.
status_of() { printf '%s\n' "$1" | tail -n 1; }
body_of() { printf '%s\n' "$1" | sed '$d'; }

# json_get EXPR: evaluates a Python expression on the JSON document `j` read from stdin.
json_get() { "$PY" -c 'import json,sys; j=json.load(sys.stdin); print(eval(sys.argv[1]))' "$1"; }

AUTH=()
# wait_state ID STATE [SECONDS]: polls GET /jobs/ID until its state is STATE.
wait_state() {
  local id=$1 want=$2 limit=${3:-120} state=""
  for _ in $(seq 1 $((limit * 10))); do
    state=$(curl -sS "${AUTH[@]}" "$BASE/jobs/$id" | sed -n 's/^  "state": "\([A-Z]*\)",*$/\1/p')
    [ "$state" = "$want" ] && return 0
    case "$state" in SUCCEEDED | FAILED | CANCELLED)
      echo "job $id ended $state, expected $want"
      curl -sS "${AUTH[@]}" "$BASE/jobs/$id"
      return 1
      ;;
    esac
    sleep 0.1
  done
  echo "job $id still $state after ${limit}s, expected $want"
  return 1
}
