#!/usr/bin/env bash
# The library's layering is enforced by the compiler (lib/CMakeLists.txt): a file of a layer that
# includes a header of a higher layer does not build, one that includes a lower layer's does.
# Configures the project once more with the layering probe and builds the probe target.
set -euo pipefail
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

probe() {  # probe LAYER:HEADER -> builds proxguard_layer_probe, output in $work/out
  cmake -S "$src" -B "$work/build" -G Ninja -DPROXGUARD_BUILD_TESTS=OFF \
    -DPROXGUARD_LAYER_PROBE="$1" >"$work/out" 2>&1 &&
  cmake --build "$work/build" --target proxguard_layer_probe >>"$work/out" 2>&1
}

# Allowed: control uses perception's proximity summary; sim uses everything below it.
for ok in control:proxguard/perception/proximity.hpp \
          sim:proxguard/control/controller.hpp rt:proxguard/core/types.hpp; do
  if ! probe "$ok"; then
    cat "$work/out"
    echo "FAIL: $ok should build"
    exit 1
  fi
done

# Forbidden: a lower layer including a higher one.
for bad in core:proxguard/rt/spsc_ring.hpp perception:proxguard/control/controller.hpp \
           model:proxguard/sim/render.hpp protocol:proxguard/perception/proximity.hpp; do
  if probe "$bad"; then
    echo "FAIL: $bad built, the layering is not enforced"
    exit 1
  fi
  header=${bad#*:}
  if ! grep -q "$header: No such file or directory" "$work/out"; then
    cat "$work/out"
    echo "FAIL: $bad failed for another reason than the missing header"
    exit 1
  fi
done

# A probe naming no layer is a configuration error.
if probe nosuchlayer:proxguard/core/types.hpp; then
  echo "FAIL: an unknown layer was accepted"
  exit 1
fi
grep -q "is not a layer" "$work/out" || { cat "$work/out"; echo "FAIL: message"; exit 1; }
echo "layers: 4 allowed includes build, 4 upward includes fail, unknown layer rejected"
