#!/usr/bin/env bash
# proxguard calibrate: a synthetic Kinect raw frame of a floor seen from a known pose (written
# here in Python with the paper's camera model and the inverse tan fit) gives back that roll,
# pitch and height; the real TUM office frame gives the floor (when the data is present); bad
# input exits 1 naming the file/argument.
set -euo pipefail
tool=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

# Sensor 1.1 m above the floor, roll = -pi/2 - 0.35 (looking down 20 deg), pitch 0.08.
python3 - "$tmp/floor.pgm" <<'PY'
import math, struct, sys
W, H = 640, 480
roll, pitch, h = -math.pi / 2 - 0.35, 0.08, 1.1
n = (-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll))
tp, ts = math.tan(math.radians(28.5)), math.tan(math.radians(21.5))
out = bytearray(b"P5 640 480 65535\n")
for r in range(H):
    ty = (r - (H - 1) / 2) / (H / 2) * ts
    for c in range(W):
        tx = (c - (W - 1) / 2) / (W / 2) * tp
        dn = n[0] * tx + n[1] * ty + n[2]
        raw = 2047
        if dn < -1e-9:
            z = -h / dn
            v = round((math.atan(z / 0.1236) - 1.1863) * 2842.5)
            if 0 <= v <= 2046: raw = v
        out += struct.pack("<H", raw)
open(sys.argv[1], "wb").write(out)
PY
"$tool" calibrate --depth "$tmp/floor.pgm" --out-png "$tmp/floor.png" > "$tmp/out"
python3 - "$tmp/out" <<'PY'
import math, re, sys
t = open(sys.argv[1]).read()
rpy = [float(v) for v in re.search(r"rpy: \[([^\]]*)\]", t).group(1).split(",")]
xyz = [float(v) for v in re.search(r"xyz: \[([^\]]*)\]", t).group(1).split(",")]
ratio = float(re.search(r"inlier_ratio: ([0-9.]+)", t).group(1))
assert abs(rpy[0] - (-math.pi / 2 - 0.35)) < 0.01, t
assert abs(rpy[1] - 0.08) < 0.01, t
assert abs(xyz[2] - 1.1) < 0.01, t
assert ratio > 0.95, t
PY
[ -s "$tmp/floor.png" ]

tum="${PROXGUARD_DATA:-$src/../shared/data}/frames/tum-office/TUM_depth.png"
if [ -f "$tum" ]; then
  "$tool" calibrate --depth "$tum" --format tum --set sensor.camera.model=pinhole --set sensor.camera.fx=525 \
    --set sensor.camera.fy=525 --set perception.max_depth_m=8 > "$tmp/tum"
  python3 - "$tmp/tum" <<'PY'
import re, sys
t = open(sys.argv[1]).read()
n = [float(v) for v in re.search(r"plane_normal_sensor: \[([^\]]*)\]", t).group(1).split(",")]
assert n[1] < -0.8, t                      # floor: normal up (-y of the optical frame)
assert float(re.search(r"inlier_ratio: ([0-9.]+)", t).group(1)) > 0.2, t
PY
else
  echo "calibrate: TUM frame not found at $tum, real-data part skipped"
fi

set +e
"$tool" calibrate --depth "$tmp/missing.pgm" > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q 'missing.pgm' "$tmp/err" || { cat "$tmp/err"; exit 1; }
set +e
"$tool" calibrate --depth "$tmp/floor.pgm" --threshold-m -1 > /dev/null 2> "$tmp/err"; rc=$?
set -e
# a value its option rejects is a usage error (exit 2) naming the option and the rule
[ "$rc" -eq 2 ] && grep -q -- '--threshold-m.*must be > 0' "$tmp/err" || { cat "$tmp/err"; exit 1; }
set +e
"$tool" calibrate > /dev/null 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ]
echo "calibrate: ok"
