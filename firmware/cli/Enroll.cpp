// nasion enroll SESSION_DIR --out FILE.phm [--report FILE.json] [--subject-id ID]: the subject's
// PHM from a face-scan session (firmware/session Enroll.hpp), written atomically, with a report.
#include <cstdio>
#include <memory>
#include <string>

#include "Commands.hpp"
#include "nasion/firmware/session/Calibrate.hpp"
#include "nasion/firmware/session/Enroll.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::cli {

namespace {

struct EnrollArgs {
  std::string session, out, report, subjectId, rig;
  std::string prior = std::string(NASION_SOURCE_DIR) + "/assets/makehuman-head";
  int every = 2;
  bool quiet = false;
};

int fail(const std::string& message) {
  std::fprintf(stderr, "nasion enroll: %s\n", message.c_str());
  return 1;
}

int runEnroll(const EnrollArgs& a) {
  firmware::EnrollSessionOptions o;
  o.priorDir = a.prior;
  o.subjectId = a.subjectId;
  o.rigPath = a.rig;
  o.every = a.every;
  auto r = firmware::enrollSession(a.session, o);
  if (!r.ok()) return fail(r.error().message + "; nothing written");
  const phm::HeadModel& m = r->result.model;
  if (auto v = phm::validatePhm(m, a.out); !v.ok()) return fail(v.error().message);
  auto bytes = phm::serializePhm(m);
  if (!bytes.ok()) return fail(a.out + ": " + bytes.error().message);
  const std::string report = a.report.empty() ? a.out + ".json" : a.report;
  if (auto s = firmware::writeFileAtomically(report, firmware::enrollReportJson(*r)); !s.ok())
    return fail(s.error().message);
  const std::string text(bytes->begin(), bytes->end());
  if (auto s = firmware::writeFileAtomically(a.out, text); !s.ok()) return fail(s.error().message);
  if (!a.quiet)
    std::printf("nasion enroll: %s\n%s", a.out.c_str(), firmware::enrollSummary(*r).c_str());
  return 0;
}

}  // namespace

Run addEnroll(CLI::App& cmd) {
  auto a = std::make_shared<EnrollArgs>();
  cmd.footer(
      "The subject's personalized head model from a face-scan session (tracking/enroll/README.md:\n"
      "the protocol). Reads only master.mkv, subordinate.mkv and rig.json. Writes FILE.phm\n"
      "and the report (JSON; default FILE.phm.json) atomically; exit 1 and nothing written when\n"
      "the scan is refused (too short, a camera missing, no face, too little turn or coverage).");
  cmd.add_option("SESSION_DIR", a->session, "the face-scan session")->required()->type_name("DIR");
  cmd.add_option("--out", a->out, "the PHM to write")->required()->type_name("FILE");
  cmd.add_option("--report", a->report, "the report (default: FILE.phm.json)")->type_name("FILE");
  cmd.add_option("--subject-id", a->subjectId,
                 "the PHM's subject id (default: the directory's name)")
      ->type_name("ID");
  cmd.add_option("--rig", a->rig, "the rig calibration (default: SESSION_DIR/rig.json)")
      ->type_name("FILE");
  cmd.add_option("--every", a->every, "measure every N-th synchronous pair")
      ->type_name("N")
      ->check(CLI::Range(1, 30));
  cmd.add_option("--prior", a->prior, "the MakeHuman head (assets/makehuman-head)")
      ->type_name("DIR");
  cmd.add_flag("--quiet", a->quiet, "no summary");
  return [a] { return runEnroll(*a); };
}

}  // namespace nasion::cli
