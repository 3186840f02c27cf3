#!/usr/bin/env bash
# proxguard kin: JSON shape and hand-checked numbers (iiwa14 stretched upright: flange at
# z = 0.36 + 0.42 + 0.40 + 0.126 = 1.306 m; Jacobian column 1 = z x p = 0 for a point on the
# axis, column 2 = y-axis x (0,0,0.946) -> vx = 0.946); cylinders with --config; bad joints exit 1.
set -euo pipefail
tool=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

"$tool" kin --robot "$src/config/robots/iiwa14.yaml" --joints 0,0,0,0,0,0,0 --json > "$tmp/iiwa.json"
python3 - "$tmp/iiwa.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert len(d["frames"]) == 7 and all(len(f) == 4 and all(len(r) == 4 for r in f) for f in d["frames"])
fl = d["flange"]
assert abs(fl[2][3] - 1.306) < 1e-12 and abs(fl[0][3]) < 1e-12, fl
J = d["jacobian"]
assert len(J) == 6 and all(len(r) == 7 for r in J)
# joint 2 (axis along base -y or +y at q=0, through z=0.36): |vx| = 1.306 - 0.36
assert abs(abs(J[0][1]) - 0.946) < 1e-12, J
assert abs(J[5][0] - 1.0) < 1e-12            # joint 1 axis = base z
assert d["cylinders"] == []
PY

"$tool" kin --config "$src/config/proxguard.yaml" --joints 0,0.4,0,-1.6,0,-0.4292,0 --json > "$tmp/ss.json"
python3 - "$tmp/ss.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
c = d["cylinders"]
assert [x["name"] for x in c] == ["upper_arm", "lower_arm"], c
assert abs(c[0]["radius_m"] - 0.150) < 1e-12 and abs(c[1]["radius_m"] - 0.250) < 1e-12
assert abs(c[0]["length_m"] - 0.32) < 1e-9 and abs(c[1]["length_m"] - 0.40) < 1e-9
# upper-arm axis start = shoulder (frame 2 origin) at z = 0.30 m
assert abs(c[0]["frame"][2][3] - 0.30) < 1e-12
PY

set +e
"$tool" kin --robot "$src/config/robots/ss-arm-1.yaml" --joints 0,0,0 --json > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q -- '--joints 0,0,0: has 3 values' "$tmp/err" || { cat "$tmp/err"; exit 1; }
set +e
"$tool" kin --robot "$src/config/robots/ss-arm-1.yaml" --joints 0,nan,0,0,0,0,0 > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q -- "--joints .*'nan' is not a finite number" "$tmp/err" || { cat "$tmp/err"; exit 1; }
set +e
"$tool" kin --robot "$tmp/missing.yaml" --joints 0 > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q 'missing.yaml: cannot read robot description (No such file or directory)' "$tmp/err" || { cat "$tmp/err"; exit 1; }
set +e
"$tool" kin --joints 0 > /dev/null 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ]
echo "kin: ok"
