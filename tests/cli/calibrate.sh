#!/usr/bin/env bash
# proxguard calibrate: a synthetic Kinect raw frame of a floor seen from a known pose (written
# here in Python with the paper's camera model and the inverse tan fit) gives back that roll,
# pitch and height, also for a named sensor of a sensors: list (--sensor); the real TUM office frame gives the floor (when the data is present); bad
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

# The same frame as the side sensor of a sensors: list (--sensor): that sensor's camera, its
# configured x, y and yaw kept, the pose printed under its keys; an unknown name exits 1 naming
# the configured ones.
cat > "$tmp/two.yaml" <<YAML
robot: {description: $src/config/robots/ss-arm-1.yaml}
sensors:
  - {name: front, source: sim, pose: {xyz: [1.6, 0, 0.9], rpy: [-1.7862, 0, 1.5708]}}
  - {name: side, source: freenect, pose: {xyz: [0.3, 1.2, 0.8], rpy: [-1.9, 0.05, 0.5]}}
YAML
"$tool" calibrate --config "$tmp/two.yaml" --sensor side --depth "$tmp/floor.pgm" > "$tmp/out"
python3 - "$tmp/out" <<'PY'
import math, re, sys
t = open(sys.argv[1]).read()
assert "\n  sensor: side\n" in t, t
xyz = [float(v) for v in re.search(r"^sensors\.side\.pose\.xyz: \[([^\]]*)\]$", t, re.M).group(1).split(",")]
rpy = [float(v) for v in re.search(r"^sensors\.side\.pose\.rpy: \[([^\]]*)\]$", t, re.M).group(1).split(",")]
assert abs(xyz[0] - 0.3) < 1e-9 and abs(xyz[1] - 1.2) < 1e-9 and abs(xyz[2] - 1.1) < 0.01, t
assert abs(rpy[0] - (-math.pi / 2 - 0.35)) < 0.01 and abs(rpy[1] - 0.08) < 0.01 and rpy[2] == 0.5, t
assert "sensor:\n  pose:" not in t, t
PY
set +e
"$tool" calibrate --config "$tmp/two.yaml" --sensor top --depth "$tmp/floor.pgm" > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qF -- "--sensor top: no such sensor in the configuration (it has: front, side)" "$tmp/err" \
  || { echo "unknown --sensor: exit $rc"; cat "$tmp/err"; exit 1; }

# The same floor in the left 30% of the columns only, the rest random depths (no plane): about
# 20% of the valid points are inliers. Refused (exit 1, nothing on stdout, the fraction and the rule on
# stderr) unless --force, which prints the pose with the warning.
python3 - "$tmp/floor.pgm" "$tmp/partial.pgm" <<'PY'
import random, struct, sys
W, H = 640, 480
data = open(sys.argv[1], "rb").read()
header = b"P5 640 480 65535\n"
samples = list(struct.unpack("<%dH" % (W * H), data[len(header):]))
rng = random.Random(5)
for r in range(H):
    for c in range(W):
        i = r * W + c
        if c >= W * 3 // 10 or samples[i] == 2047:
            samples[i] = rng.randint(700, 1000)  # 1.0 .. 2.7 m, no structure
open(sys.argv[2], "wb").write(header + struct.pack("<%dH" % (W * H), *samples))
PY
set +e
"$tool" calibrate --depth "$tmp/partial.pgm" > "$tmp/out" 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "partial floor: exit $rc, expected 1"; cat "$tmp/out" "$tmp/err"; exit 1; }
[ ! -s "$tmp/out" ] || { echo "partial floor: refused but printed a pose"; cat "$tmp/out"; exit 1; }
grep -q 'partial.pgm: the plane holds [0-9]*\.[0-9]% of the .* below --min-inlier-ratio 0.50.*refusing.*--force' \
  "$tmp/err" || { cat "$tmp/err"; exit 1; }
"$tool" calibrate --depth "$tmp/partial.pgm" --force > "$tmp/out" 2> "$tmp/err"
grep -q 'printing it anyway (--force)' "$tmp/err" || { cat "$tmp/err"; exit 1; }
python3 - "$tmp/out" <<'PY'
import math, re, sys
t = open(sys.argv[1]).read()
ratio = float(re.search(r"inlier_ratio: ([0-9.]+)", t).group(1))
assert 0.1 < ratio < 0.3, t
rpy = [float(v) for v in re.search(r"rpy: \[([^\]]*)\]", t).group(1).split(",")]
assert abs(rpy[0] - (-math.pi / 2 - 0.35)) < 0.02, t  # still the floor
PY
# --min-inlier-ratio 0.1 accepts it without --force
"$tool" calibrate --depth "$tmp/partial.pgm" --min-inlier-ratio 0.1 > "$tmp/out" 2> "$tmp/err"
[ ! -s "$tmp/err" ] || { cat "$tmp/err"; exit 1; }

tum="${PROXGUARD_DATA:-$src/../shared/data}/frames/tum-office/TUM_depth.png"
if [ -f "$tum" ]; then
  # An office view: the floor is about 23% of the valid points, below the default 0.5, so the
  # default refuses it and an explicit --min-inlier-ratio 0.2 accepts it.
  tum_args=(calibrate --depth "$tum" --format tum --set sensor.camera.model=pinhole --set sensor.camera.fx=525
    --set sensor.camera.fy=525 --set perception.max_depth_m=8)
  set +e
  "$tool" "${tum_args[@]}" > /dev/null 2> "$tmp/err"; rc=$?
  set -e
  [ "$rc" -eq 1 ] && grep -q 'below --min-inlier-ratio 0.50' "$tmp/err" || { cat "$tmp/err"; exit 1; }
  "$tool" "${tum_args[@]}" --min-inlier-ratio 0.2 > "$tmp/tum"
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
