#!/usr/bin/env bash
# cross.poses: the same synthetic session tracked by the x86-64 nasion and by the aarch64 nasion
# under qemu-user gives the same poses (compare-poses.py: 1e-3 mm, 1e-4 deg).
#   cross-poses.sh WORK_DIR HOST_NASION TARGET_NASION EMULATOR...
# The session is rendered once by the host binary (2 s of the protocol preset, 60 capture pairs)
# and kept in WORK_DIR. Exits 77 (skipped) when there is no host binary to compare with.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
work=$1 host=$2 target=$3
shift 3
if [ ! -x "$host" ]; then
  echo "cross-poses: no x86-64 nasion at $host (build the release preset first)"
  exit 77
fi
mkdir -p "$work"
if [ ! -f "$work/session/subject.phm" ]; then
  "$host" synth --out "$work/session" --preset protocol --duration-s 2 --subject 0 >"$work/synth.log"
fi
t0=$SECONDS
"$host" track "$work/session" --out "$work/x86-64.csv" >"$work/track-x86-64.log"
t1=$SECONDS
"$@" "$target" track "$work/session" --out "$work/aarch64.csv" >"$work/track-aarch64.log"
t2=$SECONDS
echo "cross-poses: tracked in $((t1 - t0)) s on x86-64, $((t2 - t1)) s on aarch64 under qemu"
python3 "$here/compare-poses.py" "$work/x86-64.csv" "$work/aarch64.csv" --tol-mm 1e-3 --tol-deg 1e-4
