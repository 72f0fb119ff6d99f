// Raspberry Pi 5 (4x Cortex-A76). GPIO through the RP1 (libgpiod chip label "pinctrl-rp1";
// gpiochip4 on kernels before 6.6.45, gpiochip0 after). Lines use the 40-pin header names.
#pragma once

#include "nasion/board/Board.hpp"

namespace nasion::board {

inline constexpr BoardSpec kRaspberryPi5{
    .name = "raspberry-pi-5",
    .description = "Raspberry Pi 5, 8 GB",
    .cpuCount = 4,
    .gpioChip = "pinctrl-rp1",
    .triggerLine = "GPIO17",    // header pin 11, through an opto-isolator from the stimulator
    .interlockLine = "GPIO27",  // header pin 13, to the stimulator's enable input
    .ledLine = "GPIO22",        // header pin 15
    .syncLine = "GPIO23",       // header pin 16, to the master Kinect's Sync In
    .heartbeatLine = "GPIO24",  // header pin 18, to the interlock's watchdog relay
    .confirmLine = "GPIO25",    // header pin 22, the operator's foot pedal
    .threads = {{{ThreadId::CaptureMaster, 1, 40},
                 {ThreadId::CaptureSubordinate, 1, 40},
                 {ThreadId::Track, 2, 30},
                 {ThreadId::Publish, 3, 20},
                 {ThreadId::Gpio, 3, 50},
                 {ThreadId::SyncOut, 3, 45},
                 {ThreadId::Usb, 0, 0},
                 {ThreadId::PulseIo, 0, 0},

                 {ThreadId::Igtl, 0, 0},
                 {ThreadId::Record, 0, 0}}},
    .ddsProfile = "raspberry-pi-5/cyclonedds.xml",
    .notes =
        "GPIO is 3.3 V: the Kinect's Sync In needs a 5 V level shifter; the trigger input an "
        "opto-isolator. Both Kinects on the two USB 3 ports (separate controllers on RP1).",
};
static_assert(validate(kRaspberryPi5));

}  // namespace nasion::board
