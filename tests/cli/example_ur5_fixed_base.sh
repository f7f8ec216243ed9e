#!/usr/bin/env bash
# The URDF example (a UR5-like arm on a fixed base, read from jobs/robots/ur5_like.urdf by a
# path relative to the job file) runs as shipped from another working directory and its tuned
# gains pass the deployability checks (example_check.py). The run folder's job.json holds the
# URDF path made absolute, so that the folder validates (and resumes) from anywhere.
set -euo pipefail
TUNER=$(realpath "$1")
SRC=$(realpath "$2")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
"$TUNER" run "$SRC/jobs/examples/ur5-fixed-base.json" --out "$tmp/runs" --json > out.json 2> log ||
  { cat log; exit 1; }
folder=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["run_folder"])' out.json)
python3 "$SRC/tests/cli/example_check.py" "$folder/result.json"
grep -q 'id="verdict"' "$folder/report.html"
python3 - "$folder" "$SRC" <<'PY'
import json, os, sys
folder, src = sys.argv[1], sys.argv[2]
given = json.load(open(f"{folder}/job.json"))["plant"]["urdf"]["file"]
assert given == os.path.join(src, "jobs/robots/ur5_like.urdf"), given
links = json.load(open(f"{folder}/job.resolved.json"))["plant"]["arm"]["links"]
assert [l["name"] for l in links] == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                      "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"], links
# The first joint's frame is the arm frame {0} (the mount); the others keep their URDF origins.
assert "origin" not in links[0] and all("origin" in l for l in links[1:]), links
assert "axis" in links[1] and "after" in links[5] and links[5]["armature"] == 0.05, links
print("job.json holds", given, "; resolved arm:", len(links), "joint frames")
PY
mkdir elsewhere && cd elsewhere && "$TUNER" validate "$folder/job.json"
echo "1 passed, 0 failed"
