#!/usr/bin/env bash
# The shared command-line layer (tools/common/cli.hpp) in each of the four programs: --help exits 0
# and lists --config / --set where the program takes them, --version prints "<program> <version>"
# (the project version, plus "+git.<commit>" naming a commit of the source checkout when it is one),
# an unknown option exits 2 with the usage line on stderr, a --set value without '=' exits 2
# naming --set and the rule.
set -u
src=$2; bin=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
version=$(sed -n 's/^project(proxguard VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
[ -n "$version" ] || { echo "FAIL: no project version in $src/CMakeLists.txt"; exit 1; }
# The commit --version must name: one of this checkout (the build may predate the newest commit).
in_git=no
if command -v git > /dev/null && git -C "$src" rev-parse --git-dir > /dev/null 2>&1; then in_git=yes; fi
cfg=$src/config/proxguard.yaml
fail() { echo "FAIL: $*"; [ -f "$tmp/err" ] && cat "$tmp/err"; exit 1; }

# run WANT_RC PROGRAM ARGS...: stdout in $tmp/out, stderr in $tmp/err
run() {
  local want=$1; shift
  "$@" > "$tmp/out" 2> "$tmp/err" < /dev/null; local rc=$?
  [ "$rc" -eq "$want" ] || { cat "$tmp/out"; fail "$* exited $rc, expected $want"; }
}

# program path, name, whether it takes --config/--set, the prefix that selects a command
check() {
  local exe=$1 name=$2 takes_config=$3; shift 3
  [ -x "$exe" ] || fail "$exe not built"
  run 0 "$exe" "$@" --help
  grep -q -- '--help' "$tmp/out" || fail "$name --help does not list --help"
  if [ "$takes_config" = yes ]; then
    grep -q -- '--config' "$tmp/out" || fail "$name --help does not list --config"
    grep -q -- '--set' "$tmp/out" || fail "$name --help does not list --set"
  fi
  run 0 "$exe" --version
  local printed commit re
  printed=$(cat "$tmp/out")
  if [ "$in_git" = yes ]; then
    re="^$name ${version//./[.]}[+]git[.]([0-9a-f]{12})\$"
    [[ "$printed" =~ $re ]] \
      || fail "$name --version printed '$printed', expected '$name $version+git.<12 hex digits>'"
    commit=${BASH_REMATCH[1]}
    git -C "$src" cat-file -e "$commit^{commit}" 2> /dev/null \
      || fail "$name --version names $commit, not a commit of $src"
  else
    [ "$printed" = "$name $version" ] || fail "$name --version printed '$printed'"
  fi
  run 2 "$exe" "$@" --no-such-option
  grep -q '^Usage' "$tmp/err" || fail "$name: unknown option: no usage line on stderr"
  grep -q -- '--no-such-option' "$tmp/err" || fail "$name: unknown option not named"
  [ -s "$tmp/out" ] && fail "$name: a usage error printed on stdout"
  if [ "$takes_config" = yes ]; then
    run 2 "$exe" "$@" --config "$cfg" --set perception.kshp
    grep -q -- '--set' "$tmp/err" || fail "$name: --set without '=' does not name --set"
    grep -q 'KEY=VALUE' "$tmp/err" || fail "$name: --set without '=' does not give the rule"
    grep -q '^Usage' "$tmp/err" || fail "$name: --set without '=': no usage line"
    run 2 "$exe" "$@" --config
    grep -q -- '--config' "$tmp/err" || fail "$name: --config without a value not named"
  fi
}

check "$bin/tools/proxguard" proxguard no
check "$bin/tools/proxguard" proxguard yes kin --joints 0
check "$bin/tools/proxguard" proxguard yes simulate
check "$bin/tools/proxguard" proxguard yes classify --depth x --joints 0
check "$bin/tools/proxguard" proxguard yes calibrate --depth x
check "$bin/tools/proxguard" proxguard yes view --depth x --joints 0
check "$bin/tools/proxguard" proxguard yes coverage
check "$bin/tools/proxguardctl" proxguardctl no
check "$bin/tools/proxguard-pxi-sim" proxguard-pxi-sim yes
check "$bin/daemon/proxguardd" proxguardd yes

# a missing subcommand and a bad value are usage errors too, naming what is wrong
run 2 "$bin/tools/proxguard"
grep -q '^Usage' "$tmp/err" || fail "proxguard without a command: no usage line"
run 2 "$bin/tools/proxguard" simulate --monte-carlo 0
grep -q -- '--monte-carlo.*must be an integer in 1..1000000' "$tmp/err" || fail "--monte-carlo 0: rule"
run 2 "$bin/tools/proxguardctl" --timeout -1 status
grep -q -- '--timeout.*must be > 0 seconds' "$tmp/err" || fail "--timeout -1: rule"
run 2 "$bin/tools/proxguard-pxi-sim" --config "$cfg" --listen-port 70000
grep -q -- '--listen-port.*0..65535' "$tmp/err" || fail "--listen-port 70000: rule"
run 2 "$bin/tools/proxguard" view --config "$cfg"
grep -q -- 'give exactly one of --depth and --replay' "$tmp/err" || fail "view without a frame: rule"
run 2 "$bin/tools/proxguard" view --config "$cfg" --depth x
grep -q -- '--depth needs --joints' "$tmp/err" || fail "view --depth without --joints: rule"
run 1 "$bin/tools/proxguard" view --config "$cfg" --depth "$tmp/no-such.pgm" --joints 0,0,0,0,0,0,0
grep -q -- "no-such.pgm: no such file" "$tmp/err" || fail "view --depth of a missing file: not named"
run 1 "$bin/tools/proxguard" view --config "$cfg" --replay "$tmp/no-such-recording"
grep -q -- "no-such-recording/INDEX.txt" "$tmp/err" || fail "view --replay of a missing folder: not named"
# help of a command is its own, generated from its options
run 0 "$bin/tools/proxguard" simulate --help
grep -q -- '--monte-carlo' "$tmp/out" && grep -q -- '--jobs' "$tmp/out" || fail "simulate --help"
run 0 "$bin/tools/proxguardctl" --help
for c in status watch get set reload hold resume record snapshot; do
  grep -q "^ *$c " "$tmp/out" || fail "proxguardctl --help lacks $c"
done
# several sensors: more required than configured is refused, naming the key and the rule (exit 1)
run 1 "$bin/daemon/proxguardd" --config "$src/config/proxguard-two-sensors.yaml" --set "control.socket=$tmp/c.sock" \
  --set monitor.min_sensors=3
grep -qF -- "monitor.min_sensors" "$tmp/err" && grep -qF -- "must be <= the number of configured sensors (2)" "$tmp/err" \
  || { cat "$tmp/err"; fail "proxguardd with min_sensors 3 of 2: not refused by name"; }
echo "command line: 4 programs, help, version, usage errors"
