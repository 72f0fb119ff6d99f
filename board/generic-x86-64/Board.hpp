// A generic x86-64 mini PC (4+ cores, two USB 3 controllers), with a USB GPIO adapter for the
// trigger, interlock and LED (an FT232H in MPSSE GPIO mode: the gpio-mpsse / ftdi driver names
// its lines ADBUS0.. / ACBUS0..). Line names are this board's; check them with `gpioinfo`.
#pragma once

#include "nasion/board/Board.hpp"

namespace nasion::board {

inline constexpr BoardSpec kGenericX86_64{
    .name = "generic-x86-64",
    .description = "x86-64 mini PC with an FT232H USB GPIO adapter",
    .cpuCount = 4,
    .gpioChip = "ftdi-mpsse",
    .triggerLine = "ADBUS4",
    .interlockLine = "ADBUS5",
    .ledLine = "ADBUS6",
    .syncLine = "ADBUS7",
    .heartbeatLine = "",  // choose a free ADBUS/ACBUS pin for the watchdog relay (board/README.md)
    .confirmLine = "",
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
