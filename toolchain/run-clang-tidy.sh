#!/usr/bin/env bash
# A focused clang-tidy run (toolchain/.clang-tidy) over the project's own sources, using the
# compile database of a configured build (default build/ci). Tests and the live k4a backend
# (not built without the SDK) are left out. Fails on any finding.
#   toolchain/run-clang-tidy.sh [BUILD]                  every translation unit (about 8 minutes
#                                                        on 2 cores: `toolchain/run.sh tidy`)
#   toolchain/run-clang-tidy.sh [BUILD] --since REV      only the translation units that changed
#                                                        since REV: a changed .cpp, or one whose
#                                                        compiled dependencies (ninja's deps log of
#                                                        BUILD, so BUILD must be built) include a
#                                                        changed header. CI uses the commit in
#                                                        toolchain/clang-tidy-baseline, the last
#                                                        one at which the full run was clean.
#   --list                                               print the translation units, run nothing
# When REV is not in the clone (a shallow clone) the run is a full one.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=$root/build/ci
since=""
list_only=0
while [ $# -gt 0 ]; do
  case "$1" in
    --since) since=${2:?--since needs a revision}; shift 2 ;;
    --list) list_only=1; shift ;;
    *) build=$1; shift ;;
  esac
done
cd "$root"
[ -f "$build/compile_commands.json" ] || { echo "run-clang-tidy: no $build/compile_commands.json"; exit 2; }
mapfile -t files < <(git ls-files '*.cpp' | grep -vE '(^|/)tests?/|/test/|^hal/camera/k4a/' | sort)
scope="every translation unit"
if [ -n "$since" ]; then
  if ! git rev-parse -q --verify "$since^{commit}" >/dev/null; then
    echo "run-clang-tidy: $since is not in this clone: a full run"
  else
    base=$(git rev-parse --short "$since")
    mapfile -t files < <(
      python3 - "$root" "$build" "$since" "${files[@]}" <<'EOF'
import os, subprocess, sys
root, build, since, *candidates = sys.argv[1:]
changed = {os.path.realpath(os.path.join(root, p)) for p in subprocess.run(
    ["git", "-C", root, "diff", "--name-only", since, "--"], capture_output=True, text=True,
    check=True).stdout.split()}
deps = subprocess.run(["ninja", "-C", build, "-t", "deps"], capture_output=True, text=True).stdout
# ninja -t deps: "<object>: #deps N, ..." then one indented dependency per line, the source first.
by_source, current = {}, None
for line in deps.splitlines():
    if line and not line[0].isspace():
        current = None
    elif line.strip():
        path = os.path.realpath(os.path.join(build, line.strip()))
        if current is None:
            current = by_source.setdefault(path, set())
        current.add(path)
for rel in candidates:
    src = os.path.realpath(os.path.join(root, rel))
    # A source the deps log has never seen (not built yet) is checked: better one too many.
    if src in changed or src not in by_source or by_source[src] & changed:
        print(rel)
EOF
    )
    scope="the translation units changed since $base"
  fi
fi
if [ ${#files[@]} -eq 0 ]; then
  echo "run-clang-tidy: no translation unit changed since ${base:-$since}"
  exit 0
fi
[ "$list_only" = 1 ] && { printf '%s\n' "${files[@]}"; exit 0; }
out=$(printf '%s\n' "${files[@]}" | xargs -P 2 -n 4 clang-tidy -p "$build" --quiet 2>/dev/null |
      grep -E "^$root/.*(warning|error):" | sort -u)
if [ -n "$out" ]; then
  echo "$out"
  echo "run-clang-tidy: $(wc -l <<<"$out") finding(s) in ${#files[@]} files ($scope)"
  exit 1
fi
echo "run-clang-tidy: ${#files[@]} files clean ($scope)"
