#!/usr/bin/env bash
# proxguard simulate --monte-carlo: JSON shape, determinism (same seed -> same output),
# different seeds differ, every trial runs for the five baselines (or those of --baselines), the
# contact-hardness fields and their aggregate.
set -euo pipefail
tool=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run() {
  "$tool" simulate --monte-carlo 1 --seed "$1" --config "$src/config/proxguard.yaml" \
    --scenario "$src/config/scenarios/paper-demo.yaml" --fast --json
}
run 5 > "$tmp/a.json"
run 5 > "$tmp/b.json"
run 6 > "$tmp/c.json"
cmp -s "$tmp/a.json" "$tmp/b.json" || { echo "same seed, different output"; exit 1; }
if cmp -s "$tmp/a.json" "$tmp/c.json"; then echo "different seeds, same output"; exit 1; fi
python3 - "$tmp/a.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
M, G = (1 << 64) - 1, 0x9E3779B97F4A7C15
def mix(z):  # SplitMix64's output function (monte_carlo_stream, lib/src/sim/monte_carlo.cpp)
    z &= M
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
    return z ^ (z >> 31)
def stream(seed, trial, redraw):
    return mix(mix(mix(seed + G) ^ ((trial + 2 * G) & M)) ^ ((redraw + 3 * G) & M))
assert {"trials", "aggregate"} <= set(d) <= {"trials", "aggregate", "study"}, d.keys()
assert "ranges" in d.get("study", {"ranges": "default"}), d.get("study")
single = {"collisions", "min_clearance_m", "max_tilt_deg", "return_error_deg", "vsj_alignment_deg_p50",
          "cap_frames", "frames"}
BASELINES = ("none", "repulsive", "full", "ssm", "full+ssm")
assert len(d["trials"]) == 5, len(d["trials"])
for r in d["trials"]:
    assert single <= set(r), r
    # returned_s: null exactly when the arm is not back within 1 deg at the end
    assert "returned_s" in r and (r["returned_s"] is None) == (r["return_error_deg"] > 1.0), r
    for k in ["trial", "seed", "baseline", "shape", "size_m", "target_m", "start_m", "speed_m_per_s",
              "dwell_s", "noise_m", "approach_azimuth_deg", "approach_elevation_deg"]:
        assert k in r, k
    assert r["seed"] == stream(5, r["trial"], r["redraw"]), (r["seed"], r["trial"], r["redraw"])
    assert r["body_region"] in ("hand", "forearm", "upper_arm", "chest", "head"), r["body_region"]
    # a contact record exactly when the run collided, of the trial's body region
    assert (r["contact"] is None) == (r["collisions"] == 0), r
    if r["contact"] is not None:
        c = r["contact"]
        assert c["body_region"] == r["body_region"], c
        # the shipped SS-Arm I has inertias: every energy is known
        assert c["energy_j"] is not None and c["within_limit"] == (c["energy_j"] <= c["energy_limit_j"]), c
        assert c["rigid"] == (c["robot_mass_kg"] is None), c
        if c["energy_j"] is not None:
            v = max(c["normal_speed_m_s"], 0.0)
            assert abs(c["energy_j"] - 0.5 * c["reduced_mass_kg"] * v * v) <= 1e-12 * (1 + c["energy_j"]), c
assert sorted((r["trial"], r["baseline"]) for r in d["trials"]) == \
    sorted((t, b) for t in (0,) for b in BASELINES)
# identical trials for every baseline
for t in (0,):
    ps = {json.dumps([r["shape"], r["size_m"], r["start_m"], r["target_m"], r["speed_m_per_s"]])
          for r in d["trials"] if r["trial"] == t}
    assert len(ps) == 1, ps
assert set(d["aggregate"]) == set(BASELINES)
for b, a in d["aggregate"].items():
    assert single <= set(a) and "collision_rate" in a, a
    rs = [r for r in d["trials"] if r["baseline"] == b]
    assert a["collision_rate"] == sum(r["collisions"] > 0 for r in rs) / len(rs)
    assert a["min_clearance_m"] == min(r["min_clearance_m"] for r in rs)
    assert a["max_tilt_deg"] == max(r["max_tilt_deg"] for r in rs)
    assert a["frames"] == sum(r["frames"] for r in rs)
    contacts = [r["contact"] for r in rs if r["contact"] is not None]
    assert a["contacts"] == len(contacts), (a, contacts)
    assert a["contacts_with_energy"] == sum(c["energy_j"] is not None for c in contacts)
    assert a["contacts_within_limit"] == sum(c["within_limit"] is True for c in contacts)
    energies = [c["energy_j"] for c in contacts if c["energy_j"] is not None]
    assert a["energy_j_max"] == (max(energies) if energies else None), a
# without avoidance the designed trials hit the arm
assert d["aggregate"]["none"]["collision_rate"] > 0
PY
if "$tool" simulate --monte-carlo 0 --seed 1 --json 2> /dev/null; then echo "N = 0 accepted"; exit 1; fi
# --baselines: none always runs first, then the listed ones in their order
"$tool" simulate --monte-carlo 1 --seed 5 --baselines full+ssm,repulsive --config "$src/config/proxguard.yaml" \
  --scenario "$src/config/scenarios/paper-demo.yaml" --fast --json > "$tmp/sub.json"
python3 - "$tmp/sub.json" "$tmp/a.json" <<'PY'
import json, sys
sub, full = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert [r["baseline"] for r in sub["trials"]] == ["none", "full+ssm", "repulsive"], sub["trials"]
for r in sub["trials"]:
    same = [x for x in full["trials"] if x["baseline"] == r["baseline"]]
    assert same == [r], (r["baseline"], "differs from the five-baseline study")
PY
if "$tool" simulate --monte-carlo 1 --baselines full,fast --json 2> "$tmp/err"; then echo "fast accepted"; exit 1; fi
grep -q "unknown baseline 'fast'" "$tmp/err" || { echo "no baseline error: $(cat "$tmp/err")"; exit 1; }
echo ok

# --trial K reproduces trial K of the study for one baseline: the same record as in the study.
"$tool" simulate --monte-carlo 1 --seed 5 --trial 0 --baseline full --config "$src/config/proxguard.yaml" \
  --scenario "$src/config/scenarios/paper-demo.yaml" --fast --json > "$tmp/t.json"
python3 - "$tmp/a.json" "$tmp/t.json" <<'PY'
import json, sys
study = json.load(open(sys.argv[1]))
single = json.load(open(sys.argv[2]))
want = [r for r in study["trials"] if r["trial"] == 0 and r["baseline"] == "full"]
assert len(want) == 1, want
for k, v in single.items():
    assert k in want[0], ("--trial record has a key the study's lacks", k)
    assert want[0][k] == v, (k, want[0][k], v)
PY
