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
    // Firmware's default priorities (SCHED_FIFO where permitted), no pinning: the tracker keeps
    // its latency when the development machine is busy.
    .threads = {{{"capture.master", -1, 40},
                 {"capture.sub", -1, 40},
                 {"track", -1, 30},
                 {"publish", -1, 20},
                 {"gpio", -1, 50},
                 {"usb", -1, 0}}},
    .ddsProfile = "loopback/cyclonedds.xml",
    .notes = "Not a box: the GPIO chip 'sim' exists only inside nasion.",
};
static_assert(validate(kLoopback));

}  // namespace nasion::board
