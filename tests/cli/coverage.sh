#!/usr/bin/env bash
# proxguard coverage: JSON shape and ranges, a second sensor never lowers the union, the same
# seed gives the same output, a sensors: list is covered sensor by sensor, --png writes a PNG, a
# malformed --add-sensor is a usage error (2).
set -euo pipefail
tool=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cfg=$src/config/proxguard.yaml
"$tool" coverage --config "$cfg" --poses 5 --samples 500 --json > "$tmp/one.json"
"$tool" coverage --config "$cfg" --poses 5 --samples 500 --json > "$tmp/again.json"
cmp -s "$tmp/one.json" "$tmp/again.json" || { echo "same seed, different output"; exit 1; }
"$tool" coverage --config "$cfg" --poses 5 --samples 500 --json \
  --add-sensor -0.8,0.9,1.2,-2.3,0,-2.4 --png "$tmp/map.png" > "$tmp/two.json"
python3 - "$tmp/one.json" "$tmp/two.json" <<'PY'
import json, sys
one, two = (json.load(open(f)) for f in sys.argv[1:3])
assert one["poses"] == 5 and len(one["sensors"]) == 1 and len(two["sensors"]) == 2, (one, two)
assert [c["name"] for c in one["cylinders"]] == ["upper_arm", "lower_arm"], one["cylinders"]
for a, b in zip(one["cylinders"], two["cylinders"]):
    assert 0.0 <= a["min"] <= a["mean"] <= 1.0, a
    assert len(b["per_sensor"]) == 2, b
    # the same points: the first sensor's share is unchanged, the union can only grow
    assert b["per_sensor"][0] == a["mean"], (a, b)
    assert b["mean"] >= a["mean"], (a, b)
    assert b["mean"] >= max(b["per_sensor"]) - 1e-12, b
PY
# the configured sensors of a sensors: list, by name; the front one is proxguard.yaml's sensor
"$tool" coverage --config "$src/config/proxguard-two-sensors.yaml" --poses 5 --samples 500 --json > "$tmp/list.json"
python3 - "$tmp/one.json" "$tmp/list.json" <<'PY'
import json, sys
one, lst = (json.load(open(f)) for f in sys.argv[1:3])
assert [s["name"] for s in lst["sensors"]] == ["front", "side"], lst["sensors"]
for a, b in zip(one["cylinders"], lst["cylinders"]):
    assert b["per_sensor"][0] == a["mean"], (a, b)
    assert b["mean"] >= max(b["per_sensor"]) - 1e-12 and b["mean"] > a["mean"], (a, b)
PY
head -c 8 "$tmp/map.png" | od -An -c | grep -q "P   N   G" || { echo "--png did not write a PNG"; exit 1; }
set +e
"$tool" coverage --config "$cfg" --add-sensor 1,2,3 > /dev/null 2> "$tmp/err"
code=$?
set -e
[ "$code" -eq 2 ] || { echo "malformed --add-sensor: exit $code"; exit 1; }
grep -q "must be x,y,z,roll,pitch,yaw" "$tmp/err" || { echo "no message: $(cat "$tmp/err")"; exit 1; }
echo ok
