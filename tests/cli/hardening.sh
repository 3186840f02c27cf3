#!/usr/bin/env bash
# The hardening of the four programs (PROXGUARD_HARDENING, top CMakeLists.txt), read from the
# built files with readelf: a position-independent executable (ELF type DYN), full RELRO (a
# GNU_RELRO segment and BIND_NOW), the stack protector (__stack_chk_fail imported) and, in an
# optimised build without sanitizers or fuzzers, FORTIFY (glibc's checked __*_chk functions
# imported). The dynamic symbols survive stripping: the packaged programs keep them too.
set -euo pipefail
tool=$1; src=$2; bin=$3
command -v readelf > /dev/null || { echo "readelf not installed: skipped"; exit 77; }
cache=$bin/CMakeCache.txt
value() { sed -n "s/^$1:[A-Z]*=//p" "$cache"; }
if [ "$(value PROXGUARD_HARDENING)" != ON ]; then echo "PROXGUARD_HARDENING is off: skipped"; exit 77; fi
fortify=yes
case "$(value CMAKE_BUILD_TYPE)" in Release|RelWithDebInfo|MinSizeRel) ;; *) fortify=no ;; esac
[ -n "$(value PROXGUARD_SANITIZE)" ] && fortify=no
[ "$(value PROXGUARD_BUILD_FUZZERS)" = ON ] && fortify=no

fail() { echo "FAIL: $*"; exit 1; }
checked=0
for exe in "$bin/daemon/proxguardd" "$bin/tools/proxguard" "$bin/tools/proxguardctl" "$bin/tools/proxguard-pxi-sim"; do
  [ -x "$exe" ] || fail "$exe not built"
  name=$(basename "$exe")
  header=$(readelf -h -W "$exe")
  dynamic=$(readelf -d -W "$exe")
  segments=$(readelf -l -W "$exe")
  symbols=$(readelf --dyn-syms -W "$exe")
  grep -Eq 'Type: +DYN ' <<< "$header" || fail "$name is not a position-independent executable"
  grep -Eq 'FLAGS_1\).*PIE' <<< "$dynamic" || fail "$name: no PIE flag in its dynamic section"
  grep -q 'GNU_RELRO' <<< "$segments" || fail "$name: no RELRO segment"
  grep -Eq '\(FLAGS\).*BIND_NOW|\(FLAGS_1\).*NOW' <<< "$dynamic" || fail "$name: not linked with -z now (BIND_NOW)"
  grep -q ' __stack_chk_fail' <<< "$symbols" || fail "$name: no stack protector (__stack_chk_fail)"
  if [ "$fortify" = yes ]; then
    n=$(grep -Ec ' __[a-z0-9_]+_chk(@|$)' <<< "$(grep -v __stack_chk_fail <<< "$symbols")" || true)
    [ "$n" -gt 0 ] || fail "$name: no FORTIFY functions (__*_chk) imported"
    echo "$name: PIE, RELRO, BIND_NOW, stack protector, $n fortified functions"
  else
    echo "$name: PIE, RELRO, BIND_NOW, stack protector (FORTIFY off in this build)"
  fi
  checked=$((checked + 1))
done
echo "hardening: $checked programs ok"
