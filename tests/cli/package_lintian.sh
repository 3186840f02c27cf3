#!/usr/bin/env bash
# lintian on the two packages of `cpack -G DEB` (proxguard, proxguard-dev): no error and no
# warning, and none of the hardening tags (info level: hardening-no-fortify-functions,
# hardening-no-bindnow, ...). Tags the package overrides are listed in cmake/debian/lintian-overrides
# (installed as /usr/share/lintian/overrides/proxguard), each with its reason; lintian applies them.
# Skipped (exit 77) without lintian: `apt-get install lintian` (tools/install-deps).
set -euo pipefail
tool=$1; src=$2; bin=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
command -v lintian > /dev/null || { echo "lintian not installed: skipped (apt-get install lintian)"; exit 77; }
command -v cpack > /dev/null || { echo "cpack not installed: skipped"; exit 77; }

cpack -G DEB -B "$tmp/out" --config "$bin/CPackConfig.cmake" > "$tmp/cpack.log" 2>&1 || { cat "$tmp/cpack.log"; exit 1; }
status=0
for deb in "$tmp"/out/*.deb; do
  # --display-info: also the I: tags (the hardening ones are info level); overrides are applied.
  lintian --display-info --tag-display-limit 0 "$deb" > "$tmp/lintian.out" 2>&1 || true
  echo "lintian $(basename "$deb"):"
  sed 's/^/  /' "$tmp/lintian.out"
  if grep -Eq '^[EW]: |^I: [^ ]+: hardening-' "$tmp/lintian.out"; then status=1; fi
  # lintian itself failing (not a tag) is a failure too
  if grep -Eq '^(internal error|Unknown|Cannot)' "$tmp/lintian.out"; then status=1; fi
done
[ "$status" -eq 0 ] || { echo "FAIL: lintian reported errors, warnings or hardening tags"; exit 1; }
echo "package_lintian: ok"
