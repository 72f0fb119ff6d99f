#include "nasion/tracking/enroll/ModelError.hpp"

#include <cmath>
#include <vector>

namespace nasion::enroll {

core::Expected<ModelError> modelError(const phm::HeadModel& model, const phm::HeadModel& truth) {
  const Surface truthSurface = surfaceOf(truth);
  auto reg = registerModelToHead(model, truth, truthSurface);
  if (!reg.ok()) return reg.error();
  ModelError e;
  e.registration = *reg;
  const core::Se3 model_T_head = reg->head_T_model.inverse();
  const Surface surface = surfaceOf(model);
  double sse = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < truth.vertices.size(); ++i) {
    if (i >= truth.faceMask.size() || !truth.faceMask[i]) continue;
    core::Vec3 q, nn;
    const core::Vec3 p = model_T_head * truth.vertices[i].cast<double>();
    if (!surface.closest(p, 20.0, q, nn)) continue;
    sse += (q - p).squaredNorm();
    ++n;
  }
  e.faceRmsMm = n ? std::sqrt(sse / static_cast<double>(n)) : 0.0;
  std::vector<double> lm, tt;
  for (std::size_t i = 0; i < phm::kLandmarkCount; ++i)
    lm.push_back((reg->head_T_model * model.landmarks[i] - truth.landmarks[i]).norm());
  for (const auto& p : model.points) {
    const phm::NamedPoint* t = truth.find(p.name);
    if (!t || p.name == "nasion" || p.name == "inion" || p.name == "lpa" || p.name == "rpa")
      continue;
    const double d = (reg->head_T_model * p.pMm - t->pMm).norm();
    tt.push_back(d);
    if (p.name == "F3") e.f3Mm = d;
    if (p.name == "F4") e.f4Mm = d;
  }
  e.landmarks = eval::percentiles(lm);
  e.tenTwenty = eval::percentiles(tt);
  return e;
}

}  // namespace nasion::enroll
