# tracking/: pure algorithms. Includes nothing of ours outside tracking/ (checked by
# toolchain/check-layers.sh), starts no threads, touches no devices.
add_subdirectory(core)
add_subdirectory(phm)
add_subdirectory(landmarks)
add_subdirectory(stereo)
add_subdirectory(depth)
add_subdirectory(fusion)
add_subdirectory(filter)
add_subdirectory(track)
add_subdirectory(eval)
add_subdirectory(enroll)
add_subdirectory(calib)
