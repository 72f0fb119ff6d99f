// The development machine and CI: no GPIO chip (the lines are simulated, and a replay's
// TMS_TRIGGER track drives the trigger), no pinning, DDS on the loopback interface. The board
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
    .threads = {{{"capture.master", -1, 0},
                 {"capture.sub", -1, 0},
                 {"track", -1, 0},
                 {"publish", -1, 0},
                 {"gpio", -1, 0},
                 {"usb", -1, 0}}},
    .ddsProfile = "loopback/cyclonedds.xml",
    .notes = "Not a box: the GPIO chip 'sim' exists only inside nasion.",
};
static_assert(validate(kLoopback));

}  // namespace nasion::board
