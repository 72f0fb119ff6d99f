// NVIDIA Jetson Orin Nano developer kit (6x Cortex-A78AE). GPIO through the main Tegra234
// controller (libgpiod chip label "tegra234-gpio"); lines use the SoC port names of the 40-pin
// header (pin 7 = PAC.06, pin 15 = PN.01, pin 29 = PQ.05, pin 31 = PQ.06, pin 32 = PG.06,
// pin 33 = PH.00; NVIDIA's Jetson.GPIO pin table for the Orin Nano / NX carrier). JetPack 6
// leaves header pins in their special function until jetson-io (or a device-tree overlay) makes
// them GPIO: do that for the six pins used here.
#pragma once

#include "nasion/board/Board.hpp"

namespace nasion::board {

inline constexpr BoardSpec kJetsonOrinNano{
    .name = "jetson-orin-nano",
    .description = "NVIDIA Jetson Orin Nano developer kit",
    .cpuCount = 6,
    .gpioChip = "tegra234-gpio",
    .triggerLine = "PQ.05",    // header pin 29, through an opto-isolator from the stimulator
    .interlockLine = "PQ.06",  // header pin 31, to the stimulator's enable input
    .ledLine = "PN.01",        // header pin 15
    .syncLine = "PAC.06",      // header pin 7, to the master Kinect's Sync In
    .heartbeatLine = "PG.06",  // header pin 32, to the interlock's watchdog relay
    .confirmLine = "PH.00",    // header pin 33, the operator's foot pedal
    .threads = {{{ThreadId::CaptureMaster, 1, 40},
                 {ThreadId::CaptureSubordinate, 2, 40},
                 {ThreadId::Track, 3, 30},
                 {ThreadId::Publish, 4, 20},
                 {ThreadId::Gpio, 5, 50},
                 {ThreadId::SyncOut, 5, 45},
                 {ThreadId::Usb, 0, 0},
                 {ThreadId::PulseIo, 0, 0},

                 {ThreadId::Igtl, 0, 0},
                 {ThreadId::Record, 0, 0}}},
    .ddsProfile = "jetson-orin-nano/cyclonedds.xml",
    .notes =
        "Header GPIO is 3.3 V: Sync In needs a 5 V level shifter. Use the four USB 3.2 ports "
        "(one controller): set usbfs_memory_mb for two Kinects.",
};
static_assert(validate(kJetsonOrinNano));

}  // namespace nasion::board
