#!/usr/bin/env bash
# Fails when a C++ file of ours differs from toolchain/.clang-format. With --fix, rewrites them.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
mapfile -t files < <(find tracking hal sim comms board firmware tests -type f \
  \( -name '*.hpp' -o -name '*.cpp' -o -name '*.h' -o -name '*.c' \) -not -path '*/build/*' | sort)
if [ "${1:-}" = "--fix" ]; then
  clang-format --style=file:toolchain/.clang-format -i "${files[@]}"
  exit 0
fi
if clang-format --style=file:toolchain/.clang-format --dry-run -Werror "${files[@]}"; then
  echo "check-format: ${#files[@]} files ok"
else
  echo "check-format: run toolchain/check-format.sh --fix"
  exit 1
fi
