// nasion track SESSION_DIR [--method M] [--phm FILE] --out POSES.csv: tracks a recorded session
// offline (capture pairs in device-time order) and writes one Pose CSV row per pair.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "Commands.hpp"
#include "TrackSession.hpp"

namespace nasion::cli {

namespace {

struct TrackArgs {
  TrackSessionOptions o;
  std::string out;
  std::string method = track::toString(track::TrackerConfig{}.method);
  std::string subset = landmarks::toString(track::TrackerConfig{}.subset);
  std::string detector = TrackSessionOptions{}.blazeFace ? "blazeface" : "hog";
};

int runTrack(TrackArgs& a) {
  TrackSessionOptions& o = a.o;
  const std::string& out = a.out;
  o.config.method = track::parseMethod(a.method).value();  // checked while parsing
  landmarks::parseSubset(a.subset, o.config.subset);
  o.blazeFace = a.detector == "blazeface";
  std::string csv;
  TrackSummary summary;
  if (auto s = trackSession(o, csv, &summary); !s.ok()) {
    std::fprintf(stderr, "nasion track: %s\n", s.error().message.c_str());
    return 1;
  }
  std::ofstream f(out, std::ios::binary);
  f << csv;
  f.close();
  if (!f) {
    std::fprintf(stderr, "nasion track: %s: cannot write\n", out.c_str());
    return 1;
  }
  std::printf(
      "nasion track: %s: %llu pairs, %llu valid (%.2f %%), method %s; track %.2f ms median, %.2f "
      "ms p99; decode %.2f ms median\nnasion track: %s; %llu corrupt captures skipped\n",
      o.sessionDir.c_str(), static_cast<unsigned long long>(summary.pairs),
      static_cast<unsigned long long>(summary.valid),
      summary.pairs
          ? 100.0 * static_cast<double>(summary.valid) / static_cast<double>(summary.pairs)
          : 0.0,
      track::toString(o.config.method), summary.trackMsP50, summary.trackMsP99, summary.decodeMsP50,
      hal::describePairing(summary.pairing).c_str(),
      static_cast<unsigned long long>(summary.corrupt));
  return 0;
}

std::vector<std::string> methodNames() {
  std::vector<std::string> names;
  for (const track::Method m : track::kAllMethods) names.emplace_back(track::toString(m));
  return names;
}

}  // namespace

Run addTrack(CLI::App& cmd) {
  auto a = std::make_shared<TrackArgs>();
  cmd.footer(
      "Tracks a recorded session (master.mkv, subordinate.mkv, rig.json, subject.phm) and\n"
      "writes one row per capture pair: Pose CSV (t_us,seq,valid,status,tx_mm,...,qz), then\n"
      "outcome,reason,reproj_px,icp_mm,inliers,sigma_mm,degraded,decode_ms,track_ms,\n"
      "depth_bias_mm,rig_mm,rig_deg,rig_suspect (firmware/cli/README.md).");
  cmd.add_option("SESSION_DIR", a->o.sessionDir, "the session directory")->required();
  cmd.add_option("--out", a->out, "the poses")->required()->type_name("POSES.csv");
  cmd.add_option("--method", a->method, "the study's method (tracking/track/README.md)")
      ->type_name("M")
      ->check(CLI::IsMember(methodNames()));
  cmd.add_option("--rig", a->o.rigPath, "the rig calibration (default SESSION_DIR/rig.json)")
      ->type_name("RIG.json");
  cmd.add_option("--phm", a->o.phmPath, "the head model (default SESSION_DIR/subject.phm)")
      ->type_name("FILE");
  cmd.add_option("--subset", a->subset, "the landmarks used")
      ->type_name("S")
      ->check(CLI::IsMember(std::vector<std::string>(std::begin(landmarks::kSubsetNames),
                                                     std::end(landmarks::kSubsetNames))));
  cmd.add_option("--landmark-sigma-px", a->o.config.landmarkSigmaPx,
                 "the landmarks' noise in the fused solve, px")
      ->type_name("S")
      ->check(within(0.1, 50));
  cmd.add_flag("--rig-check", a->o.config.rigCheck.enabled,
               "the online rig check (tracking/track/RigCheck.hpp, its defaults): rig_mm, rig_deg, "
               "rig_suspect; a suspect pose is not valid");
  cmd.add_flag("--filter", a->o.config.filter.enabled,
               "smooth the poses (constant-velocity Kalman filter, no added delay)");
  cmd.add_option("--detector", a->detector,
                 "acquisition: blazeface (dlib HOG when it finds nothing) or hog alone")
      ->type_name("D")
      ->check(CLI::IsMember({"blazeface", "hog"}));
  return [a] { return runTrack(*a); };
}

}  // namespace nasion::cli
