#!/usr/bin/env bash
# proxguardctl contract against a stand-in daemon (tests/support/fake_control_server: the real
# control socket server with scripted handlers): every command's exit code and output, rejected
# values (exit 1 with the rule on stderr), usage errors (2), an unreachable daemon (3), and a
# peer outside the control group refused changing requests (as root, via setpriv to nobody).
# Tests against the real proxguardd are in tests/integration/.
set -euo pipefail
bin=$3
ctl=$bin/tools/proxguardctl
fake=$bin/tests/fake_control_server
tmp=$(mktemp -d)
sock=$tmp/control.sock
pid=
cleanup() { [ -n "$pid" ] && kill "$pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; [ -f "$tmp/err" ] && cat "$tmp/err"; exit 1; }

"$fake" "$sock" "$(id -gn)" > "$tmp/fake.log" &
pid=$!
for _ in $(seq 100); do [ -S "$sock" ] && break; sleep 0.05; done
[ -S "$sock" ] || fail "fake server did not start"

# expect RC CMD...: run proxguardctl, output in $tmp/out and $tmp/err
expect() {
  local want=$1; shift
  set +e; "$ctl" --socket "$sock" "$@" > "$tmp/out" 2> "$tmp/err"; local rc=$?; set -e
  [ "$rc" -eq "$want" ] || { cat "$tmp/out"; fail "proxguardctl $* exited $rc, expected $want"; }
}

expect 0 status
grep -q '^mode: *normal' "$tmp/out" || fail "status: no mode line"
grep -q '^latency: *p50 4200 us, p99 9100 us, p99.9 12500 us, max 14000 us$' "$tmp/out" || fail "status latency"
grep -q '^obstacle: *120 points, min distance 0.310 m$' "$tmp/out" || fail "status obstacle"

expect 0 status --json
python3 - "$tmp/out" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert set(s) == {"mode", "uptime_s", "frames", "deadline", "latency_us", "sensor", "link", "params",
                  "obstacle_points", "min_distance_m", "joints", "threads"}, sorted(s)
assert s["mode"] == "normal" and s["params"] == {"kshp": 1.2, "sensing_range_m": 0.45}, s
assert set(s["threads"][0]) == {"name", "cpu", "policy", "priority"}
PY

expect 1 set kshp 0.8
grep -qxF 'proxguardctl: rejected: --set perception.kshp=0.8: perception.kshp: must be >= 1.0 (got 0.8)' "$tmp/err" || fail "set kshp 0.8 reason"
expect 0 set kshp 1.3
grep -qx 'perception.kshp = 1.3' "$tmp/out" || fail "set kshp 1.3 output"
expect 0 status --json
python3 -c 'import json,sys; assert json.load(open(sys.argv[1]))["params"]["kshp"] == 1.3' "$tmp/out"
expect 0 get kshp
grep -qx '1.3' "$tmp/out" || fail "get kshp"
expect 0 set sensing_range 0.5 --persist
grep -qx 'perception.sensing_range_m = 0.5 (persisted)' "$tmp/out" || fail "set sensing_range"
expect 0 get perception.sensing_range_m
grep -qx '0.5' "$tmp/out" || fail "get full key"
expect 1 set sensing_range 0.1
grep -q 'must be in (0.12, 4.0\]' "$tmp/err" || fail "sensing range rule"
expect 1 get no.such.key
grep -q 'rejected: unknown key no.such.key' "$tmp/err" || fail "get unknown"

expect 0 reload
grep -qx 'reloaded' "$tmp/out" || fail reload
expect 0 hold
grep -qx 'mode: hold' "$tmp/out" || fail hold
expect 0 status
grep -q '^mode: *hold' "$tmp/out" || fail "status after hold"
expect 0 resume
grep -qx 'mode: normal' "$tmp/out" || fail resume
expect 0 record start "$tmp/rec"
grep -qx "recording to $tmp/rec" "$tmp/out" || fail "record start"
expect 1 record start "$tmp/rec"
grep -q 'already recording' "$tmp/err" || fail "record twice"
expect 0 record stop
grep -qx 'recording stopped: 42 frames, 0 dropped' "$tmp/out" || fail "record stop"
expect 0 snapshot --png "$tmp/a.png" --ply "$tmp/a.ply"
grep -qx "wrote $tmp/a.png" "$tmp/out" && grep -qx "wrote $tmp/a.ply" "$tmp/out" || fail snapshot
expect 0 watch --count 3 --interval 0.05
[ "$(grep -c '^mode:' "$tmp/out")" -eq 3 ] || fail "watch --count 3 printed $(grep -c '^mode:' "$tmp/out") views"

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

# daemon unreachable: exit 3
set +e; "$ctl" --socket "$tmp/none.sock" status > /dev/null 2> "$tmp/err"; rc=$?; set -e
[ "$rc" -eq 3 ] || fail "unreachable exited $rc"
grep -q "cannot connect to $tmp/none.sock" "$tmp/err" || fail "unreachable message"

# a peer outside the control group: read-only requests work, changing ones exit 1
if [ "$(id -u)" -eq 0 ]; then
  chmod 0666 "$sock"; chmod 0755 "$tmp"
  set +e
  setpriv --reuid=65534 --regid=65534 --clear-groups "$ctl" --socket "$sock" status > /dev/null 2> "$tmp/err"; rc=$?
  [ "$rc" -eq 0 ] || fail "nobody: status exited $rc"
  setpriv --reuid=65534 --regid=65534 --clear-groups "$ctl" --socket "$sock" set kshp 1.5 > /dev/null 2> "$tmp/err"; rc=$?
  set -e
  [ "$rc" -eq 1 ] || fail "nobody: set exited $rc"
  grep -q "permission denied: 'set' needs root or group '$(id -gn)'" "$tmp/err" || fail "nobody: reason"
else
  echo "skipping the outside-the-group check: needs root"
fi
echo "proxguardctl: ok"
