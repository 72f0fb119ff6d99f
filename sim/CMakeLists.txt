# sim/: the synthetic world (subjects, scene, sensor model, session writer) behind `nasion synth`,
# the hil tests and the benchmarks. May use tracking/ and hal/; nothing in tracking/, hal/ or comms/
# uses it (toolchain/check-layers.sh).
add_subdirectory(raster)
add_subdirectory(scene)
add_subdirectory(sensor)
add_subdirectory(subject)
add_subdirectory(session)
