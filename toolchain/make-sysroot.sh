#!/usr/bin/env bash
# Extracts Debian bookworm's arm64 packages (toolchain/packages-arm64.txt and their dependencies)
# into a sysroot for the cross-aarch64 preset (toolchain/cmake/aarch64-linux-gnu.cmake):
#   toolchain/make-sysroot.sh [DIR]      (default build/sysroot-aarch64)
# mmdebstrap's extract variant unpacks the .debs without running anything of arm64, and without
# touching the host's dpkg database. Two things dpkg's maintainer scripts would have done are done
# here: absolute symlinks are made relative to the sysroot (libz.so -> /lib/...), and the BLAS and
# LAPACK alternatives get their links. Idempotent: a sysroot made from the same list is kept.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dir=${1:-$root/build/sysroot-aarch64}
list=$root/toolchain/packages-arm64.txt
stamp=$(sha256sum "$list" | cut -d' ' -f1)
if [ -f "$dir/.nasion-sysroot" ] && [ "$(cat "$dir/.nasion-sysroot")" = "$stamp" ]; then
  echo "make-sysroot: $dir is current"
  exit 0
fi

pkgs=()
while read -r line; do
  pkg=${line%%#*}
  pkg=${pkg//[[:space:]]/}
  [ -n "$pkg" ] && pkgs+=("$pkg")
done <"$list"
include=$(IFS=,; echo "${pkgs[*]}")

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
rm -rf "$dir.new"
mkdir -p "$(dirname "$dir")"
$sudo mmdebstrap --quiet --variant=extract --arch=arm64 --include="$include" bookworm "$dir.new" \
  "deb http://deb.debian.org/debian bookworm main" \
  "deb http://deb.debian.org/debian bookworm-updates main" \
  "deb http://deb.debian.org/debian-security bookworm-security main"
[ -n "$sudo" ] && $sudo chown -R "$(id -u):$(id -g)" "$dir.new"

# Absolute symlinks point into the host; make them relative (within the sysroot).
while IFS= read -r -d '' link; do
  target=$(readlink "$link")
  case $target in
    /*) ln -sfn "$(realpath -m --relative-to="$(dirname "$link")" "$dir.new$target")" "$link" ;;
  esac
done < <(find "$dir.new" -type l -print0)

# update-alternatives' links of libblas/liblapack (their postinst, not run by an extraction).
lib=$dir.new/usr/lib/aarch64-linux-gnu
for alt in blas lapack; do
  for f in "$lib/$alt"/lib*.so*; do
    [ -e "$f" ] || continue
    name=$(basename "$f")
    [ -e "$lib/$name" ] || ln -s "$alt/$name" "$lib/$name"
  done
done

echo "$stamp" >"$dir.new/.nasion-sysroot"
rm -rf "$dir"
mv "$dir.new" "$dir"
echo "make-sysroot: $dir ($(du -sh "$dir" | cut -f1))"
