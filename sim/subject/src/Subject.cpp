#include "nasion/sim/subject/Subject.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "NamedPoints.hpp"
#include "nasion/tracking/core/Random.hpp"

namespace nasion::sim {

namespace {

using phm::HeadModel;
using phm::kLandmarkCount;
using phm::NamedPoint;
using phm::TriangleMesh;

using V3 = Eigen::Vector3f;

float smoothstep(float e0, float e1, float x) noexcept {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

// Thin-plate spline R^2 -> R^2 through control points (Bookstein 1989): f(p) = A p + b +
// sum_i w_i U(|p - c_i|), U(r) = r^2 log r^2. Coordinates are normalised for conditioning.
class ThinPlateSpline {
 public:
  ThinPlateSpline(const std::array<Eigen::Vector2f, kLandmarkCount>& src,
                  const std::array<Eigen::Vector2f, kLandmarkCount>& dst) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& s : src) mean += s.cast<double>();
    mean /= static_cast<double>(kLandmarkCount);
    double spread = 0;
    for (const auto& s : src) spread += (s.cast<double>() - mean).norm();
    m_mean = mean;
    m_scale = spread > 0 ? static_cast<double>(kLandmarkCount) / spread : 1.0;
    const int n = static_cast<int>(kLandmarkCount);
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n + 3, n + 3);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 3, 2);
    for (int i = 0; i < n; ++i)
      m_c[static_cast<std::size_t>(i)] = norm(src[static_cast<std::size_t>(i)]);
    for (int i = 0; i < n; ++i) {
      const auto ci = m_c[static_cast<std::size_t>(i)];
      for (int j = 0; j < n; ++j)
        L(i, j) = kernel((ci - m_c[static_cast<std::size_t>(j)]).squaredNorm());
      L(i, i) += 1e-6;  // a touch of regularisation: inconsistent jaw points cannot fold the warp
      L(i, n) = 1;
      L(i, n + 1) = ci.x();
      L(i, n + 2) = ci.y();
      L(n, i) = 1;
      L(n + 1, i) = ci.x();
      L(n + 2, i) = ci.y();
      rhs.row(i) = dst[static_cast<std::size_t>(i)].cast<double>().transpose();
    }
    m_coef = L.colPivHouseholderQr().solve(rhs);
  }
  Eigen::Vector2f operator()(const Eigen::Vector2f& p) const {
    const Eigen::Vector2d q = norm(p);
    const int n = static_cast<int>(kLandmarkCount);
    Eigen::Vector2d r = m_coef.row(n).transpose() + m_coef.row(n + 1).transpose() * q.x() +
                        m_coef.row(n + 2).transpose() * q.y();
    for (int i = 0; i < n; ++i)
      r += m_coef.row(i).transpose() * kernel((q - m_c[static_cast<std::size_t>(i)]).squaredNorm());
    return r.cast<float>();
  }

 private:
  static double kernel(double r2) { return r2 > 1e-20 ? r2 * std::log(r2) : 0.0; }
  Eigen::Vector2d norm(const Eigen::Vector2f& p) const {
    return (p.cast<double>() - m_mean) * m_scale;
  }
  Eigen::Vector2d m_mean;
  double m_scale = 1;
  std::array<Eigen::Vector2d, kLandmarkCount> m_c;
  Eigen::MatrixXd m_coef;
};

core::Status checkInputs(const TriangleMesh& scanRas, const ScanAnnotation& annotation, int id) {
  if (id < 0) return core::makeError("subject id: must be >= 0, got " + std::to_string(id));
  if (scanRas.positions.empty() || scanRas.triangles.empty())
    return core::makeError("head scan: no geometry");
  if (annotation.frontalUv.size() != scanRas.positions.size())
    return core::makeError("head scan annotation: frontal coordinates do not match the vertices");
  for (const auto& s : annotation.landmarks) {
    if (s.triangle >= scanRas.triangles.size())
      return core::makeError("head scan annotation: landmark on a triangle out of range");
  }
  return core::Ok{};
}

// The surface point nearest to p0 on a front-facing triangle (the photograph is applied to the
// front of the face) whose interpolated photograph coordinates contain q; `fallback` if none does.
SurfacePoint surfacePointAtPhoto(const TriangleMesh& scanRas, const Subject& subj, const V3& p0,
                                 const Eigen::Vector2f& q, SurfacePoint fallback) {
  SurfacePoint found = fallback;
  float best = std::numeric_limits<float>::infinity();
  for (std::uint32_t t = 0; t < subj.triangles.size(); ++t) {
    const Triangle& tr = subj.triangles[t];
    const V3 c =
        (scanRas.positions[tr[0]] + scanRas.positions[tr[1]] + scanRas.positions[tr[2]]) / 3.0f;
    const float d = (c - p0).norm();
    if (d >= best) continue;
    const Eigen::Vector2f a = subj.photoUv[tr[0]], b = subj.photoUv[tr[1]],
                          cc = subj.photoUv[tr[2]];
    const float det = (b - a).x() * (cc - a).y() - (b - a).y() * (cc - a).x();
    if (std::abs(det) < 1e-9f) continue;
    const float b1 = ((q - a).x() * (cc - a).y() - (q - a).y() * (cc - a).x()) / det;
    const float b2 = ((b - a).x() * (q - a).y() - (b - a).y() * (q - a).x()) / det;
    if (b1 < 0 || b2 < 0 || b1 + b2 > 1) continue;
    const V3 n = (scanRas.positions[tr[1]] - scanRas.positions[tr[0]])
                     .cross(scanRas.positions[tr[2]] - scanRas.positions[tr[0]]);
    if (n.y() <= 0) continue;
    best = d;
    found = {t, b1, b2};
  }
  return found;
}

// Photograph coordinates of every vertex: the thin-plate spline frontal render -> photo. The
// renderer interpolates them linearly inside each triangle, so where the warp bends strongly (an
// open smile warped onto a closed mouth) a triangle's interpolated photo position differs from the
// spline's. The landmarks are therefore moved to the surface point whose *interpolated* photo
// coordinate is the photo landmark: the texture feature then sits exactly on the ground-truth
// landmark, whatever the warp does.
void warpPhotoOntoScan(const TriangleMesh& scanRas, const ScanAnnotation& annotation,
                       const SubjectLookInput& look, Subject& subj) {
  const ThinPlateSpline tps(annotation.landmarkUv, look.photoLandmarks);
  subj.photoUv.resize(scanRas.positions.size());
  for (std::size_t i = 0; i < scanRas.positions.size(); ++i)
    subj.photoUv[i] = tps(annotation.frontalUv[i]);
  for (std::size_t l = 0; l < kLandmarkCount; ++l) {
    const V3 p0 = pointOn(scanRas.positions, subj.triangles, subj.landmarks[l]);
    subj.landmarks[l] =
        surfacePointAtPhoto(scanRas, subj, p0, look.photoLandmarks[l], subj.landmarks[l]);
  }
}

struct Proportions {
  double eyeWidthMm = 90;  // outer eye corners
  V3 axisScale = V3::Ones();
};

// Scale to mm from the outer eye corners (exocanthion width, adult mean about 90 mm; range
// roughly 83-97 mm in anthropometric surveys), per-axis proportions, origin at the nasion
// (landmark 27).
Proportions scaleToMm(const TriangleMesh& scanRas, const ScanAnnotation& annotation, double vary,
                      core::SplitMix64& rng, Subject& subj) {
  const V3 l36 = pointOn(scanRas.positions, subj.triangles, annotation.landmarks[36]);
  const V3 l45 = pointOn(scanRas.positions, subj.triangles, annotation.landmarks[45]);
  const V3 n0 = pointOn(scanRas.positions, subj.triangles, annotation.landmarks[27]);
  Proportions pr;
  pr.eyeWidthMm = 90.0 * (1.0 + 0.05 * vary * rng.symmetric());
  const float scale = static_cast<float>(pr.eyeWidthMm / std::max(1e-6f, (l45 - l36).norm()));
  // Drawn z, y, x: the order in which GCC evaluated the three draws when they were constructor
  // arguments (whose order C++ leaves unspecified); named, every compiler makes the same subjects.
  const double sz = rng.symmetric(), sy = rng.symmetric(), sx = rng.symmetric();
  pr.axisScale =
      V3(static_cast<float>(1.0 + 0.04 * vary * sx), static_cast<float>(1.0 + 0.04 * vary * sy),
         static_cast<float>(1.0 + 0.04 * vary * sz));
  subj.positions.resize(scanRas.positions.size());
  for (std::size_t i = 0; i < scanRas.positions.size(); ++i)
    subj.positions[i] = ((scanRas.positions[i] - n0) * scale).cwiseProduct(pr.axisScale);
  return pr;
}

// Smooth local bumps along the normals (shape differences a global scale cannot make); none on
// subject 0.
void addBumps(int id, core::SplitMix64& rng, Subject& subj) {
  const auto n = vertexNormals(subj.positions, subj.triangles);
  const auto base = subj.positions;
  const int bumps = id == 0 ? 0 : 8;
  for (int b = 0; b < bumps; ++b) {
    // Centres on the head above the chin (z > -110 mm).
    V3 c;
    do {
      c = base[static_cast<std::size_t>(rng.uniform() * static_cast<double>(base.size()))];
    } while (c.z() < -110.0f);
    const float sigma = static_cast<float>(20.0 + 15.0 * rng.uniform());
    const float amp = static_cast<float>(2.5 * rng.symmetric());
    for (std::size_t i = 0; i < base.size(); ++i) {
      const float d2 = (base[i] - c).squaredNorm();
      subj.positions[i] += n[i] * (amp * std::exp(-d2 / (2 * sigma * sigma)));
    }
  }
}

// Re-centres on the (moved) nasion and recomputes the normals.
void centreOnNasion(Subject& subj) {
  const V3 nasion = pointOn(subj.positions, subj.triangles, subj.landmarks[27]);
  for (auto& p : subj.positions) p -= nasion;
  subj.normals = vertexNormals(subj.positions, subj.triangles);
}

// Heights (S_head z, mm) that the skinning, the look and the face mask follow.
struct FaceLevels {
  float chinZ = 0;  // landmark 8
  float eyeZ = 0;   // mean of the outer eye corners
  float browZ = 0;  // the highest brow point
};
FaceLevels faceLevels(const std::array<V3, kLandmarkCount>& lm) {
  FaceLevels f;
  f.chinZ = lm[8].z();
  f.eyeZ = 0.5f * (lm[36].z() + lm[45].z());
  f.browZ = -1e9f;
  for (std::size_t i = 17; i <= 26; ++i) f.browZ = std::max(f.browZ, lm[i].z());
  return f;
}

// Skinning: the head moves rigidly above the chin; the neck blends into the torso.
void skin(float chinZ, Subject& subj) {
  subj.headWeight.resize(subj.positions.size());
  for (std::size_t i = 0; i < subj.positions.size(); ++i)
    subj.headWeight[i] = smoothstep(chinZ - 75.0f, chinZ - 20.0f, subj.positions[i].z());
}

// The face region of the frontal render that the photograph covers: an ellipse from the jaw's
// width and from above the brows to the chin.
struct Ellipse {
  Eigen::Vector2f centre, semiAxes;
};
Ellipse photoRegion(const ScanAnnotation& annotation) {
  float jawL = 1e9f, jawR = -1e9f, browTop = 1e9f, chinV = -1e9f;
  for (std::size_t i = 0; i < kLandmarkCount; ++i) {
    const auto& u = annotation.landmarkUv[i];
    jawL = std::min(jawL, u.x());
    jawR = std::max(jawR, u.x());
    if (i >= 17 && i <= 26) browTop = std::min(browTop, u.y());
    chinV = std::max(chinV, u.y());
  }
  const float top = browTop - 0.55f * (chinV - browTop);
  return {Eigen::Vector2f(0.5f * (jawL + jawR), 0.5f * (top + chinV)),
          Eigen::Vector2f(0.5f * (jawR - jawL) * 1.02f, 0.5f * (chinV - top) * 1.02f)};
}

// Appearance: where the photograph applies, and the albedo elsewhere (hair on the scalp and the
// back of the head, skin on the ears and neck, a shirt below the neck), with the subject's tone.
void paint(const ScanAnnotation& annotation, const SubjectLookInput& look, const FaceLevels& lv,
           double earZ, float lpaY, double vary, core::SplitMix64& rng, Subject& subj) {
  const Ellipse region = photoRegion(annotation);
  const float tone = static_cast<float>(1.0 + 0.12 * vary * rng.symmetric());
  // Drawn blue, green, red: the order GCC gave the draws as constructor arguments (see scaleToMm).
  const double ub = rng.uniform(), ug = rng.uniform(), ur = rng.uniform();
  const V3 shirt(static_cast<float>(40 + 120 * ur), static_cast<float>(40 + 100 * ug),
                 static_cast<float>(50 + 120 * ub));
  subj.photoWeight.resize(subj.positions.size());
  subj.albedo.resize(subj.positions.size());
  for (std::size_t i = 0; i < subj.positions.size(); ++i) {
    const V3& p = subj.positions[i];
    const Eigen::Vector2f& u = annotation.frontalUv[i];
    const float r = ((u - region.centre).cwiseQuotient(region.semiAxes)).norm();
    const float facing = smoothstep(0.15f, 0.45f, subj.normals[i].y());
    const Eigen::Vector2f& q = subj.photoUv[i];
    const bool inPhoto = q.x() >= 0 && q.y() >= 0 &&
                         q.x() <= static_cast<float>(look.photoWidth - 1) &&
                         q.y() <= static_cast<float>(look.photoHeight - 1);
    subj.photoWeight[i] = inPhoto ? (1.0f - smoothstep(0.85f, 1.0f, r)) * facing : 0.0f;
    // Per-vertex variation of a few percent.
    const float hair =
        std::max(smoothstep(lv.browZ + 35.0f, lv.browZ + 55.0f, p.z()),
                 smoothstep(static_cast<float>(earZ) - 30.0f, static_cast<float>(earZ), p.z()) *
                     smoothstep(lpaY + 10.0f, lpaY - 15.0f, p.y()));
    const float cloth = smoothstep(lv.chinZ - 70.0f, lv.chinZ - 95.0f, p.z());
    const std::uint64_t h = core::fibonacciHash(static_cast<std::uint64_t>(i)) >> 40;
    const float jitter = 1.0f + 0.06f * (static_cast<float>(h & 0xFFFF) / 65535.0f - 0.5f);
    V3 a = look.skinRgb * tone * (1 - hair) + look.hairRgb * hair;
    a = a * (1 - cloth) + shirt * cloth;
    subj.albedo[i] = (a * jitter).cwiseMin(255.0f);
  }
  subj.tone = tone;
}

// The PHM: the head above the neck, its face region, landmarks, named points and provenance.
HeadModel headModel(const Subject& subj, const std::array<V3, kLandmarkCount>& lm,
                    std::vector<NamedPoint> points, const Proportions& pr, const FaceLevels& lv) {
  HeadModel m;
  char idText[32];
  std::snprintf(idText, sizeof idText, "synthetic-%03d", subj.id);
  m.subjectId = idText;
  std::vector<std::int64_t> remap(subj.positions.size(), -1);
  for (std::size_t i = 0; i < subj.positions.size(); ++i) {
    if (subj.headWeight[i] < 0.999f) continue;
    remap[i] = static_cast<std::int64_t>(m.vertices.size());
    m.vertices.push_back(subj.positions[i]);
    m.normals.push_back(subj.normals[i]);
    const bool face =
        subj.normals[i].y() > 0.2f &&
        std::abs(subj.positions[i].x()) < 0.5f * static_cast<float>(pr.eyeWidthMm) + 10.0f &&
        subj.positions[i].z() > lv.chinZ - 5.0f && subj.positions[i].z() < lv.browZ + 40.0f;
    m.faceMask.push_back(face ? 1 : 0);
  }
  for (const Triangle& t : subj.triangles) {
    if (remap[t[0]] < 0 || remap[t[1]] < 0 || remap[t[2]] < 0) continue;
    m.triangles.push_back({static_cast<std::uint32_t>(remap[t[0]]),
                           static_cast<std::uint32_t>(remap[t[1]]),
                           static_cast<std::uint32_t>(remap[t[2]])});
  }
  for (std::size_t i = 0; i < kLandmarkCount; ++i) m.landmarks[i] = lm[i].cast<double>();
  m.points = std::move(points);
  char prov[256];
  std::snprintf(
      prov, sizeof prov,
      "{\"source\":\"synthetic\",\"model\":\"LeePerrySmith head scan (CC-BY 3.0)\","
      "\"subject\":%d,\"eye_width_mm\":%.3f,\"axis_scale\":[%.4f,%.4f,%.4f],\"tone\":%.4f}",
      subj.id, pr.eyeWidthMm, static_cast<double>(pr.axisScale.x()),
      static_cast<double>(pr.axisScale.y()), static_cast<double>(pr.axisScale.z()),
      static_cast<double>(subj.tone));
  m.provenance = prov;
  return m;
}

}  // namespace

core::Expected<Subject> buildSubject(const TriangleMesh& scanRas, const ScanAnnotation& annotation,
                                     const SubjectLookInput& look, int id) {
  if (auto s = checkInputs(scanRas, annotation, id); !s.ok()) return s.error();
  Subject subj;
  subj.id = id;
  subj.triangles = scanRas.triangles;
  subj.landmarks = annotation.landmarks;
  warpPhotoOntoScan(scanRas, annotation, look, subj);

  // The subject's variation is a pure function of its id, identical on every machine; the draws
  // below come in this order.
  core::SplitMix64 rng{0x6E6173696F6E0000ull + static_cast<std::uint64_t>(id) * 7919u};
  const double vary = id == 0 ? 0.0 : 1.0;  // subject 0 keeps the scan's own proportions
  const Proportions proportions = scaleToMm(scanRas, annotation, vary, rng, subj);
  addBumps(id, rng, subj);
  centreOnNasion(subj);

  std::array<V3, kLandmarkCount> lm;
  for (std::size_t i = 0; i < kLandmarkCount; ++i)
    lm[i] = pointOn(subj.positions, subj.triangles, subj.landmarks[i]);
  const FaceLevels levels = faceLevels(lm);
  const double earZ = levels.eyeZ - 12.0;  // the Frankfort plane, about 12 mm below the eyes
  auto points = placeNamedPoints(subj.positions, subj.triangles, lm[27].cast<double>(), earZ);
  if (!points.ok()) return points.error();
  const float lpaY = static_cast<float>((*points)[2].pMm.y());  // nasion, inion, lpa, rpa, ...
  skin(levels.chinZ, subj);
  paint(annotation, look, levels, earZ, lpaY, vary, rng, subj);
  subj.model = headModel(subj, lm, std::move(points.value()), proportions, levels);
  return subj;
}

}  // namespace nasion::sim
