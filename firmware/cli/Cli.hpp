// The pieces every subcommand of the one `nasion` command-line parser (CLI11, Main.cpp) shares:
// how a subcommand registers itself, and validators whose messages say what was expected.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace nasion::cli {

// A subcommand registers its options and positionals on `cmd` and returns what runs it once the
// whole command line has parsed. The run returns the process exit code: 0 only on success, 1 on
// bad input (the message names the file). The parser's usage errors (2, naming the flag) never
// reach it; one found later (a combination of values) returns usageError().
using Run = std::function<int()>;

// A finite number, the whole text (strtod).
bool parseNumber(const std::string& text, double& out);

// A number in [lo, hi] ("expected 0..232, got '300'").
CLI::Validator within(double lo, double hi);
// A number > 0.
CLI::Validator positive();

// A usage error found after parsing (a combination of options): exit code 2, with the message.
int usageError(const char* command, const std::string& message);

}  // namespace nasion::cli
