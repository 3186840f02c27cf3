#!/usr/bin/env bash
# proxguard kin: JSON shape and hand-checked numbers (iiwa14 stretched upright: flange at
# z = 0.36 + 0.42 + 0.40 + 0.126 = 1.306 m; Jacobian column 1 = z x p = 0 for a point on the
# axis, column 2 = y-axis x (0,0,0.946) -> vx = 0.946); cylinders; bad joints exit 1; a URDF
# written here (frames by link name, --describe); the iiwa URDF of PROXGUARD_DATA when present.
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
assert [c["name"] for c in d["cylinders"]] == ["upper_arm", "lower_arm"], d["cylinders"]
assert list(d["links"]) == ["base"] + ["link%d" % i for i in range(1, 8)], d["links"]
PY

# A two-joint URDF: base -> (revolute z, 0.5 m up) l1 -> (revolute y, 1 m along x, then fixed
# 0.25 m) tool. At q = (pi/2, 0) the tool is at (0, 1.25, 0.5).
cat > "$tmp/arm.urdf" <<'XML'
<robot name="two">
  <link name="base"/>
  <link name="l1"><collision><origin xyz="0.5 0 0"/><geometry><box size="1 0.1 0.1"/></geometry></collision></link>
  <link name="l2"><collision><geometry><cylinder radius="0.05" length="0.5"/></geometry></collision></link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 0 1"/><limit effort="1" lower="-3" upper="3" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 1 0"/><limit effort="1" lower="-2" upper="2" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.25 0 0"/></joint>
</robot>
XML
"$tool" kin --robot "$tmp/arm.urdf" --joints 1.5707963267948966,0 --json > "$tmp/arm.json"
python3 - "$tmp/arm.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert list(d["links"]) == ["base", "l1", "l2", "tool"], d["links"]
t = d["links"]["tool"]
assert abs(t[0][3]) < 1e-12 and abs(t[1][3] - 1.25) < 1e-12 and abs(t[2][3] - 0.5) < 1e-12, t
assert d["flange"] == t
J = d["jacobian"]
assert abs(J[0][0] + 1.25) < 1e-12, J   # z x (0, 1.25, 0) = (-1.25, 0, 0)
assert len(d["cylinders"]) == 1 and d["cylinders"][0]["name"] == "arm", d["cylinders"]
PY
"$tool" kin --robot "$tmp/arm.urdf" --describe > "$tmp/describe.txt"
grep -q '^robot two (2 joints, urdf)' "$tmp/describe.txt" || { cat "$tmp/describe.txt"; exit 1; }
grep -q '^  2 j2 *revolute *position \[-2.0000,  2.0000\] velocity 1.0000 acceleration 5.0000' "$tmp/describe.txt" \
  || { cat "$tmp/describe.txt"; exit 1; }
grep -q '^   1 link 2 l2 .*radius 0.0500 m' "$tmp/describe.txt" || { cat "$tmp/describe.txt"; exit 1; }
grep -q '^preparatory: none' "$tmp/describe.txt" || { cat "$tmp/describe.txt"; exit 1; }
"$tool" kin --robot "$tmp/arm.urdf" --describe --json | python3 -c '
import json, sys
d = json.load(sys.stdin)
assert [l["name"] for l in d["links"]] == ["base", "l1", "l2", "tool"]
assert [j["type"] for j in d["joints"]] == ["revolute", "revolute"] and d["vsj_joint"] is None
assert len(d["bodies"]) == 2 and abs(d["bodies"][1]["radius_m"] - 0.05) < 1e-12'
set +e
"$tool" kin --robot "$tmp/arm.urdf" --describe --joints 0,0 > /dev/null 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ]

iiwa="${PROXGUARD_DATA:-$src/../shared/data}/robots/kuka-iiwa/model.urdf"
if [ -f "$iiwa" ]; then
  "$tool" kin --robot "$iiwa" --joints 0,0,0,0,0,0,0 --json > "$tmp/iiwa-urdf.json"
  python3 - "$tmp/iiwa-urdf.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
# Upright: link 7 at 0.36 + 0.42 + 0.40 + 0.081 = 1.261 m (the DH flange is 0.045 m further).
assert abs(d["flange"][2][3] - 1.261) < 1e-9, d["flange"]
assert list(d["links"])[0] == "lbr_iiwa_link_0" and len(d["links"]) == 8
PY
  "$tool" kin --robot "$iiwa" --describe | grep -q '^  7 lbr_iiwa_joint_7'
fi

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
