#!/usr/bin/env bash
# Whole-program test of `tuner simulate`: the quick-start job runs, the trace has the
# documented header, and bad input exits 2 naming each field without writing a trace.
set -euo pipefail
TUNER=$1
SRC=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$TUNER" simulate "$SRC/tests/cli/open_loop.json" --trace "$tmp/trace.csv" --json > "$tmp/out.json"
grep -q '"finite": true' "$tmp/out.json"
head -n 1 "$tmp/trace.csv" | grep -qx 'time_s,x_m,y_m,phi_rad,theta_R_rad,theta_L_rad,q1_rad,q2_rad,q3_rad,theta_R_dot_rad_s,theta_L_dot_rad_s,q1_dot_rad_s,q2_dot_rad_s,q3_dot_rad_s,tau_R_Nm,tau_L_Nm,tau_1_Nm,tau_2_Nm,tau_3_Nm'
test "$(wc -l < "$tmp/trace.csv")" -eq 2002

cat > "$tmp/bad.json" <<'JSON'
{"plant": {"base": {"wheel_radius": 0, "colour": "red"}}, "simulation": {"dt": -1}}
JSON
set +e
"$TUNER" simulate "$tmp/bad.json" --trace "$tmp/bad.csv" 2> "$tmp/err.txt"
code=$?
set -e
test "$code" -eq 2
grep -q "bad.json: /plant/base/wheel_radius: must be" "$tmp/err.txt"
grep -q "bad.json: /plant/base/colour: unknown field" "$tmp/err.txt"
grep -q "bad.json: /simulation/dt: must be" "$tmp/err.txt"
test ! -e "$tmp/bad.csv"

echo '{ not json' > "$tmp/broken.json"
set +e
"$TUNER" simulate "$tmp/broken.json" 2> "$tmp/err2.txt"
code=$?
set -e
test "$code" -eq 2
grep -q "malformed JSON" "$tmp/err2.txt"

# Closed-loop options on an open-loop job: exit 2 naming the controller type.
set +e
"$TUNER" simulate "$SRC/tests/cli/open_loop.json" --seed 3 2> "$tmp/err3.txt" > /dev/null
code=$?
set -e
test "$code" -eq 2
grep -q "open_loop.json: /controller/type: --gains, --scenario and --seed need a closed-loop" "$tmp/err3.txt"
echo "1 passed, 0 failed"
