# comms/: DDS (Cyclone DDS C API), topics, QoS and ROS 2 mirrors; OpenIGTLink (igtl/). The only
# code that includes DDS or OpenIGTLink headers. May use tracking/core types only.
add_subdirectory(dds)
add_subdirectory(igtl)
