// nasion bench enroll-fit TRUE.phm... [--out-dir DIR]: the MakeHuman fit and annotation of
// tracking/enroll (fitHeadToFace) on the true face of synthetic subjects, with the true landmarks:
// what the prior gives from a perfect facial template (no sensor, no frame registration), judged
// against the truth after the registration a navigator would make (landmarks, then face).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "nasion/tracking/enroll/FaceFit.hpp"
#include "nasion/tracking/enroll/ModelError.hpp"

namespace nasion::cli {

namespace {

// The true model's face region as a scan: its masked vertices and the triangles among them.
enroll::FaceScan faceOf(const phm::HeadModel& truth) {
  enroll::FaceScan s;
  std::vector<std::int64_t> idx(truth.vertices.size(), -1);
  for (std::size_t i = 0; i < truth.vertices.size(); ++i) {
    if (i < truth.faceMask.size() && truth.faceMask[i]) {
      idx[i] = static_cast<std::int64_t>(s.vertices.size());
      s.vertices.push_back(truth.vertices[i]);
    }
  }
  for (const auto& t : truth.triangles) {
    if (idx[t[0]] < 0 || idx[t[1]] < 0 || idx[t[2]] < 0) continue;
    s.triangles.push_back({static_cast<std::uint32_t>(idx[t[0]]),
                           static_cast<std::uint32_t>(idx[t[1]]),
                           static_cast<std::uint32_t>(idx[t[2]])});
  }
  s.landmarks = truth.landmarks;
  return s;
}

}  // namespace

int benchEnrollFit(const std::vector<std::string>& phms, const std::string& outDir,
                   double priorWeight) {
  auto prior = enroll::loadMakeHuman(std::string(NASION_SOURCE_DIR) + "/assets/makehuman-head");
  if (!prior.ok()) {
    std::fprintf(stderr, "nasion bench enroll-fit: %s\n", prior.error().message.c_str());
    return 1;
  }
  std::printf("%-28s %8s %8s %8s %8s %8s %8s %8s %7s\n", "subject", "face_rms", "lm_med",
              "1020_med", "1020_max", "F3", "F4", "fit_rms", "time_s");
  for (const std::string& path : phms) {
    auto truth = phm::loadPhm(path);
    if (!truth.ok()) {
      std::fprintf(stderr, "nasion bench enroll-fit: %s\n", truth.error().message.c_str());
      return 1;
    }
    const auto t0 = std::chrono::steady_clock::now();
    enroll::FitOptions fo;
    fo.priorWeight = priorWeight;
    auto fitted = enroll::fitHeadToFace(*prior, faceOf(*truth), truth->subjectId, fo);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!fitted.ok()) {
      std::fprintf(stderr, "nasion bench enroll-fit: %s: %s\n", path.c_str(),
                   fitted.error().message.c_str());
      return 1;
    }
    const phm::HeadModel& model = fitted->model;
    auto err = enroll::modelError(model, *truth);
    if (!err.ok()) {
      std::fprintf(stderr, "nasion bench enroll-fit: %s\n", err.error().message.c_str());
      return 1;
    }
    std::printf("%-28s %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %7.2f\n", truth->subjectId.c_str(),
                err->faceRmsMm, err->landmarks.medianMm, err->tenTwenty.medianMm,
                err->tenTwenty.maxMm, err->f3Mm, err->f4Mm, fitted->report.fit.rmsMm, seconds);
    if (!outDir.empty()) {
      const std::string out = outDir + "/" + truth->subjectId + "-enrolled.phm";
      if (auto s = phm::savePhm(model, out); !s.ok()) {
        std::fprintf(stderr, "nasion bench enroll-fit: %s\n", s.error().message.c_str());
        return 1;
      }
    }
  }
  std::printf(
      "(mm; targets for an enrolled PHM: face RMS <= 0.8, landmarks median <= 2, 10-20 median <= "
      "6 and max <= 12; here from the true face, so without sensor or registration error)\n");
  return 0;
}

}  // namespace nasion::cli
