#!/usr/bin/env bash
# proxguard config check: the shipped config is valid (exit 0) and every value is shown with
# where it came from (config file, scenario, --set); the scenario's values are listed; a copy
# with kshp 0.8 exits 1 and names the file, line, column, key, rule and value; --set overrides
# are validated the same way; an empty or comment-only file is refused; --set works on it.
set -euo pipefail
tool=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

sock="control.socket=$tmp/control.sock"   # the shipped /run/proxguard does not exist here
"$tool" config check "$src/config/proxguard.yaml" --set "$sock" > "$tmp/out"
grep -q '^perception.kshp: 1.2 .*(config file '"$src"'/config/proxguard.yaml:11:9)$' "$tmp/out" || { cat "$tmp/out"; exit 1; }
grep -q '^control.socket: .*(--set '"--set $sock"')$' "$tmp/out" || { grep '^control.socket' "$tmp/out"; exit 1; }
grep -q '^metrics.port: 9733 .*(config file ' "$tmp/out"
grep -q '^#   robot.home = \[.*(scenario initial_joints); replaces '"$src"'/config/proxguard.yaml:' "$tmp/out" || { cat "$tmp/out"; exit 1; }
grep -q '^#   controller.repulsive_gain_m_per_n = 1.0 ' "$tmp/out"

sed 's/^  kshp: 1.2 /  kshp: 0.8 /' "$src/config/proxguard.yaml" > "$tmp/proxguard.yaml"
cp -r "$src/config/robots" "$src/config/scenarios" "$tmp/" 2>/dev/null || true
set +e
"$tool" config check "$tmp/proxguard.yaml" --set "$sock" > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "expected exit 1, got $rc"; exit 1; }
line=$(grep -n '^  kshp: 0.8 ' "$tmp/proxguard.yaml" | cut -d: -f1)
grep -qxF "$tmp/proxguard.yaml:$line:9: perception.kshp: must be >= 1.0 and <= 3.0 (got 0.8)" "$tmp/err" || { cat "$tmp/err"; exit 1; }

set +e
"$tool" config check "$src/config/proxguard.yaml" --set "$sock" --set perception.sensing_range_m=-1 > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qxF -- '--set perception.sensing_range_m=-1: perception.sensing_range_m: must be > 0.0 and <= 4.0 (got -1)' "$tmp/err"

# The daemon's start rules: the shipped socket folder, an empty file, a missing robot file.
set +e
"$tool" config check "$src/config/proxguard.yaml" > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qE "^$src/config/proxguard.yaml:[0-9]+:[0-9]+: control.socket: its folder must exist \(/run/proxguard\)" "$tmp/err" \
  || [ -d /run/proxguard ] || { cat "$tmp/err"; exit 1; }
printf '# only a comment\n' > "$tmp/empty.yaml"
set +e
"$tool" config check "$tmp/empty.yaml" --set "$sock" --set link.pxi.port=40000 > "$tmp/out" 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qxF "$tmp/empty.yaml: empty configuration (no keys): a configuration must name at least robot.description and sensor.source" "$tmp/err" || { cat "$tmp/err"; exit 1; }
"$tool" config check "$tmp/empty.yaml" --set "$sock" --set link.pxi.port=40000 --set sensor.source=freenect \
  --set robot.description="$src/config/robots/ss-arm-1.yaml" > "$tmp/out"
grep -q '^link.pxi.port: 40000 ' "$tmp/out"
printf 'robot:\n  description: robots/none.yaml\nsensor:\n  source: freenect\n' > "$tmp/norobot.yaml"
set +e
"$tool" config check "$tmp/norobot.yaml" --set "$sock" > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qxF "$tmp/norobot.yaml:2:16: robot.description: must name an existing robot description file (got $tmp/robots/none.yaml)" "$tmp/err" || { cat "$tmp/err"; exit 1; }

set +e
"$tool" config check > /dev/null 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ]
echo "config_check: ok"
