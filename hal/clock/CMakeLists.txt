# hal/clock: device clock -> host CLOCK_MONOTONIC mapping, estimated online.
nasion_add_library(hal_clock SOURCES src/ClockMapper.cpp)
nasion_add_unit_test(hal.clock SOURCES test/ClockMapperTest.cpp LIBS nasion::hal_clock)
