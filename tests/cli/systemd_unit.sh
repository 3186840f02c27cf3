#!/usr/bin/env bash
# systemd/proxguardd.service: `systemd-analyze verify` prints nothing, `systemd-analyze security
# --offline=yes` rates it <= 5.0; the sysusers.d and tmpfiles.d entries apply cleanly to an
# empty root.
#
# verify also checks that ExecStart's program exists and is executable. The test verifies a
# copy whose ExecStart path (only that path; every other line is identical) points at the
# built proxguardd, or, while the daemon is not built, at the built proxguard tool standing in
# for it. --root= is no alternative: it needs a complete unit tree (sysinit.target, ...).
set -euo pipefail
tool=$1; src=$2; bin=$3
unit=$src/systemd/proxguardd.service
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
command -v systemd-analyze > /dev/null || { echo "systemd-analyze not installed: skipped"; exit 0; }

exe=$tool
[ -x "$bin/daemon/proxguardd" ] && exe=$bin/daemon/proxguardd
grep -q '^ExecStart=/usr/bin/proxguardd --config /etc/proxguard/proxguard.yaml$' "$unit"
sed "s|^ExecStart=/usr/bin/proxguardd |ExecStart=$exe |" "$unit" > "$tmp/proxguardd.service"
[ "$(diff "$unit" "$tmp/proxguardd.service" | grep -c '^[<>]')" -eq 2 ]
systemd-analyze verify "$tmp/proxguardd.service" > "$tmp/verify" 2>&1 || { cat "$tmp/verify"; exit 1; }
[ ! -s "$tmp/verify" ] || { echo "verify printed:"; cat "$tmp/verify"; exit 1; }

systemd-analyze security --offline=yes --no-pager "$unit" > "$tmp/security" 2>&1 || true
score=$(sed -n 's/.*Overall exposure level for proxguardd.service: \([0-9.]*\).*/\1/p' "$tmp/security")
[ -n "$score" ] || { cat "$tmp/security"; exit 1; }
awk -v s="$score" 'BEGIN { exit !(s <= 5.0) }' || { echo "exposure $score > 5.0"; cat "$tmp/security"; exit 1; }

# What the issue asks of the unit, line by line.
for line in Type=notify WatchdogSec=2s Restart=on-failure User=proxguard Group=proxguard \
    SupplementaryGroups=plugdev RuntimeDirectory=proxguard LimitRTPRIO=90 LimitMEMLOCK=infinity \
    ProtectSystem=strict ProtectHome=yes PrivateTmp=yes NoNewPrivileges=yes DevicePolicy=closed \
    'DeviceAllow=char-usb_device rw' 'ExecReload=/bin/kill -HUP $MAINPID' CPUSchedulingPolicy=other; do
  grep -qxF "$line" "$unit" || { echo "missing: $line"; exit 1; }
done

# sysusers.d / tmpfiles.d entries on an empty root.
mkdir -p "$tmp/root/etc"
systemd-sysusers --root="$tmp/root" "$src/systemd/proxguard.sysusers" > /dev/null 2>&1
grep -q '^proxguard:x:[0-9]*:[0-9]*:.*:/var/lib/proxguard:/usr/sbin/nologin$' "$tmp/root/etc/passwd"
grep -q '^proxguard:x:' "$tmp/root/etc/group"
systemd-tmpfiles --root="$tmp/root" --create "$src/systemd/proxguard.tmpfiles"
[ "$(stat -c %a "$tmp/root/etc/proxguard")" = 1775 ]
echo "systemd_unit: ok (exposure $score)"
