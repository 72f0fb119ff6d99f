#!/usr/bin/env bash
# Enforces the layering of ARCHITECTURE.md, section 2, over a source tree:
#   tracking/  includes nothing of ours outside tracking/
#   hal/       may include tracking/core, never comms/ (nor firmware/, board/, sim/)
#   comms/     may include tracking/core, never hal/ (nor firmware/, board/, sim/)
#   sim/       the synthetic world: may include tracking/ and hal/, never comms/, firmware/, board/
#   board/     data and tables only: includes nothing of ours outside board/
#   firmware/  wires layers together; tests/ may include anything
# plus: only firmware/ starts threads (unit tests excepted), only comms/ includes DDS and
# OpenIGTLink headers,
# dlib's headers appear in one translation unit,
# no relative include climbs out of its folder, and CMake link lines follow the same rules.
# Usage: check-layers.sh [ROOT]. Prints one line per violation; exits 1 if there is any.
set -uo pipefail
root=${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
cd "$root" || exit 2

violations=0
report() { echo "$1: $2"; violations=$((violations + 1)); }

# allowed "<layer>" -> regex of the nasion/ include prefixes it may use
allowed_for() {
  case "$1" in
    tracking) echo '^nasion/tracking/' ;;
    hal) echo '^nasion/(hal|tracking/core)/' ;;
    comms) echo '^nasion/(comms|tracking/core)/' ;;
    sim) echo '^nasion/(sim|tracking|hal)/' ;;
    board) echo '^nasion/board/' ;;
    *) echo '.' ;;
  esac
}
forbidden_links_for() {
  case "$1" in
    tracking) echo 'nasion::(hal|sim|comms|board|firmware)' ;;
    hal) echo 'nasion::(sim|comms|firmware)' ;;
    comms) echo 'nasion::(hal|sim|firmware)' ;;
    sim) echo 'nasion::(comms|board|firmware)' ;;
    board) echo 'nasion::(tracking|hal|sim|comms|firmware)' ;;
    *) echo '' ;;
  esac
}

for layer in tracking hal sim comms board firmware; do
  [ -d "$layer" ] || continue
  allowed=$(allowed_for "$layer")
  while IFS= read -r -d '' f; do
    n=0
    while IFS= read -r line; do
      n=$((n + 1))
      [[ $line =~ ^[[:space:]]*#[[:space:]]*include[[:space:]]*[\<\"]([^\>\"]+)[\>\"] ]] || continue
      inc=${BASH_REMATCH[1]}
      if [[ $inc == nasion/* ]] && ! [[ $inc =~ $allowed ]]; then
        report "$f:$n" "$layer/ may not include <$inc>"
      fi
      if [[ $inc == ../* || $inc == */../* ]]; then
        report "$f:$n" "relative include \"$inc\" climbs out of its folder; include the unit's public header"
      fi
      if [[ $inc == dds/* || $inc == dds.h ]] && [ "$layer" != comms ]; then
        report "$f:$n" "only comms/ includes DDS headers (<$inc>)"
      fi
      if [[ $inc == igtl* ]] && [ "$layer" != comms ]; then
        report "$f:$n" "only comms/ includes OpenIGTLink headers (<$inc>)"
      fi
    done <"$f"
    if [ "$layer" != firmware ] && [[ $f != */test/* ]]; then
      while IFS=: read -r ln _; do
        report "$f:$ln" "only firmware/ starts threads"
      done < <(grep -nE 'std::(j?thread|async)\b|pthread_create' "$f" | grep -vE '^[0-9]+:[[:space:]]*//')
    fi
  done < <(find "$layer" -type f \( -name '*.hpp' -o -name '*.h' -o -name '*.cpp' -o -name '*.c' \) -print0)

  forbidden=$(forbidden_links_for "$layer")
  if [ -n "$forbidden" ]; then
    while IFS= read -r -d '' f; do
      while IFS=: read -r ln _; do
        report "$f:$ln" "$layer/ may not link $(grep -oE "$forbidden" <(sed -n "${ln}p" "$f") | head -1)"
      done < <(grep -nE "$forbidden" "$f" | grep -vE '^[0-9]+:[[:space:]]*#')
    done < <(find "$layer" -name CMakeLists.txt -print0)
  fi
done

# dlib's headers are heavy: they stay in one translation unit.
mapfile -t dlib_users < <(grep -rlE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]dlib/' \
  --include='*.cpp' --include='*.hpp' --include='*.h' tracking hal sim comms board firmware 2>/dev/null | sort)
if [ "${#dlib_users[@]}" -gt 1 ]; then
  for f in "${dlib_users[@]}"; do report "$f" "dlib headers are included in ${#dlib_users[@]} files; keep them in one translation unit"; done
fi

if [ "$violations" -ne 0 ]; then
  echo "check-layers: $violations violation(s)"
  exit 1
fi
echo "check-layers: ok"
