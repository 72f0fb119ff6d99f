#include "TargetFigures.hpp"

#include <algorithm>
#include <cstdio>

#include "nasion/tracking/enroll/TmsTargets.hpp"

namespace nasion::cli {

core::Expected<TargetFigures> targetFigures(const phm::HeadModel* model,
                                            const phm::HeadModel& truthModel,
                                            const std::vector<eval::Sample>& est,
                                            const std::vector<eval::Sample>& truth) {
  auto targets = enroll::tmsTargets(truthModel);
  if (!targets.ok()) return targets.error();
  TargetFigures f;
  if (model) {
    const enroll::Surface surface = enroll::surfaceOf(truthModel);
    auto reg = enroll::registerModelToHead(*model, truthModel, surface);
    if (!reg.ok()) return reg.error();
    f.registration = *reg;
  } else {
    f.registration.icp.status = enroll::IcpStatus::Converged;
  }
  f.report = eval::targetError(est, truth, f.registration.head_T_model, *targets);
  return f;
}

std::string targetLine(const TargetFigures& f) {
  const eval::TargetReport& r = f.report;
  char line[512];
  int n = std::snprintf(line, sizeof line,
                        "target error median %.3f mm, p95 %.3f, max %.3f (%zu frames x %zu "
                        "targets; %zu frames > 5 mm); model registered: landmarks RMS %.2f mm, "
                        "face ICP RMS %.3f mm",
                        r.all.medianMm, r.all.p95Mm, r.all.maxMm, r.frames, r.names.size(),
                        r.framesOver5Mm, f.registration.landmarkRmsMm, f.registration.icp.rmsMm);
  std::string out(line, static_cast<std::size_t>(std::max(0, n)));
  for (std::size_t k = 0; k < r.names.size(); ++k) {
    n = std::snprintf(line, sizeof line, "\n  %-8s median %.3f mm  p95 %.3f  max %.3f",
                      r.names[k].c_str(), r.perTarget[k].medianMm, r.perTarget[k].p95Mm,
                      r.perTarget[k].maxMm);
    out.append(line, static_cast<std::size_t>(std::max(0, n)));
  }
  return out;
}

std::string targetJson(const TargetFigures& f) {
  const eval::TargetReport& r = f.report;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "{\"median_mm\":%.4f,\"p95_mm\":%.4f,\"max_mm\":%.4f,\"frames\":%zu,"
                "\"frames_over_5mm\":%zu,\"registration\":{\"landmark_rms_mm\":%.4f,"
                "\"face_icp_rms_mm\":%.4f,\"face_inlier_fraction\":%.4f},\"per_target\":{",
                r.all.medianMm, r.all.p95Mm, r.all.maxMm, r.frames, r.framesOver5Mm,
                f.registration.landmarkRmsMm, f.registration.icp.rmsMm,
                f.registration.icp.inlierFraction);
  std::string out = buf;
  for (std::size_t k = 0; k < r.names.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%s\"%s\":{\"median_mm\":%.4f,\"p95_mm\":%.4f,\"max_mm\":%.4f}",
                  k ? "," : "", r.names[k].c_str(), r.perTarget[k].medianMm, r.perTarget[k].p95Mm,
                  r.perTarget[k].maxMm);
    out += buf;
  }
  return out + "}}";
}

}  // namespace nasion::cli
