#!/usr/bin/env bash
# Rewrites firmware/README.md's table of configuration keys from the parser's own table
# (`nasion run --print-config-keys`; unit.firmware.config checks they agree). Usage:
#   toolchain/update-config-table.sh [path/to/nasion]   (default build/ci/firmware/cli/nasion)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
nasion=${1:-$root/build/ci/firmware/cli/nasion}
table=$("$nasion" run --print-config-keys)
python3 - "$root/firmware/README.md" "$table" <<'PY'
import sys
path, table = sys.argv[1], sys.argv[2]
s = open(path, encoding="utf-8").read()
b, e = "<!-- config-keys: begin -->\n", "<!-- config-keys: end -->"
i, j = s.index(b) + len(b), s.index(e)
open(path, "w", encoding="utf-8").write(s[:i] + table.rstrip("\n") + "\n" + s[j:])
PY
