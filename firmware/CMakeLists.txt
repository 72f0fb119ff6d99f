# firmware/: the service and the `nasion` CLI. The only layer that wires several layers together
# and the only one that starts threads.
add_subdirectory(session)
add_subdirectory(pipeline)
add_subdirectory(cli)
