#!/usr/bin/env bash
# proxguardctl contract against the real proxguardd (sim source) connected to the real
# proxguard-pxi-sim: every command's exit code and output, rejected values and a rejected reload
# (exit 1 with the rule on stderr), usage errors (2), an unreachable daemon (3), and a peer
# outside the control group refused changing requests (as root, via setpriv to nobody).
# More (documented examples against real replies, audit, watch across a restart, idle clients,
# snapshot targets, shutdown order): tests/integration/control_socket_test.cpp.
set -euo pipefail
src=$2
bin=$3
ctl=$bin/tools/proxguardctl
tmp=$(mktemp -d)
sock=$tmp/control.sock
sim_pid= daemon_pid=
cleanup() {
  [ -n "$daemon_pid" ] && kill "$daemon_pid" 2>/dev/null
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null
  wait 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  [ -f "$tmp/err" ] && cat "$tmp/err"
  echo "--- daemon log"; tail -n 30 "$tmp/daemon.log" 2>/dev/null || true
  exit 1
}

# The checkout's config with absolute robot and scenario paths, so that a copy can be edited.
sed -e "s#description: robots/#description: $src/config/robots/#" \
    -e "s#scenario: scenarios/#scenario: $src/config/scenarios/#" "$src/config/proxguard.yaml" > "$tmp/proxguard.yaml"
"$bin/tools/proxguard-pxi-sim" --config "$tmp/proxguard.yaml" --listen-port 0 --port-file "$tmp/port" \
  > "$tmp/sim.log" 2>&1 &
sim_pid=$!
for _ in $(seq 200); do [ -s "$tmp/port" ] && break; sleep 0.05; done
[ -s "$tmp/port" ] || fail "proxguard-pxi-sim did not start"
"$bin/daemon/proxguardd" --config "$tmp/proxguard.yaml" --set realtime.policy=warn --set "control.socket=$sock" \
  --set "link.pxi.port=$(cat "$tmp/port")" --set sensor.sim.loop=true > "$tmp/daemon.log" 2>&1 &
daemon_pid=$!
for _ in $(seq 400); do
  "$ctl" --socket "$sock" status > "$tmp/out" 2>/dev/null && ! grep -q '^mode: *starting' "$tmp/out" && break
  sleep 0.05
done
grep -q '^mode: *\(normal\|cap\|hold\)' "$tmp/out" || fail "proxguardd did not start"

# expect RC CMD...: run proxguardctl, output in $tmp/out and $tmp/err
expect() {
  local want=$1; shift
  set +e; "$ctl" --socket "$sock" "$@" > "$tmp/out" 2> "$tmp/err"; local rc=$?; set -e
  [ "$rc" -eq "$want" ] || { cat "$tmp/out"; fail "proxguardctl $* exited $rc, expected $want"; }
}

expect 0 status
grep -q '^mode: *\(normal\|cap\|hold (.*)\)   uptime' "$tmp/out" || fail "status: no mode line"
grep -q '^sensor: *sim, connected, [0-9.]* fps$' "$tmp/out" || fail "status sensor"
grep -q '^latency: *p50 [0-9]* us, p99 [0-9]* us, p99.9 [0-9]* us, max [0-9]* us$' "$tmp/out" || fail "status latency"
grep -q "^  controlled->sent  *p50 [0-9]* us, p99 [0-9]* us, max [0-9]* us$" "$tmp/out" || fail "status per-hop latency"
grep -q '^tracking: *error [0-9.]* rad (max [0-9.]* rad), [0-9]* faults$' "$tmp/out" || fail "status tracking"
grep -qx 'recording:   off' "$tmp/out" || fail "status recording"
grep -qx "override:    control.socket = $sock (--set on the command line)" "$tmp/out" || fail "status overrides"

expect 0 status --json
python3 - "$tmp/out" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert set(s) == {"mode", "hold_reason", "uptime_s", "frames", "deadline", "latency_us", "sensor", "link",
                  "params", "params_version", "obstacle_points", "hidden_points", "min_distance_m", "joints", "threads",
                  "tracking", "recording", "overrides", "cap_entries", "constraint_failures", "link_detail",
                  "source_detail", "state", "ssm", "sensors", "fusion"}, sorted(s)
assert [x["name"] for x in s["sensors"]] == ["main"] and s["sensors"][0]["source"] == "sim", s["sensors"]
assert s["fusion"]["required"] == 1 and [c["name"] for c in s["fusion"]["cylinders"]] == ["upper_arm", "lower_arm"], s["fusion"]
assert s["ssm"]["enabled"] is True and len(s["ssm"]["cylinders"]) == 2, s["ssm"]
assert s["params"] == {"kshp": 1.2, "sensing_range_m": 0.45}, s["params"]
assert s["sensor"]["source"] == "sim" and len(s["threads"]) == 5, s
assert set(s["threads"][0]) == {"name", "cpu", "policy", "priority"}
assert isinstance(s["hold_reason"], str) and s["recording"]["active"] is False
PY

expect 1 set kshp 0.8
grep -qF 'proxguardctl: rejected: --set perception.kshp=0.8: perception.kshp: must be >= 1.0 and <= 3.0 (got 0.8)' "$tmp/err" \
  || fail "set kshp 0.8 reason"
expect 0 set kshp 1.3
# The reply comes once the classify thread has taken the value, or after 100 ms (three frames)
# with "not in effect yet" when no frame came in time (a slow, e.g. sanitized, daemon): then the
# status shows it from the next frame on.
if grep -qx 'perception.kshp = 1.3' "$tmp/out"; then
  expect 0 status --json
  python3 -c 'import json,sys; assert json.load(open(sys.argv[1]))["params"]["kshp"] == 1.3' "$tmp/out"
else
  grep -qx 'perception.kshp = 1.3; not in effect yet: applies from the next frame' "$tmp/out" ||
    fail "set kshp 1.3 output"
  for _ in $(seq 100); do
    expect 0 status --json
    python3 -c 'import json,sys; sys.exit(json.load(open(sys.argv[1]))["params"]["kshp"] != 1.3)' "$tmp/out" && break
    sleep 0.1
  done
  python3 -c 'import json,sys; assert json.load(open(sys.argv[1]))["params"]["kshp"] == 1.3' "$tmp/out"
fi
expect 0 get kshp
grep -qx '1.3' "$tmp/out" || fail "get kshp"
cp "$tmp/proxguard.yaml" "$tmp/before-persist.yaml"
expect 0 set sensing_range 0.5 --persist
grep -qx "perception.sensing_range_m = 0.5 (persisted to $tmp/overrides.yaml)" "$tmp/out" || fail "set --persist output"
grep -q 'sensing_range_m: 0.5' "$tmp/overrides.yaml" || fail "set --persist did not write the overrides file"
cmp -s "$tmp/proxguard.yaml" "$tmp/before-persist.yaml" || fail "set --persist changed the configuration file"
expect 0 get perception.sensing_range_m
grep -qx '0.5' "$tmp/out" || fail "get full key"
expect 1 set sensing_range 0.01
grep -q 'sensing_range_m' "$tmp/err" || fail "sensing range rule"
expect 1 set sensor.fps 15
grep -qF 'rejected: sensor.fps: needs a restart (not a run-time key)' "$tmp/err" || fail "set of a restart key"
expect 1 get no.such.key
grep -qF 'rejected: no.such.key: unknown key' "$tmp/err" || fail "get unknown"

expect 0 reload
grep -q '^reloaded (parameters version [0-9]*)$' "$tmp/out" || fail reload
sed -i 's/^  fps: 30.0 /  fps: 15.0 /' "$tmp/proxguard.yaml"
expect 0 reload
grep -q '; restart required (not applied): sensor.fps$' "$tmp/out" || fail "reload of a restart key"
cp "$tmp/proxguard.yaml" "$tmp/good.yaml"
sed -i 's/^  min_obstacle_points: [0-9]*/  min_obstacle_points: 100000/' "$tmp/proxguard.yaml"
expect 1 reload
grep -qF 'proxguardctl: rejected: reload rejected, nothing changed: ' "$tmp/err" || fail "rejected reload: no reason"
grep -qF 'perception.min_obstacle_points: must be' "$tmp/err" || fail "rejected reload: no rule"
cp "$tmp/good.yaml" "$tmp/proxguard.yaml"

expect 0 hold
grep -q '^mode: hold (.*)$' "$tmp/out" || fail hold
expect 0 status
grep -q '^mode: *hold (.*)   uptime' "$tmp/out" || fail "status after hold"
expect 0 resume
grep -q '^mode: ' "$tmp/out" || fail resume
grep -q 'operator' "$tmp/out" && fail "still held by the operator after resume"
expect 0 record start "$tmp/rec"
grep -qx "recording to $tmp/rec" "$tmp/out" || fail "record start"
expect 1 record start "$tmp/rec2"
grep -q "already recording to $tmp/rec" "$tmp/err" || fail "record twice"
sleep 0.5
expect 0 record stop
grep -q '^recording stopped: [1-9][0-9]* frames, [0-9]* dropped$' "$tmp/out" || fail "record stop"
[ -s "$tmp/rec/INDEX.txt" ] && [ -s "$tmp/rec/frames.csv" ] || fail "record wrote no files"
expect 1 record start "$tmp/rec"
grep -q "record start: record start $tmp/rec: exists" "$tmp/err" || fail "record into an existing folder"
expect 0 snapshot --png "$tmp/a.png" --ply "$tmp/a.ply"
grep -qx "wrote $tmp/a.png" "$tmp/out" && grep -qx "wrote $tmp/a.ply" "$tmp/out" || fail snapshot
[ "$(head -c 4 "$tmp/a.png" | tail -c 3)" = "PNG" ] || fail "snapshot: not a PNG"
expect 1 snapshot --png "$tmp/a.png"
grep -qF "rejected: snapshot --png $tmp/a.png: exists: refusing to replace it" "$tmp/err" || fail "snapshot over a file"
ln -s "$tmp/proxguard.yaml" "$tmp/link.png"
cp "$tmp/proxguard.yaml" "$tmp/before.yaml"
expect 1 snapshot --png "$tmp/link.png"
cmp -s "$tmp/proxguard.yaml" "$tmp/before.yaml" || fail "snapshot through a symbolic link changed its target"
expect 0 watch --count 3 --interval 0.05
[ "$(grep -c '^mode:' "$tmp/out")" -eq 3 ] || fail "watch --count 3 printed $(grep -c '^mode:' "$tmp/out") views"
grep -q '^tracking: ' "$tmp/out" && grep -q '^recording: ' "$tmp/out" || fail "watch: no tracking/recording lines"

# usage errors: exit 2
expect 2
expect 2 frobnicate
expect 2 set kshp
expect 2 set kshp abc
expect 2 record
expect 2 snapshot
expect 2 watch --count 0
expect 2 status --yaml
expect 0 --help

# a peer outside the control group: read-only requests work, changing ones exit 1
if [ "$(id -u)" -eq 0 ]; then
  chmod 0666 "$sock"; chmod 0755 "$tmp"
  set +e
  setpriv --reuid=65534 --regid=65534 --clear-groups "$ctl" --socket "$sock" status > /dev/null 2> "$tmp/err"; rc=$?
  [ "$rc" -eq 0 ] || fail "nobody: status exited $rc"
  setpriv --reuid=65534 --regid=65534 --clear-groups "$ctl" --socket "$sock" set kshp 1.5 > /dev/null 2> "$tmp/err"; rc=$?
  set -e
  [ "$rc" -eq 1 ] || fail "nobody: set exited $rc"
  grep -q "permission denied: 'set' needs root or group 'proxguard'" "$tmp/err" || fail "nobody: reason"
else
  echo "skipping the outside-the-group check: needs root"
fi

# daemon unreachable: exit 3
kill "$daemon_pid"; wait "$daemon_pid" || fail "proxguardd did not exit 0 on SIGTERM"; daemon_pid=
set +e; "$ctl" --socket "$sock" status > /dev/null 2> "$tmp/err"; rc=$?; set -e
[ "$rc" -eq 3 ] || fail "unreachable exited $rc"
grep -q "cannot connect to $sock" "$tmp/err" || fail "unreachable message"
echo "proxguardctl: ok"
