#!/usr/bin/env bash
# cpack -G DEB on the build tree makes two packages:
#   proxguard     the programs, their manual pages, the unit, the config (a conffile, sensor
#                 freenect), sysusers/tmpfiles entries, data, docs, copyright and
#                 changelog.Debian.gz, maintainer scripts; no headers, no static library;
#   proxguard-dev headers, the static library (no debug sections), the CMake package files;
#                 Depends: proxguard (= the same version).
# The packaged config validates against the packaged data; the maintainer scripts run against
# the unpacked package as a dpkg --root (DPKG_ROOT) and create the user there; and a small C++
# project finds proxguard::core in the unpacked -dev package and links against it.
set -euo pipefail
tool=$1; src=$2; bin=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for t in cpack dpkg-deb readelf; do command -v $t > /dev/null || { echo "$t not installed: skipped"; exit 0; }; done
fail() { echo "FAIL: $*"; exit 1; }

cpack -G DEB -B "$tmp/out" --config "$bin/CPackConfig.cmake" > "$tmp/cpack.log" 2>&1 || { cat "$tmp/cpack.log"; exit 1; }
ls "$tmp/out"/*.deb
deb=$(ls "$tmp"/out/proxguard_*_amd64.deb)
dev=$(ls "$tmp"/out/proxguard-dev_*_amd64.deb)
[ "$(ls "$tmp"/out/*.deb | wc -l)" -eq 2 ] || fail "expected exactly proxguard and proxguard-dev"
dpkg -c "$deb" | awk '{print $6}' > "$tmp/files"
dpkg -c "$dev" | awk '{print $6}' > "$tmp/dev-files"

# has LIST-FILE PATH...: every PATH is in the listing
has() {
  local list=$1; shift
  for f in "$@"; do grep -qxF "$f" "$list" || { cat "$list"; fail "missing in $(basename "$list"): $f"; }; done
}
has "$tmp/files" ./lib/systemd/system/proxguardd.service ./etc/proxguard/proxguard.yaml \
  ./usr/lib/sysusers.d/proxguard.conf ./usr/lib/tmpfiles.d/proxguard.conf \
  ./usr/bin/proxguard ./usr/bin/proxguardctl ./usr/share/doc/proxguard/control-protocol.md \
  ./usr/share/doc/proxguard/copyright ./usr/share/doc/proxguard/changelog.Debian.gz \
  ./usr/share/lintian/overrides/proxguard
[ -x "$bin/daemon/proxguardd" ] && has "$tmp/files" ./usr/bin/proxguardd
[ -x "$bin/tools/proxguard-pxi-sim" ] && has "$tmp/files" ./usr/bin/proxguard-pxi-sim
[ -d "$src/config/robots" ] && has "$tmp/files" ./usr/share/proxguard/robots/
[ -d "$src/config/scenarios" ] && has "$tmp/files" ./usr/share/proxguard/scenarios/
if grep -qx 'PROXGUARD_MAN_PAGES:BOOL=ON' "$bin/CMakeCache.txt"; then
  has "$tmp/files" ./usr/share/man/man8/proxguardd.8.gz ./usr/share/man/man1/proxguard.1.gz \
    ./usr/share/man/man1/proxguardctl.1.gz ./usr/share/man/man1/proxguard-pxi-sim.1.gz
fi
# the libdir is lib or lib/<multiarch> (CMAKE_INSTALL_LIBDIR)
libdir=$(sed -n 's/^CMAKE_INSTALL_LIBDIR:PATH=//p' "$bin/CMakeCache.txt")
has "$tmp/dev-files" ./usr/include/proxguard/protocol/control_protocol.hpp "./usr/$libdir/libproxguard.a" \
  "./usr/$libdir/cmake/proxguard/proxguardConfig.cmake" "./usr/$libdir/cmake/proxguard/proxguardConfigVersion.cmake" \
  "./usr/$libdir/cmake/proxguard/proxguardTargets.cmake" ./usr/share/doc/proxguard-dev/copyright \
  ./usr/share/doc/proxguard-dev/changelog.Debian.gz ./usr/share/lintian/overrides/proxguard-dev
# each file in exactly one package: no headers, library or CMake files in the runtime package,
# nothing but those (and its doc folder) in -dev
! grep -E '^\./usr/include/.|\.a$|/cmake/proxguard/.' "$tmp/files" || fail "development files in proxguard"
! grep -vE '^\./$|^\./usr/$|^\./usr/include/|^\./usr/lib/|^\./usr/share/$|^\./usr/share/doc/$|^\./usr/share/doc/proxguard-dev/|^\./usr/share/lintian/' \
  "$tmp/dev-files" || fail "proxguard-dev holds files outside include/, lib/ and its doc folder"

version=$(dpkg-deb -f "$deb" Version)
[ "$(dpkg-deb -f "$dev" Version)" = "$version" ] || fail "proxguard-dev has another version"
grep -q "^proxguard ($version) " <(zcat -f "$src/cmake/debian/changelog") || fail "changelog lacks $version"
depends=$(dpkg-deb -f "$deb" Depends)
echo "proxguard $version Depends: $depends"
for d in 'libc6' 'libstdc++6' 'systemd' 'libjs-three'; do
  grep -q "$d" <<< "$depends" || fail "Depends lacks $d"
done
dev_depends=$(dpkg-deb -f "$dev" Depends)
echo "proxguard-dev Depends: $dev_depends"
grep -qF "proxguard (= $version)" <<< "$dev_depends" || fail "proxguard-dev does not depend on proxguard (= $version)"
[ "$(dpkg-deb -f "$dev" Section)" = libdevel ] || fail "proxguard-dev section $(dpkg-deb -f "$dev" Section)"
maintainer=$(dpkg-deb -f "$deb" Maintainer)
[ "$maintainer" = "proxguard maintainers <maintainers@proxguard.org>" ] || fail "Maintainer: $maintainer"

dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles > "$tmp/conffiles"
[ "$(cat "$tmp/conffiles")" = /etc/proxguard/proxguard.yaml ] || { cat "$tmp/conffiles"; exit 1; }
# (the listing is read whole first: `tar | grep -q` under pipefail fails at random when grep
# exits before tar has written everything and tar dies of SIGPIPE)
ctrl=$(dpkg-deb --ctrl-tarfile "$deb" | tar -t)
for s in postinst prerm postrm; do grep -qx "./$s" <<< "$ctrl" || fail "control archive lacks $s"; done
dev_ctrl=$(dpkg-deb --ctrl-tarfile "$dev" | tar -t)
! grep -Eq 'postinst|prerm|postrm|conffiles' <<< "$dev_ctrl" || fail "proxguard-dev has maintainer scripts"

# The static library: no debug sections (the unstripped one is over 100 MB).
dpkg-deb -x "$dev" "$tmp/devroot"
lib=$tmp/devroot/usr/$libdir/libproxguard.a
size=$(stat -c %s "$lib")
echo "libproxguard.a: $size bytes"
[ "$(readelf -S -W "$lib" | grep -c ' \.debug_')" -eq 0 ] || fail "libproxguard.a has debug sections"
[ "$size" -lt 30000000 ] || fail "libproxguard.a is $size bytes"

# The installed config: the Kinect, relative robot/scenario paths made absolute.
dpkg-deb -x "$deb" "$tmp/root"
cfg=$tmp/root/etc/proxguard/proxguard.yaml
grep -q '^  source: freenect ' "$cfg" || fail "installed config: sensor.source is not freenect"
grep -q '^  description: /usr/share/proxguard/robots/' "$cfg"
grep -q '^    scenario: /usr/share/proxguard/scenarios/' "$cfg"
! grep -Eq ': +(robots|scenarios)/' "$cfg"
# With the data installed, the packaged config validates against the packaged data.
if [ -d "$tmp/root/usr/share/proxguard/robots" ]; then
  sed "s|/usr/share/proxguard/|$tmp/root/usr/share/proxguard/|" "$cfg" > "$tmp/check.yaml"
  "$tmp/root/usr/bin/proxguard" config check "$tmp/check.yaml" --set control.socket="$tmp/control.sock" > "$tmp/check.out"
  grep -q '^sensor.source: freenect ' "$tmp/check.out" || { cat "$tmp/check.out"; fail "config check: source"; }
fi

# The maintainer scripts, as dpkg --root=$tmp/root runs them (DPKG_ROOT): install, remove, purge.
if command -v systemd-sysusers > /dev/null && command -v deb-systemd-helper > /dev/null; then
  dpkg-deb --ctrl-tarfile "$deb" | tar -x -C "$tmp" ./postinst ./prerm ./postrm
  export DPKG_ROOT=$tmp/root
  sh "$tmp/postinst" configure || fail "postinst configure exited $?"
  grep -q '^proxguard:x:[0-9]*:[0-9]*:.*:/var/lib/proxguard:/usr/sbin/nologin$' "$tmp/root/etc/passwd" \
    || fail "postinst created no user proxguard"
  grep -q '^proxguard:x:' "$tmp/root/etc/group" || fail "postinst created no group proxguard"
  sh "$tmp/postinst" configure || fail "postinst configure (again, an upgrade) exited $?"
  sh "$tmp/prerm" remove || fail "prerm remove exited $?"
  sh "$tmp/postrm" remove || fail "postrm remove exited $?"
  sh "$tmp/postrm" purge || fail "postrm purge exited $?"
  unset DPKG_ROOT
fi

# find_package(proxguard) from the unpacked -dev package.
mkdir -p "$tmp/consumer"
cat > "$tmp/consumer/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(consumer CXX)
find_package(proxguard 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE proxguard::core)
CMAKE
cat > "$tmp/consumer/main.cpp" <<'CPP'
#include <cstdio>
#include "proxguard/perception/recording.hpp"
int main() { std::puts(proxguard::recording::depth_file_name(1.5, 2).c_str()); }
CPP
cmake -S "$tmp/consumer" -B "$tmp/consumer/build" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/devroot/usr" > "$tmp/consumer.log" 2>&1 \
  && cmake --build "$tmp/consumer/build" >> "$tmp/consumer.log" 2>&1 || { cat "$tmp/consumer.log"; exit 1; }
[ "$("$tmp/consumer/build/consumer")" = "d-1.500000-2.pgm" ]
echo "package_deb: ok"
