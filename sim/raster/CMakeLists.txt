# sim/raster: the software rasteriser (a visibility buffer through the Kinect lens model) and its
# shading.
nasion_add_library(sim_raster SOURCES src/Raster.cpp src/Shade.cpp PUBLIC_DEPS nasion::tracking_core)
nasion_add_unit_test(sim.raster SOURCES test/RasterTest.cpp LIBS nasion::sim_raster nasion::sim_scene)
