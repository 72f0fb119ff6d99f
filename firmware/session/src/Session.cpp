#include "nasion/firmware/session/Session.hpp"

#include <filesystem>
#include <utility>

namespace nasion::firmware {

SessionPaths SessionPaths::in(const std::string& dir) {
  return {dir,
          dir + "/master.mkv",
          dir + "/subordinate.mkv",
          dir + "/rig.json",
          dir + "/subject.phm",
          dir + "/truth.csv"};
}

namespace {

bool wanted(Load load, const std::string& path) {
  return load == Load::Required || (load == Load::IfPresent && std::filesystem::exists(path));
}

core::Status openRecordings(Session& s, std::size_t poolDepth) {
  hal::RecordedSourceOptions so;
  so.poolDepth = poolDepth;
  const std::string* paths[2] = {&s.paths.master, &s.paths.subordinate};
  for (int d = 0; d < 2; ++d) {
    auto src = hal::RecordedSource::open(*paths[d], so);
    if (!src.ok()) return src.error();
    s.recording[d] = std::move(src.value());
    // RecordedSource requires the attachment by default; its name is in the message.
    auto c = core::parseK4aCalibration(s.recording[d]->info().calibrationJson, *paths[d]);
    if (!c.ok()) return c.error();
    s.calibration[d] = std::move(c.value());
  }
  return core::Ok{};
}

}  // namespace

core::Expected<Session> Session::open(const std::string& dir, const SessionOptions& o) {
  Session s;
  s.paths = SessionPaths::in(dir);
  if (!o.rigPath.empty()) s.paths.rig = o.rigPath;
  if (!o.phmPath.empty()) s.paths.phm = o.phmPath;
  auto rig = core::loadRig(s.paths.rig);
  if (!rig.ok()) return rig.error();
  s.rig = rig.value();
  if (wanted(o.phm, s.paths.phm)) {
    auto phm = phm::loadPhm(s.paths.phm);
    if (!phm.ok()) return phm.error();
    s.phm = std::move(phm.value());
  }
  if (o.recordings) {
    if (auto st = openRecordings(s, o.poolDepth); !st.ok()) return st.error();
    // The rig must be these recordings' devices, in their roles.
    std::string serials[2];
    for (int d = 0; d < 2; ++d) {
      serials[d] = s.recording[d]->info().device.serial;
      if (serials[d].empty()) serials[d] = s.calibration[d].serial;
    }
    const std::string where[2] = {s.paths.master, s.paths.subordinate};
    if (auto st = core::checkRigSerials(s.rig, s.paths.rig, serials, where); !st.ok())
      return st.error();
  }
  if (wanted(o.truth, s.paths.truth)) {
    auto truth = eval::loadSamples(s.paths.truth);
    if (!truth.ok()) return truth.error();
    s.truth = std::move(truth.value());
  }
  return s;
}

}  // namespace nasion::firmware
