# hal/: devices and recordings (camera: live / recorded / synthetic; gpio; usb; clock).
# May use tracking/core types only. Units are added here as they land (issues 3, 4 and 7).
