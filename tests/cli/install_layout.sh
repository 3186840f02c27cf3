#!/usr/bin/env bash
# The install layout with -DCMAKE_INSTALL_PREFIX=/usr, where GNUInstallDirs makes
# CMAKE_INSTALL_LIBDIR multiarch (lib/x86_64-linux-gnu on Debian): the sysusers.d and tmpfiles.d
# entries still go to /usr/lib/sysusers.d and /usr/lib/tmpfiles.d, where systemd reads them.
# Configures the source tree afresh in a temporary folder (no compiling: the component `files`
# of cmake/Packaging.cmake needs only generated text files) and installs that component into a
# DESTDIR.
set -euo pipefail
tool=$1; src=$2; bin=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
generator=$(sed -n 's/^CMAKE_GENERATOR:INTERNAL=//p' "$bin/CMakeCache.txt")
cmake -S "$src" -B "$tmp/build" -G "$generator" -DCMAKE_INSTALL_PREFIX=/usr -DPROXGUARD_BUILD_TESTS=OFF \
  -DPROXGUARD_MAN_PAGES=OFF > "$tmp/configure.log" 2>&1 || { cat "$tmp/configure.log"; exit 1; }
libdir=$(sed -n 's/^CMAKE_INSTALL_LIBDIR:PATH=//p' "$tmp/build/CMakeCache.txt")
echo "CMAKE_INSTALL_PREFIX=/usr: CMAKE_INSTALL_LIBDIR=$libdir"
cmake --build "$tmp/build" --target proxguard_package_files > "$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; exit 1; }
DESTDIR=$tmp/root cmake --install "$tmp/build" --component files > "$tmp/install.log" 2>&1 \
  || { cat "$tmp/install.log"; exit 1; }
for f in usr/lib/sysusers.d/proxguard.conf usr/lib/tmpfiles.d/proxguard.conf lib/systemd/system/proxguardd.service \
    etc/proxguard/proxguard.yaml usr/share/doc/proxguard/copyright usr/share/doc/proxguard/changelog.Debian.gz \
    usr/share/lintian/overrides/proxguard; do
  [ -f "$tmp/root/$f" ] || { (cd "$tmp/root" && find . -type f); fail "/$f not installed"; }
done
if [ "$libdir" != lib ]; then
  [ ! -e "$tmp/root/usr/$libdir/sysusers.d" ] && [ ! -e "$tmp/root/usr/$libdir/tmpfiles.d" ] \
    || fail "sysusers.d/tmpfiles.d installed under /usr/$libdir"
fi
cmp "$tmp/root/usr/lib/sysusers.d/proxguard.conf" "$src/systemd/proxguard.sysusers"
cmp "$tmp/root/usr/lib/tmpfiles.d/proxguard.conf" "$src/systemd/proxguard.tmpfiles"
echo "install_layout: ok"
