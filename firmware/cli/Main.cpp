// nasion: one binary, one subcommand per job (ARCHITECTURE.md, section 7), and one command-line
// parser (CLI11) for all of them: `nasion <command> --help` is generated from it. Exit codes: 0
// success, 1 bad input (the message names the file), 2 bad usage (the message names the flag).
#include <cstdio>
#include <exception>
#include <new>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "Commands.hpp"

namespace {

using nasion::cli::Run;

struct Command {
  const char* name;
  const char* summary;
  Run (*add)(CLI::App&);
};

constexpr Command kCommands[] = {
    {"run",
     "the appliance: a recorded session (--replay) or a configuration through the tracker "
     "to DDS",
     nasion::cli::addRun},
    {"devices", "the Azure Kinects attached: serials, firmware, sync jacks (for the configuration)",
     nasion::cli::addDevices},
    {"record", "record both live devices to a session directory (the Azure Kinect format)",
     nasion::cli::addRecord},
    {"inspect", "describe a recording (.mkv) or a device calibration (calibration.json)",
     nasion::cli::addInspect},
    {"landmarks", "68-point face landmarks (dlib) in images: boxes and points, text or JSON",
     nasion::cli::addLandmarks},
    {"synth", "render a synthetic session (two Kinects, a moving head) with ground truth",
     nasion::cli::addSynth},
    {"calibrate",
     "the rig's ref_T_sub from a session of a calibration board (rig.json), or a stereo pair "
     "from image pairs",
     nasion::cli::addCalibrate},
    {"enroll", "the subject's head model (PHM) from a face-scan session", nasion::cli::addEnroll},
    {"track", "track a recorded session offline (any of the study's methods) into a Pose CSV",
     nasion::cli::addTrack},
    {"eval", "the study's metrics of poses against a reference (RMSD, failure rate, per DoF)",
     nasion::cli::addEval},
    {"echo", "subscribe to the box's DDS topics and print the samples", nasion::cli::addEcho},
    {"command", "send the operator's confirm or release to the box (nasion/command)",
     nasion::cli::addCommand},
    {"bench",
     "benchmarks: core, jpeg, playback, dds, igtl, synth, accuracy, pipeline, speed, budget, "
     "robustness, enroll-fit, enroll",
     nasion::cli::addBench},
};

// "nasion bench core": the chain of subcommands the command line selected.
std::string selected(const CLI::App& app) {
  std::string name = app.get_name();
  for (const CLI::App* a = &app;;) {
    const auto subs = a->get_subcommands();
    if (subs.empty()) return name;
    a = subs.front();
    name += " " + a->get_name();
  }
}

int parseFailed(const CLI::App& app, const CLI::ParseError& e) {
  const std::string who = selected(app);
  std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
  if (who == app.get_name())
    std::fprintf(stderr, "%s", app.help().c_str());
  else
    std::fprintf(stderr, "(%s --help)\n", who.c_str());
  return 2;
}

int nasionMain(int argc, char** argv) {
  CLI::App app("One binary for the box and its tools; `nasion <command> --help` describes each.",
               "nasion");
  app.get_formatter()->column_width(36);
  // Options seen twice take the last value (as `--out a --out b` always did); every option shows
  // its default in --help. Subcommands inherit both.
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app.option_defaults()->always_capture_default();
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("nasion ") + NASION_VERSION);
  std::vector<std::pair<CLI::App*, Run>> runs;
  for (const Command& c : kCommands) {
    CLI::App* sub = app.add_subcommand(c.name, c.summary);
    runs.emplace_back(sub, c.add(*sub));
  }
  if (argc >= 2) {
    const std::string_view first = argv[1];
    if (first == "help") {
      std::printf("%s", app.help().c_str());
      return 0;
    }
    bool known = first.starts_with("-");
    for (const Command& c : kCommands) known = known || first == c.name;
    if (!known) {
      std::fprintf(stderr, "nasion: unknown command '%s'\n%s", argv[1], app.help().c_str());
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help and the like: printed to stdout, exit 0
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return parseFailed(app, e);
  }
  for (auto& [sub, run] : runs) {
    if (sub->parsed()) return run();
  }
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  // Exceptions are for start-up and tools (STYLE.md): one that escapes a command is bad input,
  // and ends with a message and exit 1, never a signal. The commands report their bad input
  // themselves (naming the file and field); this is the net under them.
  try {
    return nasionMain(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "nasion: out of memory (an input asked for more than this machine has)\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nasion: %s\n", e.what());
    return 1;
  } catch (...) {
    std::fprintf(stderr, "nasion: failed with an unknown exception\n");
    return 1;
  }
}
