#!/usr/bin/env bash
# cpack -G DEB on the build tree: dpkg -c lists the unit, the config (a conffile), the sysusers
# and tmpfiles entries, the binaries built so far and the find_package(proxguard) files;
# dpkg-deb -f shows Depends; the installed config points at /usr/share/proxguard; and a small
# C++ project finds proxguard::core in the unpacked package and links against it.
set -euo pipefail
tool=$1; src=$2; bin=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for t in cpack dpkg-deb; do command -v $t > /dev/null || { echo "$t not installed: skipped"; exit 0; }; done

cpack -G DEB -B "$tmp/out" --config "$bin/CPackConfig.cmake" > "$tmp/cpack.log" 2>&1 || { cat "$tmp/cpack.log"; exit 1; }
deb=$(ls "$tmp"/out/proxguard_*_amd64.deb)
dpkg -c "$deb" | awk '{print $6}' > "$tmp/files"

want="./lib/systemd/system/proxguardd.service ./etc/proxguard/proxguard.yaml
./usr/lib/sysusers.d/proxguard.conf ./usr/lib/tmpfiles.d/proxguard.conf
./usr/bin/proxguard ./usr/bin/proxguardctl ./usr/include/proxguard/protocol/control_protocol.hpp
./usr/lib/libproxguard.a ./usr/lib/cmake/proxguard/proxguardConfig.cmake
./usr/lib/cmake/proxguard/proxguardConfigVersion.cmake ./usr/lib/cmake/proxguard/proxguardTargets.cmake
./usr/share/doc/proxguard/control-protocol.md"
# Binaries of other branches, once their targets exist in this build.
[ -x "$bin/daemon/proxguardd" ] && want="$want ./usr/bin/proxguardd"
[ -x "$bin/tools/proxguard-pxi-sim" ] && want="$want ./usr/bin/proxguard-pxi-sim"
[ -d "$src/config/robots" ] && want="$want ./usr/share/proxguard/robots/"
[ -d "$src/config/scenarios" ] && want="$want ./usr/share/proxguard/scenarios/"
for f in $want; do grep -qxF "$f" "$tmp/files" || { echo "missing in package: $f"; cat "$tmp/files"; exit 1; }; done

depends=$(dpkg-deb -f "$deb" Depends)
echo "Depends: $depends"
for d in 'libc6' 'libstdc++6' 'systemd'; do
  grep -q "$d" <<< "$depends" || { echo "Depends lacks $d"; exit 1; }
done
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles > "$tmp/conffiles"
[ "$(cat "$tmp/conffiles")" = /etc/proxguard/proxguard.yaml ] || { cat "$tmp/conffiles"; exit 1; }
# (the listing is read whole first: `tar | grep -q` under pipefail fails at random when grep
# exits before tar has written everything and tar dies of SIGPIPE)
ctrl=$(dpkg-deb --ctrl-tarfile "$deb" | tar -t)
for s in postinst prerm postrm; do grep -qx "./$s" <<< "$ctrl" || { echo "control archive lacks $s"; exit 1; }; done

# The installed config: relative robot/scenario paths made absolute under /usr/share/proxguard.
dpkg-deb -x "$deb" "$tmp/root"
cfg=$tmp/root/etc/proxguard/proxguard.yaml
grep -q '^  description: /usr/share/proxguard/robots/' "$cfg"
grep -q '^    scenario: /usr/share/proxguard/scenarios/' "$cfg"
! grep -Eq ': +(robots|scenarios)/' "$cfg"
# With the data installed, the packaged config validates against the packaged data.
if [ -d "$tmp/root/usr/share/proxguard/robots" ]; then
  sed "s|/usr/share/proxguard/|$tmp/root/usr/share/proxguard/|" "$cfg" > "$tmp/check.yaml"
  "$tmp/root/usr/bin/proxguard" config check "$tmp/check.yaml" --set control.socket="$tmp/control.sock" > /dev/null
fi

# find_package(proxguard) from the unpacked package.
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
cmake -S "$tmp/consumer" -B "$tmp/consumer/build" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/root/usr" > "$tmp/consumer.log" 2>&1 \
  && cmake --build "$tmp/consumer/build" >> "$tmp/consumer.log" 2>&1 || { cat "$tmp/consumer.log"; exit 1; }
[ "$("$tmp/consumer/build/consumer")" = "d-1.500000-2.pgm" ]
echo "package_deb: ok"
