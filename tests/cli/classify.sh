#!/usr/bin/env bash
# proxguard classify: JSON contract, PNG and PLY outputs (one vertex per pixel, row-major,
# after decimation), scalar == simd on a real frame, bad inputs exit 1 naming the file/argument.
set -euo pipefail
tool=$1; src=$2
data=${PROXGUARD_DATA:-$src/../shared/data}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cfg=$src/config/proxguard.yaml
q=0,0.5,0,1.0,0,0,0

# Use the real
# OpenISS frame when present, else a hand-made fakenect PGM (all 'no reading' but one block).
frame=$(ls "$data"/kinect/openiss-table/d-*.pgm 2>/dev/null | head -1 || true)
if [ -z "$frame" ]; then
  frame=$tmp/frame.pgm
  python3 - "$frame" <<'PY'
import struct, sys
w, h = 640, 480
px = [2047] * (w * h)
for r in range(200, 280):
    for c in range(300, 340):
        px[r * w + c] = 800
open(sys.argv[1], "wb").write(b"P5 640 480 65535\n" + struct.pack("<%dH" % (w * h), *px))
PY
fi

for impl in simd scalar; do
  "$tool" classify --config "$cfg" --depth "$frame" --joints $q --impl $impl --json \
    --out-png "$tmp/$impl.png" --out-ply "$tmp/$impl.ply" > "$tmp/$impl.json"
done
python3 - "$tmp" <<'PY'
import json, math, struct, sys
tmp = sys.argv[1]
a = json.load(open(f"{tmp}/simd.json")); b = json.load(open(f"{tmp}/scalar.json"))
for key in ["width", "height", "valid", "counts", "cylinders", "elapsed_us"]:
    assert key in a, key
assert (a["width"], a["height"]) == (320, 240), a          # perception.decimate defaults to true
c = a["counts"]
assert sum(c[k] for k in ["ignored", "manipulator", "obstacle", "invalid"]) == 320 * 240, c
assert a["valid"] == c["ignored"] + c["manipulator"] + c["obstacle"]
assert a["counts"] == b["counts"] and a["valid"] == b["valid"]
assert [x["name"] for x in a["cylinders"]] == ["upper_arm", "lower_arm"]
for x, y in zip(a["cylinders"], b["cylinders"]):
    assert x["manipulator"] == y["manipulator"] and x["obstacle"] == y["obstacle"]
    assert x["min_distance_m"] == y["min_distance_m"]
    assert len(x["force"]) == 3
    scale = max(1e-30, max(abs(v) for v in y["force"]))
    assert all(abs(p - q) <= 1e-4 * scale for p, q in zip(x["force"], y["force"])), (x, y)
# PLY: binary little-endian, 76800 vertices of float x y z, uchar label, uchar cylinder.
data = open(f"{tmp}/simd.ply", "rb").read()
head, body = data.split(b"end_header\n", 1)
assert b"format binary_little_endian 1.0" in head and b"element vertex 76800" in head
assert len(body) == 76800 * 14, len(body)
labels = [0, 0, 0, 0]
for i in range(76800):
    x, y, z, lab, cyl = struct.unpack_from("<fffBB", body, 14 * i)
    labels[lab] += 1
    assert (lab == 3) == math.isnan(x)
    assert cyl == 255 or (lab in (1, 2) and cyl < 2) or (lab == 1 and cyl == 254)  # 254: the self-filter
assert labels == [c["ignored"], c["manipulator"], c["obstacle"], c["invalid"]], labels
assert open(f"{tmp}/simd.png", "rb").read(8) == b"\x89PNG\r\n\x1a\n"
assert open(f"{tmp}/simd.ply", "rb").read() == open(f"{tmp}/scalar.ply", "rb").read()
PY

expect_fail() {  # expect exit 1 and a message containing $1
  local needle=$1; shift
  local rc=0
  "$@" > "$tmp/out" 2> "$tmp/err" || rc=$?
  [ $rc -eq 1 ] || { echo "exit $rc for: $*"; cat "$tmp/err"; exit 1; }
  grep -q -- "$needle" "$tmp/err" || { echo "message lacks '$needle':"; cat "$tmp/err"; exit 1; }
}
head -c 1000 "$frame" > "$tmp/trunc.pgm"
expect_fail "trunc.pgm" "$tool" classify --config "$cfg" --depth "$tmp/trunc.pgm" --joints $q
printf 'hello' > "$tmp/x.dat"
expect_fail "unknown depth file" "$tool" classify --config "$cfg" --depth "$tmp/x.dat" --joints $q
rc=0; "$tool" classify --config "$cfg" --depth "$frame" --joints $q --format jpeg > /dev/null 2> "$tmp/err" || rc=$?
# an unknown --format is a usage error (exit 2) naming the option and the known formats
[ $rc -eq 2 ] && grep -q -- "--format jpeg: unknown depth format" "$tmp/err" || { echo "exit $rc"; cat "$tmp/err"; exit 1; }
expect_fail "7 joints" "$tool" classify --config "$cfg" --depth "$frame" --joints 0,0,0
expect_fail "--joints" "$tool" classify --config "$cfg" --depth "$frame" --joints 0,0,0,nan,0,0,0
expect_fail "sensor.pose" "$tool" classify --config "$cfg" --depth "$frame" --joints $q --set 'sensor.pose.xyz=[.nan,0,0]'
python3 -c "open('$tmp/small.pgm','wb').write(b'P5 4 2 65535\n' + bytes(16))"
expect_fail "small.pgm" "$tool" classify --config "$cfg" --depth "$tmp/small.pgm" --joints $q
echo ok
