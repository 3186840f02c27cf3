#!/usr/bin/env bash
# proxguard config check: the shipped config is valid (exit 0); a copy with kshp 0.8 exits 1
# and names the file, line, column, key, rule and value; --set overrides are validated the same way.
set -euo pipefail
tool=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

"$tool" config check "$src/config/proxguard.yaml" > "$tmp/out"
grep -q '^perception.kshp: 1.2' "$tmp/out"

sed 's/^  kshp: 1.2 /  kshp: 0.8 /' "$src/config/proxguard.yaml" > "$tmp/proxguard.yaml"
cp -r "$src/config/robots" "$src/config/scenarios" "$tmp/" 2>/dev/null || true
set +e
"$tool" config check "$tmp/proxguard.yaml" > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "expected exit 1, got $rc"; exit 1; }
line=$(grep -n '^  kshp: 0.8 ' "$tmp/proxguard.yaml" | cut -d: -f1)
grep -qxF "$tmp/proxguard.yaml:$line:9: perception.kshp: must be >= 1.0 (got 0.8)" "$tmp/err" || { cat "$tmp/err"; exit 1; }

set +e
"$tool" config check "$src/config/proxguard.yaml" --set perception.sensing_range_m=-1 > /dev/null 2> "$tmp/err"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -qxF -- '--set perception.sensing_range_m=-1: perception.sensing_range_m: must be > 0.0 and <= 4.0 (got -1)' "$tmp/err"

set +e
"$tool" config check > /dev/null 2>&1; rc=$?
set -e
[ "$rc" -eq 2 ]
echo "config_check: ok"
