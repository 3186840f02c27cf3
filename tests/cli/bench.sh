#!/usr/bin/env bash
# proxguard bench: JSON array contract for the classify and runtime cases (timings not checked).
set -euo pipefail
tool=$1
"$tool" bench --iterations 1 --repetitions 1 --json | python3 -c '
import json, sys
rows = json.load(sys.stdin)
names = [r["case"] for r in rows]
for n in ["classify-scalar-640", "classify-simd-640", "classify-scalar-320", "classify-simd-320"]:
    assert n in names, names
for r in rows:
    if r["case"].startswith("classify-"):
        assert set(r) == {"case", "iterations", "ns_per_iter", "ns_per_pixel"}, r
    assert r["iterations"] == 1 and r["ns_per_iter"] > 0
    if r["case"].startswith("classify-"):
        assert abs(r["ns_per_pixel"] * 640 * 480 - r["ns_per_iter"]) < 1e-6 * r["ns_per_iter"]
'
"$tool" bench --case classify-simd-320 --iterations 2 --repetitions 1 --json | python3 -c '
import json, sys
rows = json.load(sys.stdin); assert [r["case"] for r in rows] == ["classify-simd-320"], rows'
# The runtime cases (shape only; 1 iteration).
for c in control-step spsc boost-spsc pipeline; do
  "$tool" bench --case "$c" --iterations 1 --repetitions 1 --json | python3 -c '
import json, sys
rows = json.load(sys.stdin)
assert len(rows) == 1, rows
r = rows[0]
assert {"case", "iterations", "ns_per_iter", "ns_per_pixel"} <= set(r), r
assert r["ns_per_iter"] > 0
c = r["case"]
if c == "control-step":
    assert r["ns_per_pixel"] is None and "allocations_per_iter" in r and r["mode"] == "cap", r
elif c in ("spsc", "boost-spsc"):
    assert r["ns_per_pixel"] is None and r["items_per_iter"] > 0 and r["ns_per_item"] > 0, r
else:
    assert c == "pipeline" and r["latency_frames"] >= 1, r
    assert 0 < r["latency_ns_p50"] <= r["latency_ns_p99"] <= r["latency_ns_p999"] <= r["latency_ns_max"], r
'
done
# --interleave with a comma list: one row per case, in table order, marked interleaved; the ring
# rows say whether they ran pinned (and where) or why not.
"$tool" bench --case boost-spsc,spsc,spsc-1t,boost-spsc-1t,classify-simd-640-demo --interleave --iterations 1 \
  --repetitions 2 --json | python3 -c '
import json, sys
rows = json.load(sys.stdin)
assert [r["case"] for r in rows] == ["classify-simd-640-demo", "spsc", "boost-spsc", "spsc-1t", "boost-spsc-1t"], rows
for r in rows:
    assert r["interleaved"] is True and r["ns_per_iter"] > 0, r
    if r["case"] in ("spsc", "boost-spsc"):
        assert ("producer_cpu" in r and r["producer_cpu"] != r["consumer_cpu"]) if r["pinned"] else r["pin_note"], r
    if r["case"].endswith("-1t"):
        assert r["items_per_iter"] == 4096 and r["ns_per_item"] > 0, r
'
if "$tool" bench --case nope --json 2> /dev/null; then echo "unknown case accepted"; exit 1; fi
if "$tool" bench --case spsc,nope --json 2> /dev/null; then echo "unknown case in a list accepted"; exit 1; fi
echo ok
