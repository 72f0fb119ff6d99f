# comms/: DDS (Cyclone DDS C API), topics, QoS and ROS 2 mirrors. The only code that includes DDS
# headers. May use tracking/core types only.
add_subdirectory(dds)
