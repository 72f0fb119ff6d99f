// Subcommands of the `nasion` binary, all on the one parser of Main.cpp: each registers its
// options on its CLI11 subcommand and returns what runs it (Cli.hpp).
#pragma once

#include "Cli.hpp"

namespace nasion::cli {

Run addRun(CLI::App& cmd);
Run addInspect(CLI::App& cmd);
Run addLandmarks(CLI::App& cmd);
Run addSynth(CLI::App& cmd);
Run addTrack(CLI::App& cmd);
Run addEval(CLI::App& cmd);
Run addEcho(CLI::App& cmd);
Run addCommand(CLI::App& cmd);
Run addBench(CLI::App& cmd);
Run addCalibrate(CLI::App& cmd);
Run addDevices(CLI::App& cmd);
Run addRecord(CLI::App& cmd);
Run addEnroll(CLI::App& cmd);

}  // namespace nasion::cli
