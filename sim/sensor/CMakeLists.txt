# sim/sensor: the synthetic devices' sensor model (depth and color noise, exposure, motion blur,
# flying pixels, frame drops).
nasion_add_library(sim_sensor SOURCES src/Noise.cpp src/Color.cpp src/Depth.cpp src/Drops.cpp
  PUBLIC_DEPS nasion::sim_raster)
nasion_add_unit_test(sim.sensor SOURCES test/SensorTest.cpp LIBS nasion::sim_sensor)
