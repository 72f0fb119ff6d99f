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
#include "nasion/tracking/enroll/HeadRegistration.hpp"
#include "nasion/tracking/eval/TargetError.hpp"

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
    const enroll::Surface truthSurface = enroll::surfaceOf(*truth);
    auto reg = enroll::registerModelToHead(model, *truth, truthSurface);
    if (!reg.ok()) {
      std::fprintf(stderr, "nasion bench enroll-fit: %s\n", reg.error().message.c_str());
      return 1;
    }
    const core::Se3 model_T_head = reg->head_T_model.inverse();
    // Face RMS: the true face's vertices to the enrolled surface.
    const enroll::Surface enrolled = enroll::surfaceOf(model);
    double sse = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < truth->vertices.size(); ++i) {
      if (!truth->faceMask[i]) continue;
      core::Vec3 q, nn;
      const core::Vec3 p = model_T_head * truth->vertices[i].cast<double>();
      if (!enrolled.closest(p, 20.0, q, nn)) continue;
      sse += (q - p).squaredNorm();
      ++n;
    }
    std::vector<double> lmErr, ttErr;
    for (std::size_t i = 0; i < phm::kLandmarkCount; ++i)
      lmErr.push_back((reg->head_T_model * model.landmarks[i] - truth->landmarks[i]).norm());
    double f3 = -1, f4 = -1;
    for (const auto& p : model.points) {
      const phm::NamedPoint* t = truth->find(p.name);
      if (!t || p.name == "nasion" || p.name == "inion" || p.name == "lpa" || p.name == "rpa")
        continue;
      const double e = (reg->head_T_model * p.pMm - t->pMm).norm();
      ttErr.push_back(e);
      if (p.name == "F3") f3 = e;
      if (p.name == "F4") f4 = e;
    }
    const eval::Percentiles lm = eval::percentiles(lmErr), tt = eval::percentiles(ttErr);
    std::printf("%-28s %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %7.2f\n", truth->subjectId.c_str(),
                n ? std::sqrt(sse / static_cast<double>(n)) : 0.0, lm.medianMm, tt.medianMm,
                tt.maxMm, f3, f4, fitted->report.fit.rmsMm, seconds);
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
