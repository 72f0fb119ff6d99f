// The development machine and CI: no GPIO chip (the lines are simulated, and a replay's
// TMS_TRIGGER track drives the trigger), no CPU pinning, DDS on the loopback interface. The board
// `nasion run --replay` uses by default.
#pragma once

#include "nasion/board/Board.hpp"

namespace nasion::board {

inline constexpr BoardSpec kLoopback{
    .name = "loopback",
    .description = "development machine or CI: simulated GPIO lines, DDS on lo",
    .cpuCount = 2,
    .gpioChip = "sim",
    .triggerLine = "TMS_TRIGGER",
    .interlockLine = "INTERLOCK",
    .ledLine = "LED",
    .syncLine = "",
    .heartbeatLine = "HEARTBEAT",
    .confirmLine = "CONFIRM",
    // Firmware's default priorities (SCHED_FIFO where permitted), no pinning: the tracker keeps
    // its latency when the development machine is busy.
    .threads = {{{ThreadId::CaptureMaster, -1, 40},
                 {ThreadId::CaptureSubordinate, -1, 40},
                 {ThreadId::Track, -1, 30},
                 {ThreadId::Publish, -1, 20},
                 {ThreadId::Gpio, -1, 50},
                 {ThreadId::SyncOut, -1, 45},
                 {ThreadId::Usb, -1, 0},
                 {ThreadId::PulseIo, -1, 0},

                 {ThreadId::Igtl, -1, 0},
                 {ThreadId::Record, -1, 0}}},
    .ddsProfile = "loopback/cyclonedds.xml",
    .notes = "Not a box: the GPIO chip 'sim' exists only inside nasion.",
};
static_assert(validate(kLoopback));

}  // namespace nasion::board
