#!/usr/bin/env bash
# proxguard bench: JSON array contract for the four classify cases (timings not checked).
set -euo pipefail
tool=$1
"$tool" bench --iterations 1 --repetitions 1 --json | python3 -c '
import json, sys
rows = json.load(sys.stdin)
names = [r["case"] for r in rows]
for n in ["classify-scalar-640", "classify-simd-640", "classify-scalar-320", "classify-simd-320"]:
    assert n in names, names
for r in rows:
    assert set(r) == {"case", "iterations", "ns_per_iter", "ns_per_pixel"}, r
    assert r["iterations"] == 1 and r["ns_per_iter"] > 0
    if r["case"].startswith("classify-"):
        assert abs(r["ns_per_pixel"] * 640 * 480 - r["ns_per_iter"]) < 1e-6 * r["ns_per_iter"]
'
"$tool" bench --case classify-simd-320 --iterations 2 --repetitions 1 --json | python3 -c '
import json, sys
rows = json.load(sys.stdin); assert [r["case"] for r in rows] == ["classify-simd-320"], rows'
if "$tool" bench --case nope --json 2> /dev/null; then echo "unknown case accepted"; exit 1; fi
echo ok
