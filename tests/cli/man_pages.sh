#!/usr/bin/env bash
# The manual pages help2man generates at build time (cmake/ManPages.cmake): one per program in
# <build>/man/man<section>/<program>.<section>.gz (proxguardd in section 8, the others in 1),
# gzipped without a name or time stamp (gzip -n), with the title and NAME line of the program;
# man renders each without a warning (what lintian's groff-message checks); and the rendered
# page names every option of the program's --help and of each subcommand's --help.
set -euo pipefail
tool=$1; src=$2; bin=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
if ! grep -qx 'PROXGUARD_MAN_PAGES:BOOL=ON' "$bin/CMakeCache.txt"; then
  echo "PROXGUARD_MAN_PAGES is off in this build: skipped"; exit 77
fi
command -v man > /dev/null || { echo "man not installed: skipped"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }

# options PROGRAM ARGS...: the long options of `PROGRAM ARGS... --help`, one per line
options() { "$@" --help | grep -oE -- '--[a-z][a-z0-9-]+' | sort -u; }
# subcommands PROGRAM ARGS...: the names under "Subcommands:" in the help
subcommands() { "$@" --help | sed -n '/^Subcommands:$/,/^$/p' | sed -n 's/^  \([a-z][a-z0-9_-]*\) .*/\1/p'; }

pages=0
for entry in daemon/proxguardd:8 tools/proxguard:1 tools/proxguardctl:1 tools/proxguard-pxi-sim:1; do
  exe=$bin/${entry%:*}; section=${entry#*:}; name=$(basename "$exe")
  page=$bin/man/man$section/$name.$section.gz
  [ -f "$page" ] || fail "no manual page $page"
  gzip -t "$page" || fail "$page is not gzip"
  # gzip header: byte 3 (flags) without FNAME (8), bytes 4-7 (mtime) zero
  read -r -a head <<< "$(od -An -tu1 -N8 "$page")"
  [ $((head[3] & 8)) -eq 0 ] && [ "${head[4]}${head[5]}${head[6]}${head[7]}" = 0000 ] \
    || fail "$page: gzip header has a name or time stamp (not gzip -n)"
  zcat "$page" > "$tmp/$name.roff"
  grep -q "^\.TH $(tr '[:lower:]' '[:upper:]' <<< "$name") \"$section\"" "$tmp/$name.roff" \
    || { head -5 "$tmp/$name.roff"; fail "$name: no .TH line for section $section"; }
  LC_ALL=C.UTF-8 MANWIDTH=80 man --warnings -E UTF-8 -l -Tutf8 -Z "$page" > /dev/null 2> "$tmp/warn" || true
  [ ! -s "$tmp/warn" ] || { cat "$tmp/warn"; fail "$name: man reports warnings"; }
  LC_ALL=C.UTF-8 MANWIDTH=200 man -l "$page" 2> /dev/null | col -bx > "$tmp/$name.txt"
  grep -Eq "^ +$name - [a-z]" "$tmp/$name.txt" || { head -20 "$tmp/$name.txt"; fail "$name: no NAME line"; }
  # every option of the program and of its subcommands (two levels) is in the page
  want=$(options "$exe")
  for sub in $(subcommands "$exe"); do
    grep -q "^ *$name $sub\$" "$tmp/$name.txt" || fail "$name: no section for subcommand $sub"
    want+=$'\n'$(options "$exe" "$sub")
    for subsub in $(subcommands "$exe" "$sub"); do
      grep -q "^ *$name $sub $subsub\$" "$tmp/$name.txt" || fail "$name: no section for $sub $subsub"
      want+=$'\n'$(options "$exe" "$sub" "$subsub")
    done
  done
  n=0
  for opt in $(sort -u <<< "$want"); do
    grep -qF -- "$opt" "$tmp/$name.txt" || fail "$name.$section does not name $opt"
    n=$((n + 1))
  done
  [ "$n" -ge 2 ] || fail "$name: only $n options found in its --help"
  echo "$name.$section: $n options"
  pages=$((pages + 1))
done
echo "man pages: $pages ok"
