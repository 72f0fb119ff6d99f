// A generic x86-64 mini PC (4+ cores, two USB 3 controllers), with a USB GPIO adapter for the
// trigger, interlock, LED, sync out, heartbeat and pedal (an FT232H in MPSSE GPIO mode: the
// gpio-mpsse / ftdi driver names its lines ADBUS0.. / ACBUS0..). Line names are this board's; check
// them with `gpioinfo`.
#pragma once

#include "nasion/board/Board.hpp"

namespace nasion::board {

inline constexpr BoardSpec kGenericX86_64{
    .name = "generic-x86-64",
    .description = "x86-64 mini PC with an FT232H USB GPIO adapter",
    .cpuCount = 4,
    .gpioChip = "ftdi-mpsse",
    .triggerLine = "ADBUS4",    // D4, through an opto-isolator from the stimulator
    .interlockLine = "ADBUS5",  // D5, to the stimulator's enable input
    .ledLine = "ADBUS6",        // D6
    .syncLine = "ADBUS7",       // D7, to the master Kinect's Sync In
    .heartbeatLine = "ACBUS0",  // C0, to the interlock's watchdog relay
    .confirmLine = "ACBUS1",    // C1, the operator's foot pedal
    .threads = {{{ThreadId::CaptureMaster, 0, 40},
                 {ThreadId::CaptureSubordinate, 1, 40},
                 {ThreadId::Track, 2, 30},
                 {ThreadId::Publish, 3, 20},
                 {ThreadId::Gpio, 3, 50},
                 {ThreadId::SyncOut, 3, 45},
                 {ThreadId::Usb, -1, 0},
                 {ThreadId::PulseIo, -1, 0},

                 {ThreadId::Igtl, -1, 0},
                 {ThreadId::Record, -1, 0}}},
    .ddsProfile = "generic-x86-64/cyclonedds.xml",
    .notes =
        "Sync out needs a 5 V level shifter (the FT232H drives 3.3 V) to meet the Kinect's Sync "
        "In.",
};
static_assert(validate(kGenericX86_64));

}  // namespace nasion::board
