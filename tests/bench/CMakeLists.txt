# bench: benchmarks that need packages the box does not (toolchain/packages-bench.txt); built
# only with -DNASION_BENCH=ON (toolchain/run.sh bench), never in CI. The box's own benchmarks are
# `nasion bench ...`.
option(NASION_BENCH "Build the benchmarks that need Open3D (toolchain/run.sh bench)" OFF)
if(NOT NASION_BENCH OR NASION_FUZZ)
  return()
endif()
find_package(Open3D REQUIRED)
find_path(NASION_NANOFLANN_INCLUDE nanoflann.hpp REQUIRED)
add_executable(bench_icp IcpBench.cpp)
target_include_directories(bench_icp PRIVATE ${NASION_NANOFLANN_INCLUDE})
target_link_libraries(bench_icp PRIVATE nasion::firmware_pipeline nasion::hal_camera_recorded
  nasion::tracking_eval Open3D::Open3D)
nasion_find_opencv(core imgproc imgcodecs dnn)
add_executable(bench_detect DetectBench.cpp)
target_link_libraries(bench_detect PRIVATE nasion::firmware_pipeline nasion::hal_camera_recorded
  nasion::tracking_eval OpenCV::dnn OpenCV::imgcodecs OpenCV::imgproc OpenCV::core)
