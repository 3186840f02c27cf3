#!/usr/bin/env bash
# systemd/proxguardd.service: `systemd-analyze verify` prints nothing, `systemd-analyze security
# --offline=yes` rates it <= 2.0; ExecReload is `proxguardctl reload`; the sysusers.d and
# tmpfiles.d entries apply cleanly to an empty root.
#
# verify also checks that the programs of ExecStart and ExecReload exist and are executable. The
# test verifies a copy whose two program paths (only those; every other line is identical) point
# at the built proxguardd and proxguardctl (or, while they are not built, at the built proxguard
# tool standing in for them). --root= is no alternative: it needs a complete unit tree
# (sysinit.target, ...).
set -euo pipefail
tool=$1; src=$2; bin=$3
unit=$src/systemd/proxguardd.service
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
command -v systemd-analyze > /dev/null || { echo "systemd-analyze not installed: skipped"; exit 0; }

exe=$tool
[ -x "$bin/daemon/proxguardd" ] && exe=$bin/daemon/proxguardd
ctl=$tool
[ -x "$bin/tools/proxguardctl" ] && ctl=$bin/tools/proxguardctl
grep -q '^ExecStart=/usr/bin/proxguardd --config /etc/proxguard/proxguard.yaml$' "$unit"
grep -q '^ExecReload=/usr/bin/proxguardctl reload$' "$unit"
sed -e "s|^ExecStart=/usr/bin/proxguardd |ExecStart=$exe |" -e "s|^ExecReload=/usr/bin/proxguardctl |ExecReload=$ctl |" \
  "$unit" > "$tmp/proxguardd.service"
[ "$(diff "$unit" "$tmp/proxguardd.service" | grep -c '^[<>]')" -eq 4 ]
# verify runs `man` for the unit's man: Documentation= entries: the pages built by help2man
# (<build>/man, cmake/ManPages.cmake); a build without them (sanitizers) skips that check.
man_check=(--man=yes)
if [ -f "$bin/man/man8/proxguardd.8.gz" ]; then export MANPATH=$bin/man; else man_check=(--man=no); fi
systemd-analyze verify "${man_check[@]}" "$tmp/proxguardd.service" > "$tmp/verify" 2>&1 || { cat "$tmp/verify"; exit 1; }
[ ! -s "$tmp/verify" ] || { echo "verify printed:"; cat "$tmp/verify"; exit 1; }

systemd-analyze security --offline=yes --no-pager "$unit" > "$tmp/security" 2>&1 || true
score=$(sed -n 's/.*Overall exposure level for proxguardd.service: \([0-9.]*\).*/\1/p' "$tmp/security")
[ -n "$score" ] || { cat "$tmp/security"; exit 1; }
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || { echo "exposure $score > 2.0"; cat "$tmp/security"; exit 1; }

# What the issue asks of the unit, line by line.
for line in Type=notify WatchdogSec=2s Restart=on-failure User=proxguard Group=proxguard \
    SupplementaryGroups=plugdev RuntimeDirectory=proxguard LimitRTPRIO=90 LimitMEMLOCK=infinity \
    ProtectSystem=strict ProtectHome=yes PrivateTmp=yes NoNewPrivileges=yes DevicePolicy=closed \
    'DeviceAllow=char-usb_device rw' 'ExecReload=/usr/bin/proxguardctl reload' CPUSchedulingPolicy=other; do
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
