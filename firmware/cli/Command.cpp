// nasion command confirm|release [--target X,Y,Z] [--max-motion-mm MM --max-motion-deg DEG]
//                [--operator NAME] [--domain D] [--config FILE] [--security DIR [--identity NAME]]
//                [--timeout-s T]
// The operator's command to the box on nasion/command (an operator console's, and the tests'):
// waits until a box reads the topic, sends, and waits for the box's acknowledgement. Exit 0
// once acknowledged; 1 when no box matched or it did not acknowledge within T; 2 on bad usage.
// Whether the box takes it is the box's policy (DDS Security's permissions, or
// dds.allow_unauthenticated_commands); its run report counts what it refused.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include "Commands.hpp"
#include "nasion/comms/Bus.hpp"

namespace nasion::cli {

namespace {

using namespace nasion::comms;  // NOLINT(google-build-using-namespace)

struct CommandArgs {
  std::string kind;
  std::string target;  // "x,y,z" in S_head, mm
  double maxMotionMm = 0, maxMotionDeg = 0;
  std::string operatorName;
  std::uint32_t domain = DdsConfig{}.domainId;
  std::string configFile;
  std::string securityDir, identity = "consumer";
  double timeoutS = 5;
};

bool parseTarget(const std::string& text, core::Vec3& out) {
  std::size_t at = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t end = i < 2 ? text.find(',', at) : text.size();
    if (end == std::string::npos) return false;
    double v = 0;
    if (!parseNumber(text.substr(at, end - at), v)) return false;
    out(i) = v;
    at = end + 1;
  }
  return true;
}

int runCommand(const CommandArgs& a) {
  CommandMsg m;
  m.seq = 1;
  m.kind = a.kind == "release" ? CommandKind::Release : CommandKind::Confirm;
  if (!a.target.empty()) {
    if (m.kind == CommandKind::Release) return usageError("command", "--target is for confirm");
    if (!parseTarget(a.target, m.targetInHeadMm))
      return usageError("command", "--target: expected X,Y,Z in mm, got '" + a.target + "'");
    m.hasTarget = true;
  }
  if ((a.maxMotionMm > 0) != (a.maxMotionDeg > 0))
    return usageError("command", "--max-motion-mm and --max-motion-deg go together");
  if (a.maxMotionMm > 0) {
    if (m.kind == CommandKind::Release)
      return usageError("command", "--max-motion-mm/--max-motion-deg are for confirm");
    m.hasLimits = true;
    m.maxMotionMm = a.maxMotionMm;
    m.maxMotionDeg = a.maxMotionDeg;
  }
  setText(m.operatorName, a.operatorName.c_str());
  DdsConfig c;
  if (const char* uri = std::getenv("CYCLONEDDS_URI")) c.cycloneConfig = uri;
  if (!a.configFile.empty()) c.cycloneConfig = "file://" + a.configFile;
  c.domainId = a.domain;
  c.security.enabled = !a.securityDir.empty();
  c.security.dir = a.securityDir;
  c.security.identity = a.identity;
  auto w = CommandWriter::create(c);
  if (!w.ok()) return std::fprintf(stderr, "nasion command: %s\n", w.error().message.c_str()), 1;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::microseconds(static_cast<std::int64_t>(a.timeoutS * 1e6));
  while ((*w)->matchedReaders() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if ((*w)->matchedReaders() == 0) {
    std::fprintf(stderr, "nasion command: no box reads nasion/command (domain %u) within %.1f s\n",
                 a.domain, a.timeoutS);
    return 1;
  }
  if (core::Status s = (*w)->send(m); !s.ok())
    return std::fprintf(stderr, "nasion command: %s\n", s.error().message.c_str()), 1;
  const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(
      deadline - std::chrono::steady_clock::now());
  if (core::Status s = (*w)->waitForAcks(std::max<std::int64_t>(left.count(), 1'000'000));
      !s.ok()) {
    return std::fprintf(stderr, "nasion command: %s\n", s.error().message.c_str()), 1;
  }
  std::printf("nasion command: %s sent to %d reader(s), acknowledged\n", toString(m.kind),
              (*w)->matchedReaders());
  return 0;
}

}  // namespace

Run addCommand(CLI::App& cmd) {
  auto a = std::make_shared<CommandArgs>();
  cmd.footer(
      "Sends the operator's command on nasion/command: `confirm` (the coil is on target with\n"
      "the head where it is now) or `release`. The box takes it only from a participant DDS\n"
      "Security permits (or, with security off, where dds.allow_unauthenticated_commands).\n"
      "Exit 0 once the box acknowledged; 1 if none did within --timeout-s.");
  cmd.add_option("KIND", a->kind, "confirm or release")
      ->required()
      ->check(CLI::IsMember({"confirm", "release"}));
  cmd.add_option("--target", a->target, "confirm: the target point in S_head, mm")
      ->type_name("X,Y,Z");
  cmd.add_option("--max-motion-mm", a->maxMotionMm, "confirm: the motion limit at the target, mm")
      ->type_name("MM")
      ->check(within(0.1, 50));
  cmd.add_option("--max-motion-deg", a->maxMotionDeg, "confirm: the rotation limit, deg")
      ->type_name("DEG")
      ->check(within(0.1, 45));
  cmd.add_option("--operator", a->operatorName, "who (for the record, at most 32 characters)")
      ->type_name("NAME");
  cmd.add_option("--domain", a->domain, "the DDS domain")->type_name("D")->check(within(0, 232));
  cmd.add_option("--config", a->configFile,
                 "the Cyclone DDS profile (default: CYCLONEDDS_URI, else Cyclone's own)")
      ->type_name("FILE");
  cmd.add_option("--security", a->securityDir,
                 "DDS Security: the directory of toolchain/make-dds-security.sh")
      ->type_name("DIR");
  cmd.add_option("--identity", a->identity, "with --security: whose certificate (DIR/NAME.pem)")
      ->type_name("NAME");
  cmd.add_option("--timeout-s", a->timeoutS, "wait at most T seconds for a box")
      ->type_name("T")
      ->check(positive());
  return [a] { return runCommand(*a); };
}

}  // namespace nasion::cli
