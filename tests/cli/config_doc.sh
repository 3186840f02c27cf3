#!/usr/bin/env bash
# docs/configuration.md shows the schema the code has.
set -euo pipefail
"$2/tools/gen-config-doc" "$1" --check
