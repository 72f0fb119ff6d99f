#include "nasion/tracking/enroll/FaceFit.hpp"

#include <cmath>
#include <cstdio>

#include "nasion/tracking/enroll/TenTwenty.hpp"

namespace nasion::enroll {

namespace {

using core::Vec3;

Vec3 meanOf(const std::array<Vec3, phm::kLandmarkCount>& lm, std::size_t a, std::size_t b) {
  Vec3 m = Vec3::Zero();
  for (std::size_t i = a; i <= b; ++i) m += lm[i];
  return m / static_cast<double>(b - a + 1);
}

std::vector<Eigen::Vector3f> normalsOf(const std::vector<Eigen::Vector3f>& v,
                                       const std::vector<Triangle>& t) {
  std::vector<Eigen::Vector3f> n(v.size(), Eigen::Vector3f::Zero());
  for (const Triangle& tr : t) {
    const Eigen::Vector3f f = (v[tr[1]] - v[tr[0]]).cross(v[tr[2]] - v[tr[0]]);
    for (std::uint32_t i : tr) n[i] += f;
  }
  for (auto& x : n) {
    const float l = x.norm();
    x = l > 0 ? Eigen::Vector3f(x / l) : Eigen::Vector3f(0, 0, 1);
  }
  return n;
}

// The preauricular points and the inion as the synthetic subjects place them
// (sim/subject/src/NamedPoints.cpp): rays at the Frankfort-plane height, 12 mm below the eyes.
core::Status addFiducials(const Surface& s, const Vec3& nasion, double eyeZ,
                          std::vector<phm::NamedPoint>& pts) {
  const double earZ = eyeZ - 12.0;
  Vec3 lpa, rpa, inion;
  if (!s.raycast({-250.0, -78.0, earZ}, {1, 0, 0}, lpa) ||
      !s.raycast({250.0, -78.0, earZ}, {-1, 0, 0}, rpa) ||
      !s.raycast({0.0, -400.0, earZ + 5.0}, {0, 1, 0}, inion))
    return core::makeError("face fit: the preauricular points or the inion could not be placed");
  pts.push_back({"nasion", nasion});
  pts.push_back({"inion", inion});
  pts.push_back({"lpa", lpa});
  pts.push_back({"rpa", rpa});
  return core::Ok{};
}

}  // namespace

core::Se3 headFrameFromLandmarks(const std::array<Vec3, phm::kLandmarkCount>& lm) {
  const Vec3 right = meanOf(lm, 36, 41), left = meanOf(lm, 42, 47);
  const Vec3 eyes = 0.5 * (right + left), mouth = meanOf(lm, 48, 67);
  const Vec3 x = (right - left).normalized();
  const Vec3 z = ((eyes - mouth) - x * x.dot(eyes - mouth)).normalized();
  const Vec3 y = z.cross(x);
  core::Mat3 R;  // rows: the S_head axes in the scan's frame
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return core::Se3(R, -(R * lm[27]));
}

core::Status annotateHead(phm::HeadModel& m, const std::array<Vec3, phm::kLandmarkCount>& lm,
                          const Surface& data) {
  m.normals = normalsOf(m.vertices, m.triangles);
  const Surface fitted(m.vertices, m.triangles);
  // The face: the vertices the data covers (within 3 mm).
  m.faceMask.assign(m.vertices.size(), 0);
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    Vec3 q, n;
    m.faceMask[i] = data.closest(m.vertices[i].cast<double>(), 3.0, q, n) ? 1 : 0;
  }
  // The landmarks put on the surface (they stay where they are when it is far).
  for (std::size_t i = 0; i < lm.size(); ++i) {
    Vec3 q, n;
    m.landmarks[i] = fitted.closest(lm[i], 10.0, q, n) ? q : lm[i];
  }
  const double eyeZ = 0.5 * (meanOf(lm, 36, 41).z() + meanOf(lm, 42, 47).z());
  m.points.clear();
  if (auto s = addFiducials(fitted, m.landmarks[27], eyeZ, m.points); !s.ok()) return s.error();
  Fiducials f{m.points[0].pMm, m.points[1].pMm, m.points[2].pMm, m.points[3].pMm};
  auto tt = placeTenTwenty(fitted, f);
  if (!tt.ok()) return core::makeError("face fit: " + tt.error().message);
  m.points.insert(m.points.end(), tt->begin(), tt->end());
  return core::Ok{};
}

core::Expected<FaceFitResult> fitHeadToFace(const LinearHead& prior, const FaceScan& scan,
                                            const std::string& subjectId,
                                            const FitOptions& options) {
  FaceFitResult out;
  FaceFitReport& rep = out.report;
  rep.head_T_scan = headFrameFromLandmarks(scan.landmarks);
  std::array<Vec3, phm::kLandmarkCount> lm;
  for (std::size_t i = 0; i < lm.size(); ++i) lm[i] = rep.head_T_scan * scan.landmarks[i];
  std::vector<Eigen::Vector3f> sv;
  sv.reserve(scan.vertices.size());
  for (const auto& v : scan.vertices)
    sv.push_back((rep.head_T_scan * v.cast<double>()).cast<float>());
  const Surface data(sv, scan.triangles);

  // Start: the prior's eyeballs behind the scan's eye contours (about 11 mm), scaled by the
  // distance between the eyes; the axes are both S_head's.
  const Eigen::Vector3f* le = prior.joint("joint-l-eye");
  const Eigen::Vector3f* re = prior.joint("joint-r-eye");
  if (!le || !re) return core::makeError("face fit: the prior has no eye joints");
  const Vec3 scanRight = meanOf(lm, 36, 41), scanLeft = meanOf(lm, 42, 47);
  const Vec3 priorEyes = 0.5 * (le->cast<double>() + re->cast<double>());
  FitOptions o = options;
  o.startScale = (scanRight - scanLeft).norm() / (re->cast<double>() - le->cast<double>()).norm();
  const Vec3 scanEyes = 0.5 * (scanRight + scanLeft) - Vec3(0, 11.0, 0);
  const core::Se3 start(core::Quat::Identity(), scanEyes - o.startScale * priorEyes);
  // The face region of the prior: in front of its eyeballs' plane less 25 mm.
  std::vector<std::uint8_t> mask(prior.base.size(), 0);
  for (std::size_t i = 0; i < prior.base.size(); ++i)
    mask[i] = prior.base[i].y() > priorEyes.y() - 25.0 ? 1 : 0;
  auto fit = fitLinearHead(prior, mask, data, start, o);
  if (!fit.ok()) return fit.error();
  rep.fit = *fit;

  phm::HeadModel& m = out.model;
  m.subjectId = subjectId;
  for (const auto& v : prior.shape(fit->weights))
    m.vertices.push_back((fit->data_T_model * (fit->scale * v.cast<double>())).cast<float>());
  m.triangles = prior.triangles;
  if (auto s = annotateHead(m, lm, data); !s.ok()) return s.error();
  const Surface fitted(m.vertices, m.triangles);
  // The scan's residual to the fit.
  double sse = 0;
  std::size_t near = 0;
  for (const auto& v : sv) {
    Vec3 q, n;
    if (!fitted.closest(v.cast<double>(), 5.0, q, n)) continue;
    sse += (q - v.cast<double>()).squaredNorm();
    ++near;
  }
  rep.faceRmsMm = near ? std::sqrt(sse / static_cast<double>(near)) : 0;
  rep.faceCoverage = sv.empty() ? 0 : static_cast<double>(near) / static_cast<double>(sv.size());
  // PROV: the model, its non-zero weights, the residuals.
  std::string w;
  for (std::size_t k = 0; k < fit->weights.size(); ++k) {
    if (std::abs(fit->weights[k]) < 1e-3) continue;
    char item[128];
    std::snprintf(item, sizeof item, "%s\"%s\":%.4f", w.empty() ? "" : ",",
                  prior.targets[k].name.c_str(), fit->weights[k]);
    w += item;
  }
  char head[256];
  std::snprintf(head, sizeof head,
                "{\"source\":\"face-scan\",\"model\":\"makehuman-head\",\"scale\":%.5f,"
                "\"face_rms_mm\":%.4f,\"face_coverage\":%.4f,\"fit_rms_mm\":%.4f,",
                fit->scale, rep.faceRmsMm, rep.faceCoverage, fit->rmsMm);
  m.provenance = std::string(head) + "\"coefficients\":{" + w + "}}";
  return out;
}

}  // namespace nasion::enroll
