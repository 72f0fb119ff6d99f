#!/usr/bin/env bash
# Installs the Debian bookworm packages nasion needs, and nothing else.
#   toolchain/bootstrap.sh          packages to build and run the box
#   toolchain/bootstrap.sh --test   the same plus what the test suite needs
#   toolchain/bootstrap.sh --bench  the same plus what the heavy benchmarks need (not CI)
#   toolchain/bootstrap.sh --cross  the build packages, the aarch64 cross toolchain and qemu-user
#                                   (packages-cross.txt), and the arm64 sysroot (make-sysroot.sh)
#   toolchain/bootstrap.sh --deb    the build packages and what the Debian package's tests need
# Idempotent: when every package is already installed it changes nothing and does not touch apt.
# Works on any Debian architecture (amd64, arm64): package names carry no architecture.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

lists=("$here/packages-build.txt")
case "${1:-}" in
  --test) lists+=("$here/packages-test.txt") ;;
  --bench) lists+=("$here/packages-bench.txt") ;;
  --cross) lists+=("$here/packages-cross.txt") ;;
  --deb) lists+=("$here/packages-deb.txt") ;;
  "") ;;
  *) echo "usage: $0 [--test|--bench|--cross|--deb]" >&2; exit 2 ;;
esac

wanted=()
for list in "${lists[@]}"; do
  while read -r line; do
    pkg=${line%%#*}
    pkg=${pkg//[[:space:]]/}
    [ -n "$pkg" ] && wanted+=("$pkg")
  done <"$list"
done

# Debian's npm only when the machine has none: it conflicts with a Node.js installed otherwise.
if [ "${1:-}" = "--bench" ] && ! command -v npm >/dev/null 2>&1; then wanted+=(npm); fi

missing=()
for pkg in "${wanted[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [ "$status" = "install ok installed" ] || missing+=("$pkg")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "bootstrap: all ${#wanted[@]} packages present"
else
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  echo "bootstrap: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The arm64 libraries of the cross build: a sysroot, not multiarch (toolchain/make-sysroot.sh).
if [ "${1:-}" = "--cross" ]; then "$here/make-sysroot.sh"; fi
