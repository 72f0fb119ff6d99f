#!/usr/bin/env bash
# The README's two commands.
#   toolchain/run.sh main   install what is missing, build (release), run the main job
#   toolchain/run.sh test   install what is missing, build, and pass every check CI runs
# Both are idempotent and work from any directory.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

stage_start=0
stage() { stage_start=$SECONDS; echo; echo "== $* =="; }
stage_done() { echo "-- $((SECONDS - stage_start)) s"; }

build() {  # build PRESET
  cmake --preset "$1" >/dev/null
  cmake --build --preset "$1"
}

main_job() {
  stage "bootstrap"; toolchain/bootstrap.sh; stage_done
  stage "build (release)"; build release; stage_done
  local nasion=build/release/firmware/cli/nasion
  # The pipeline (recorded session -> tracker -> DDS) lands with issues 4, 5 and 8. Until then the main
  # job runs the most complete slice that exists: a device calibration through the Kinect camera
  # model in every mode, a recording through the playback source, and the speed of both. It
  # prints no pose: none is computed yet.
  stage "nasion inspect: factory calibration, every depth mode and color resolution"
  "$nasion" inspect tests/data/calibration/k4a-device-a.json
  stage_done
  stage "nasion inspect: an Azure Kinect recording"
  "$nasion" inspect tests/data/mkv/color-imu-trigger.mkv
  stage_done
  stage "nasion landmarks: 68-point face landmarks on a portrait"
  "$nasion" landmarks tests/data/faces/astronaut.png
  stage_done
  stage "nasion bench core"
  "$nasion" bench core
  stage_done
  stage "nasion bench playback (2160p MJPEG + NFOV depth)"
  "$nasion" bench playback --iterations 150
  stage_done
  stage "nasion bench jpeg"
  "$nasion" bench jpeg --iterations 5
  stage_done
  stage "nasion bench dds (HeadPose between two processes on loopback)"
  "$nasion" bench dds --iterations 500
  stage_done
}

test_job() {
  local t0=$SECONDS
  stage "bootstrap (build + test packages)"; toolchain/bootstrap.sh --test; stage_done
  stage "layering check"; toolchain/check-layers.sh; stage_done
  stage "format check"; toolchain/check-format.sh; stage_done
  stage "build (ci: -O2, assertions, -Werror)"; build ci; stage_done
  stage "tests: unit, hil, integration, fuzz corpus replay"; ctest --preset ci; stage_done
  stage "clang-tidy (focused, toolchain/.clang-tidy)"; toolchain/run-clang-tidy.sh build/ci; stage_done
  stage "build (asan: ASan+UBSan)"; build asan; stage_done
  stage "unit tests under ASan+UBSan"; ctest --preset asan; stage_done
  stage "build (fuzz: clang libFuzzer)"; build fuzz; stage_done
  stage "fuzz smoke"; ctest --preset fuzz; stage_done
  echo
  echo "all checks passed in $((SECONDS - t0)) s"
}

case "${1:-}" in
  main) main_job ;;
  test) test_job ;;
  *) echo "usage: $0 main|test" >&2; exit 2 ;;
esac
