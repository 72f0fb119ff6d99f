#!/usr/bin/env bash
# Tests toolchain/check-layers.sh: a clean tree passes, and each kind of violation is reported.
set -uo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp"/{tracking/core/src,tracking/core/test,hal/camera,sim/scene,comms/dds,board/x,firmware}

echo '#include "nasion/tracking/core/Lie.hpp"' >"$tmp/tracking/core/src/A.cpp"
echo '#include "nasion/tracking/core/Lie.hpp"' >"$tmp/hal/camera/Ok.cpp"
echo '#include <dds/dds.h>' >"$tmp/comms/dds/Ok.cpp"
printf '#include "nasion/tracking/phm/Phm.hpp"\n#include "nasion/hal/camera/Camera.hpp"\n' >"$tmp/sim/scene/Ok.cpp"
printf '#include "nasion/hal/camera/Source.hpp"\nstd::thread t;\n' >"$tmp/firmware/Main.cpp"
echo 'std::thread t;  // threads are fine in unit tests' >"$tmp/tracking/core/test/T.cpp"
if ! out=$("$here/check-layers.sh" "$tmp"); then
  echo "FAIL: clean tree rejected:"; echo "$out"; exit 1
fi

echo '#include "nasion/hal/camera/Source.hpp"' >"$tmp/tracking/core/src/B.cpp"
echo '#include "nasion/comms/dds/Topics.hpp"' >"$tmp/hal/camera/Bad.cpp"
echo '#include <nasion/hal/gpio/Line.hpp>' >"$tmp/comms/dds/Bad.cpp"
echo '#include "nasion/comms/dds/Topics.hpp"' >"$tmp/sim/scene/Bad.cpp"
echo '#include "nasion/sim/scene/Motion.hpp"' >"$tmp/hal/camera/Sim.cpp"
echo 'target_link_libraries(y PRIVATE nasion::sim_scene)' >"$tmp/hal/camera/CMakeLists.txt"
echo '#include <dds/dds.h>' >"$tmp/hal/camera/Dds.cpp"
echo '#include "../../tracking/core/src/Private.hpp"' >"$tmp/hal/camera/Rel.cpp"
echo 'void f() { std::thread t([] {}); }' >"$tmp/tracking/core/src/C.cpp"
echo '#include "nasion/tracking/core/Lie.hpp"' >"$tmp/board/x/Bad.hpp"
echo 'target_link_libraries(x PRIVATE nasion::hal_camera)' >"$tmp/tracking/core/CMakeLists.txt"
echo '#include <dlib/image_processing.h>' >"$tmp/tracking/core/src/D1.cpp"
echo '#include <dlib/image_io.h>' >"$tmp/hal/camera/D2.cpp"

out=$("$here/check-layers.sh" "$tmp")
rc=$?
status=0
[ $rc -eq 1 ] || { echo "FAIL: expected exit 1, got $rc"; status=1; }
for want in "tracking/core/src/B.cpp:1: tracking/ may not include" \
            "hal/camera/Bad.cpp:1: hal/ may not include <nasion/comms/" \
            "comms/dds/Bad.cpp:1: comms/ may not include <nasion/hal/" \
            "sim/scene/Bad.cpp:1: sim/ may not include <nasion/comms/" \
            "hal/camera/Sim.cpp:1: hal/ may not include <nasion/sim/" \
            "hal/camera/CMakeLists.txt:1: hal/ may not link nasion::sim" \
            "hal/camera/Dds.cpp:1: only comms/ includes DDS headers" \
            "hal/camera/Rel.cpp:1: relative include" \
            "tracking/core/src/C.cpp:1: only firmware/ starts threads" \
            "board/x/Bad.hpp:1: board/ may not include" \
            "tracking/core/CMakeLists.txt:1: tracking/ may not link nasion::hal" \
            "hal/camera/D2.cpp: dlib headers are included in 2 files" \
            "check-layers: 13 violation(s)"; do
  grep -qF "$want" <<<"$out" || { echo "FAIL: missing report: $want"; status=1; }
done
[ $status -eq 0 ] && echo "test-check-layers: ok" || echo "$out"
exit $status
