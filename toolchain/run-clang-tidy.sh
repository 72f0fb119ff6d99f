#!/usr/bin/env bash
# A focused clang-tidy run (toolchain/.clang-tidy) over the project's own sources, using the
# compile database of a configured build (default build/ci). Tests and the live k4a backend
# (not built without the SDK) are left out. Fails on any finding.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build/ci}
cd "$root"
[ -f "$build/compile_commands.json" ] || { echo "run-clang-tidy: no $build/compile_commands.json"; exit 2; }
mapfile -t files < <(git ls-files '*.cpp' | grep -vE '(^|/)tests?/|/test/|^hal/camera/k4a/' | sort)
out=$(printf '%s\n' "${files[@]}" | xargs -P 2 -n 4 clang-tidy -p "$build" --quiet 2>/dev/null |
      grep -E "^$root/.*(warning|error):" | sort -u)
if [ -n "$out" ]; then
  echo "$out"
  echo "run-clang-tidy: $(wc -l <<<"$out") finding(s) in ${#files[@]} files"
  exit 1
fi
echo "run-clang-tidy: ${#files[@]} files clean"
