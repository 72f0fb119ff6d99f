#!/usr/bin/env bash
# The Debian package's install test (toolchain/run.sh deb):
#   toolchain/test-package.sh nasion_<version>_amd64.deb HOST_NASION
# A scratch bookworm root (mmdebstrap, minbase plus the package's Depends, in build/package-root;
# kept between runs) gets the package with dpkg, chrooted, so that its maintainer scripts really
# run. Checked: the files and conffiles; the nasion user and its groups (gpio created); the
# installed nasion runs, takes /etc/nasion/cyclonedds.xml as its DDS profile by default and
# $CYCLONEDDS_URI over it, and replays a session as the nasion user; `dpkg --remove` while a
# nasion process runs leaves none, and no file outside /etc and /var/lib/nasion; purge leaves
# none there either.
# Why a chroot and not systemd-nspawn: this machine's PID 1 is not systemd (no unit can be
# started; the unit file is checked by WatchdogTest and lintian), and a chroot runs the real
# maintainer scripts with the real Debian dependencies, which `dpkg -x` would not.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
deb=$(realpath "$1")
host=$(realpath "$2")
R=$root/build/package-root
fail=0
check() {  # check DESCRIPTION COMMAND...: one line per check
  if "${@:2}" >/dev/null 2>&1; then echo "  ok    $1"; else echo "  FAIL  $1"; fail=1; fi
}

depends=$(dpkg-deb -f "$deb" Depends | sed 's/([^)]*)//g; s/|[^,]*//g; s/ //g')
stamp=$(echo "$depends" | sha256sum | cut -d' ' -f1)
if [ ! -f "$R/.nasion-root" ] || [ "$(cat "$R/.nasion-root")" != "$stamp" ]; then
  rm -rf "$R"
  mmdebstrap --quiet --variant=minbase --include="$depends,procps" bookworm "$R" \
    "deb http://deb.debian.org/debian bookworm main" \
    "deb http://deb.debian.org/debian-security bookworm-security main"
  echo "$stamp" >"$R/.nasion-root"
fi
# A clean slate: the package gone, with what it left.
chroot "$R" dpkg --purge nasion >/dev/null 2>&1 || true
rm -rf "$R/var/lib/nasion" "$R/etc/nasion" "$R/tmp/nasion-test"
mkdir -p "$R/proc"
mountpoint -q "$R/proc" || mount -t proc proc "$R/proc"
trap 'umount "$R/proc" 2>/dev/null || true' EXIT

# Every path of the root but the volatile ones and the package managers' own records: dpkg's
# database, and deb-systemd-helper's enabled/masked state of the unit (/var/lib/systemd/
# deb-systemd-helper-*), which every Debian service keeps from remove until purge.
listing() {
  (cd "$R" && find . -xdev \( -path ./proc -o -path ./tmp -o -path ./var/cache -o -path ./var/log \
     -o -path ./var/lib/dpkg -o -path ./var/lib/apt -o -path ./run \
     -o -path './var/lib/systemd/deb-systemd-helper-*' \) -prune -o -print | sort)
}
listing >"$R/tmp/before.txt"

echo "install: dpkg -i $(basename "$deb") in $R"
cp "$deb" "$R/tmp/nasion.deb"
chroot "$R" dpkg -i /tmp/nasion.deb
check "binary /usr/bin/nasion" test -x "$R/usr/bin/nasion"
check "systemd unit (Type=notify, WatchdogSec)" grep -q '^WatchdogSec=' "$R/lib/systemd/system/nasion.service"
check "udev rules" test -f "$R/lib/udev/rules.d/99-azure-kinect.rules"
check "BlazeFace model" test -s "$R/usr/share/nasion/models/face_detection_front_128x128_barracuda.onnx"
check "dlib's 68-point model (libdlib-data)" test -s "$R/usr/share/dlib/shape_predictor_68_face_landmarks.dat"
check "boards' examples" test -f "$R/usr/share/nasion/board/raspberry-pi-5/nasion.yaml"
check "/etc/nasion/nasion.yaml a conffile" grep -q "^ /etc/nasion/nasion.yaml " <(chroot "$R" dpkg-query -W -f='${Conffiles}\n' nasion)
check "/etc/nasion/cyclonedds.xml a conffile" grep -q "^ /etc/nasion/cyclonedds.xml " <(chroot "$R" dpkg-query -W -f='${Conffiles}\n' nasion)
check "user nasion (system)" chroot "$R" getent passwd nasion
for g in video plugdev gpio; do
  check "nasion in group $g" grep -qw "$g" <(chroot "$R" id -nG nasion)
done
check "/var/lib/nasion owned by nasion" test "$(chroot "$R" stat -c %U /var/lib/nasion)" = nasion
check "unit enabled (multi-user.target.wants)" test -L "$R/etc/systemd/system/multi-user.target.wants/nasion.service"
check "every shared library found (ldd)" bash -c "! chroot '$R' ldd /usr/bin/nasion | grep -q 'not found'"
check "nasion --help runs" chroot "$R" /usr/bin/nasion --help

# The DDS profile: installed, the default is /etc/nasion/cyclonedds.xml (generic-x86-64's, whose
# interface enp1s0 this machine lacks: Cyclone names it when it fails); $CYCLONEDDS_URI wins.
out=$(chroot "$R" env -u CYCLONEDDS_URI /usr/bin/nasion echo device_status --count 1 --timeout-s 1 2>&1 || true)
check "installed default profile is /etc/nasion/cyclonedds.xml" grep -q "enp1s0\|/etc/nasion/cyclonedds.xml" <<<"$out"
lo=file:///usr/share/nasion/board/loopback/cyclonedds.xml
out=$(chroot "$R" env CYCLONEDDS_URI=$lo /usr/bin/nasion echo device_status --count 1 --timeout-s 1 2>&1 || true)
check "\$CYCLONEDDS_URI respected" bash -c "! grep -q enp1s0 <<<'$out'"

# The service's command as the service's user, on a replayed session: poses come out, exit 0.
session=$root/build/package-test/session
if [ ! -f "$session/subject.phm" ]; then
  "$host" synth --out "$session" --preset protocol --duration-s 6 --subject 0 >/dev/null
fi
mkdir -p "$R/tmp/nasion-test"
cp -r "$session" "$R/tmp/nasion-test/session"
chroot "$R" chown -R nasion "/tmp/nasion-test"
sed -e 's|^  replay: .*|  replay: /tmp/nasion-test/session|' \
    "$R/usr/share/nasion/board/loopback/nasion.yaml" >"$R/tmp/nasion-test/nasion.yaml"
run_rc=0
chroot --userspec=nasion:plugdev "$R" env CYCLONEDDS_URI=$lo /usr/bin/nasion run \
  --config /tmp/nasion-test/nasion.yaml --poses-out /tmp/nasion-test/poses.csv \
  >"$root/build/package-test/run.log" 2>&1 || run_rc=$?
check "nasion run (as nasion) replays the session, exit 0" test "$run_rc" = 0
check "it published poses" test "$(wc -l <"$R/tmp/nasion-test/poses.csv")" -gt 30
tail -n 5 "$root/build/package-test/run.log" | sed 's/^/        /'

# A nasion process that would outlive the test by far (echo waits 120 s) while the package is
# removed: postrm stops it.
chroot --userspec=nasion:plugdev "$R" env CYCLONEDDS_URI=$lo /usr/bin/nasion echo device_status \
  --timeout-s 120 >/dev/null 2>&1 &
echo_pid=$!
sleep 1
check "a nasion process runs before the removal" kill -0 "$echo_pid"
# Files the service writes while it runs belong to /var/lib/nasion: put one there, and a conffile
# edit in /etc, both of which must survive the removal.
echo "edited" >>"$R/etc/nasion/nasion.yaml"
chroot --userspec=nasion:nasion "$R" touch /var/lib/nasion/rig.json
echo "remove: dpkg --remove nasion (while nasion runs)"
chroot "$R" dpkg --remove nasion
sleep 1
check "no nasion process after the removal" bash -c "! kill -0 $echo_pid 2>/dev/null"
wait "$echo_pid" 2>/dev/null || true
listing >"$R/tmp/after.txt"
left=$(comm -13 "$R/tmp/before.txt" "$R/tmp/after.txt" | grep -v '^\./etc\(/\|$\)' | grep -v '^\./var/lib/nasion\(/\|$\)' || true)
check "no file left outside /etc and /var/lib/nasion" test -z "$left"
[ -z "$left" ] || echo "$left" | sed 's/^/        left: /'
check "the edited conffile kept" grep -q edited "$R/etc/nasion/nasion.yaml"
check "/var/lib/nasion kept" test -f "$R/var/lib/nasion/rig.json"
echo "purge: dpkg --purge nasion"
chroot "$R" dpkg --purge nasion
check "purge: /etc/nasion gone" test ! -e "$R/etc/nasion"
check "purge: /var/lib/nasion gone" test ! -e "$R/var/lib/nasion"

[ "$fail" = 0 ] || { echo "test-package: FAILED"; exit 1; }
echo "test-package: passed"
