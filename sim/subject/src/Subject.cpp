#include "nasion/sim/subject/Subject.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "nasion/tracking/core/Random.hpp"

namespace nasion::sim {

namespace {

using phm::HeadModel;
using phm::kLandmarkCount;
using phm::NamedPoint;
using phm::TriangleMesh;

using V3 = Eigen::Vector3f;
using V3d = Eigen::Vector3d;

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

struct Caster {
  const std::vector<V3>& p;
  const std::vector<Triangle>& t;
  // Nearest hit from `origin` along `dir`.
  bool cast(const V3d& origin, const V3d& dir, V3d& hit) const {
    double th = 0;
    if (!raycast(p, t, origin, dir.normalized(), th)) return false;
    hit = origin + dir.normalized() * th;
    return true;
  }
};

// Surface points along an arc of rays from `c` in the plane spanned by e1 (angle 0) and e2
// (angle pi/2), from angle 0 to `end`; returns the points at the given fractions of arc length.
bool arcPoints(const Caster& caster, const V3d& c, const V3d& e1, const V3d& e2, double end,
               const std::vector<double>& fractions, std::vector<V3d>& out) {
  constexpr int kSteps = 240;
  std::vector<V3d> pts;
  std::vector<double> len;
  for (int k = 0; k <= kSteps; ++k) {
    const double a = end * k / kSteps;
    V3d hit;
    if (!caster.cast(c, std::cos(a) * e1 + std::sin(a) * e2, hit)) continue;
    len.push_back(pts.empty() ? 0.0 : len.back() + (hit - pts.back()).norm());
    pts.push_back(hit);
  }
  if (pts.size() < kSteps / 2) return false;
  out.clear();
  for (double f : fractions) {
    const double target = f * len.back();
    const auto it = std::lower_bound(len.begin(), len.end(), target);
    const std::size_t i =
        std::min<std::size_t>(static_cast<std::size_t>(it - len.begin()), pts.size() - 1);
    if (i == 0) {
      out.push_back(pts[0]);
      continue;
    }
    const double s = (target - len[i - 1]) / std::max(1e-9, len[i] - len[i - 1]);
    out.push_back(pts[i - 1] + (pts[i] - pts[i - 1]) * s);
  }
  return true;
}

double angleInPlane(const V3d& v, const V3d& e1, const V3d& e2) {
  double a = std::atan2(v.dot(e2), v.dot(e1));
  if (a < 0) a += 2 * std::numbers::pi;
  return a;
}

}  // namespace

core::Expected<Subject> buildSubject(const TriangleMesh& scanRas, const ScanAnnotation& annotation,
                                     const SubjectLookInput& look, int id) {
  if (id < 0) return core::makeError("subject id: must be >= 0, got " + std::to_string(id));
  if (scanRas.positions.empty() || scanRas.triangles.empty())
    return core::makeError("head scan: no geometry");
  if (annotation.frontalUv.size() != scanRas.positions.size())
    return core::makeError("head scan annotation: frontal coordinates do not match the vertices");
  for (const auto& s : annotation.landmarks) {
    if (s.triangle >= scanRas.triangles.size())
      return core::makeError("head scan annotation: landmark on a triangle out of range");
  }

  Subject subj;
  subj.id = id;
  subj.triangles = scanRas.triangles;
  subj.landmarks = annotation.landmarks;

  // 0. Photograph coordinates of every vertex: the thin-plate spline frontal render -> photo.
  //    The renderer interpolates them linearly inside each triangle, so where the warp bends
  //    strongly (an open smile warped onto a closed mouth) a triangle's interpolated photo position
  //    differs from the spline's. The landmarks are therefore moved to the surface point whose
  //    *interpolated* photo coordinate is the photo landmark: the texture feature then sits exactly
  //    on the ground-truth landmark, whatever the warp does.
  const ThinPlateSpline tps(annotation.landmarkUv, look.photoLandmarks);
  subj.photoUv.resize(scanRas.positions.size());
  for (std::size_t i = 0; i < scanRas.positions.size(); ++i)
    subj.photoUv[i] = tps(annotation.frontalUv[i]);
  for (std::size_t l = 0; l < kLandmarkCount; ++l) {
    const V3 p0 = pointOn(scanRas.positions, subj.triangles, subj.landmarks[l]);
    const Eigen::Vector2f q = look.photoLandmarks[l];
    float best = std::numeric_limits<float>::infinity();
    for (std::uint32_t t = 0; t < subj.triangles.size(); ++t) {
      const Triangle& tr = subj.triangles[t];
      const V3 c =
          (scanRas.positions[tr[0]] + scanRas.positions[tr[1]] + scanRas.positions[tr[2]]) / 3.0f;
      const float d = (c - p0).norm();
      if (d >= best) continue;
      // Front-facing triangles only (the photograph is applied to the front of the face).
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
      subj.landmarks[l] = {t, b1, b2};
    }
  }
  // The subject's variation is a pure function of its id, identical on every machine.
  core::SplitMix64 rng{0x6E6173696F6E0000ull + static_cast<std::uint64_t>(id) * 7919u};
  const double vary = id == 0 ? 0.0 : 1.0;  // subject 0 keeps the scan's own proportions

  // 1. Scale to mm from the outer eye corners (exocanthion width, adult mean about 90 mm; range
  //    roughly 83-97 mm in anthropometric surveys), origin at the nasion (landmark 27).
  const V3 l36 = pointOn(scanRas.positions, subj.triangles, annotation.landmarks[36]);
  const V3 l45 = pointOn(scanRas.positions, subj.triangles, annotation.landmarks[45]);
  const V3 n0 = pointOn(scanRas.positions, subj.triangles, annotation.landmarks[27]);
  const double eyeWidthMm = 90.0 * (1.0 + 0.05 * vary * rng.symmetric());
  const float scale = static_cast<float>(eyeWidthMm / std::max(1e-6f, (l45 - l36).norm()));
  const V3 axisScale(static_cast<float>(1.0 + 0.04 * vary * rng.symmetric()),
                     static_cast<float>(1.0 + 0.04 * vary * rng.symmetric()),
                     static_cast<float>(1.0 + 0.04 * vary * rng.symmetric()));
  subj.positions.resize(scanRas.positions.size());
  for (std::size_t i = 0; i < scanRas.positions.size(); ++i)
    subj.positions[i] = ((scanRas.positions[i] - n0) * scale).cwiseProduct(axisScale);

  // 2. Smooth local bumps along the normals (shape differences a global scale cannot make).
  {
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
  // Re-centre on the (moved) nasion.
  const V3 nasion = pointOn(subj.positions, subj.triangles, subj.landmarks[27]);
  for (auto& p : subj.positions) p -= nasion;
  subj.normals = vertexNormals(subj.positions, subj.triangles);

  std::array<V3, kLandmarkCount> lm;
  for (std::size_t i = 0; i < kLandmarkCount; ++i)
    lm[i] = pointOn(subj.positions, subj.triangles, subj.landmarks[i]);
  const float chinZ = lm[8].z();
  const float eyeZ = 0.5f * (lm[36].z() + lm[45].z());
  float browZ = -1e9f;
  for (std::size_t i = 17; i <= 26; ++i) browZ = std::max(browZ, lm[i].z());

  // 3. Named points.
  const Caster caster{subj.positions, subj.triangles};
  std::vector<NamedPoint> points;
  points.push_back({"nasion", lm[27].cast<double>()});
  // Preauricular points and inion at the Frankfort-plane height (about 12 mm below the eyes):
  // rays from outside towards the midline in front of the tragus, and from behind along the
  // midline.
  const double earZ = eyeZ - 12.0;
  V3d lpa, rpa, inion;
  if (!caster.cast({-250.0, -78.0, earZ}, {1, 0, 0}, lpa) ||
      !caster.cast({250.0, -78.0, earZ}, {-1, 0, 0}, rpa) ||
      !caster.cast({0.0, -400.0, earZ + 5.0}, {0, 1, 0}, inion))
    return core::makeError("head scan: the preauricular points or the inion could not be placed");
  points.push_back({"inion", inion});
  points.push_back({"lpa", lpa});
  points.push_back({"rpa", rpa});

  // 10-20 positions (Jasper 1958; Oostenveld & Praamstra 2001 for the T7/T8/P7/P8 names): arcs of
  // the scalp from the centre between the preauricular points.
  V3d c = 0.5 * (lpa + rpa);
  c.x() = 0;
  const V3d nas = lm[27].cast<double>();
  std::vector<V3d> mid, cor, circ;
  {
    const V3d e1 = (nas - c).normalized();
    const V3d e2 = (V3d(0, 0, 1) - e1 * e1.z()).normalized();
    const double end = angleInPlane(inion - c, e1, e2);
    if (!arcPoints(caster, c, e1, e2, end, {0.1, 0.3, 0.5, 0.7, 0.9}, mid))
      return core::makeError("head scan: the midline arc could not be traced");
  }
  const V3d cz = mid[2];
  {
    const V3d e1 = (lpa - c).normalized();
    V3d e2 = (cz - c) - e1 * e1.dot(cz - c);
    e2.normalize();
    const double end = angleInPlane(rpa - c, e1, e2);
    if (!arcPoints(caster, c, e1, e2, end, {0.1, 0.3, 0.5, 0.7, 0.9}, cor))
      return core::makeError("head scan: the coronal arc could not be traced");
  }
  {
    const V3d fpz = mid[0], t7 = cor[0];
    const V3d e1 = (fpz - c).normalized();
    V3d e2 = (t7 - c) - e1 * e1.dot(t7 - c);
    e2.normalize();
    if (!arcPoints(caster, c, e1, e2, 2 * std::numbers::pi,
                   {0.05, 0.15, 0.35, 0.45, 0.55, 0.65, 0.85, 0.95}, circ))
      return core::makeError("head scan: the circumference could not be traced");
  }
  const auto add = [&](const char* name, const V3d& p) { points.push_back({name, p}); };
  add("Fpz", mid[0]);
  add("Fz", mid[1]);
  add("Cz", mid[2]);
  add("Pz", mid[3]);
  add("Oz", mid[4]);
  add("T7", cor[0]);
  add("C3", cor[1]);
  add("C4", cor[3]);
  add("T8", cor[4]);
  add("Fp1", circ[0]);
  add("F7", circ[1]);
  add("P7", circ[2]);
  add("O1", circ[3]);
  add("O2", circ[4]);
  add("P8", circ[5]);
  add("F8", circ[6]);
  add("Fp2", circ[7]);
  const auto between = [&](const char* name, std::initializer_list<const char*> around) -> bool {
    V3d dir = V3d::Zero();
    for (const char* a : around) {
      for (const auto& p : points) {
        if (p.name == a) dir += (p.pMm - c).normalized();
      }
    }
    V3d hit;
    if (!caster.cast(c, dir, hit)) return false;
    points.push_back({name, hit});
    return true;
  };
  if (!between("F3", {"Fz", "F7", "Fp1", "C3"}) || !between("F4", {"Fz", "F8", "Fp2", "C4"}) ||
      !between("P3", {"Pz", "P7", "O1", "C3"}) || !between("P4", {"Pz", "P8", "O2", "C4"}))
    return core::makeError("head scan: an intermediate 10-20 position could not be placed");

  // 4. Skinning: the head moves rigidly above the chin; the neck blends into the torso.
  subj.headWeight.resize(subj.positions.size());
  for (std::size_t i = 0; i < subj.positions.size(); ++i)
    subj.headWeight[i] = smoothstep(chinZ - 75.0f, chinZ - 20.0f, subj.positions[i].z());

  // 5. Appearance: where the photograph applies, and the albedo elsewhere.
  float jawL = 1e9f, jawR = -1e9f, browTop = 1e9f, chinV = -1e9f;
  for (std::size_t i = 0; i < kLandmarkCount; ++i) {
    const auto& u = annotation.landmarkUv[i];
    jawL = std::min(jawL, u.x());
    jawR = std::max(jawR, u.x());
    if (i >= 17 && i <= 26) browTop = std::min(browTop, u.y());
    chinV = std::max(chinV, u.y());
  }
  const float top = browTop - 0.55f * (chinV - browTop);
  const Eigen::Vector2f ec(0.5f * (jawL + jawR), 0.5f * (top + chinV));
  const Eigen::Vector2f ea(0.5f * (jawR - jawL) * 1.02f, 0.5f * (chinV - top) * 1.02f);
  const float tone = static_cast<float>(1.0 + 0.12 * vary * rng.symmetric());
  const V3 shirt(static_cast<float>(40 + 120 * rng.uniform()),
                 static_cast<float>(40 + 100 * rng.uniform()),
                 static_cast<float>(50 + 120 * rng.uniform()));
  subj.photoWeight.resize(subj.positions.size());
  subj.albedo.resize(subj.positions.size());
  const float lpaY = static_cast<float>(lpa.y());
  for (std::size_t i = 0; i < subj.positions.size(); ++i) {
    const V3& p = subj.positions[i];
    const Eigen::Vector2f& u = annotation.frontalUv[i];
    const float r = ((u - ec).cwiseQuotient(ea)).norm();
    const float facing = smoothstep(0.15f, 0.45f, subj.normals[i].y());
    const Eigen::Vector2f& q = subj.photoUv[i];
    const bool inPhoto = q.x() >= 0 && q.y() >= 0 &&
                         q.x() <= static_cast<float>(look.photoWidth - 1) &&
                         q.y() <= static_cast<float>(look.photoHeight - 1);
    subj.photoWeight[i] = inPhoto ? (1.0f - smoothstep(0.85f, 1.0f, r)) * facing : 0.0f;
    // Albedo where the photograph does not reach: hair on the scalp and the back of the head,
    // skin on the ears and neck, a shirt below the neck. Per-vertex variation of a few percent.
    const float hair =
        std::max(smoothstep(browZ + 35.0f, browZ + 55.0f, p.z()),
                 smoothstep(static_cast<float>(earZ) - 30.0f, static_cast<float>(earZ), p.z()) *
                     smoothstep(lpaY + 10.0f, lpaY - 15.0f, p.y()));
    const float cloth = smoothstep(chinZ - 70.0f, chinZ - 95.0f, p.z());
    const std::uint64_t h = core::fibonacciHash(static_cast<std::uint64_t>(i)) >> 40;
    const float jitter = 1.0f + 0.06f * (static_cast<float>(h & 0xFFFF) / 65535.0f - 0.5f);
    V3 a = look.skinRgb * tone * (1 - hair) + look.hairRgb * hair;
    a = a * (1 - cloth) + shirt * cloth;
    subj.albedo[i] = (a * jitter).cwiseMin(255.0f);
  }

  // 6. The PHM: the head above the neck.
  HeadModel& m = subj.model;
  char idText[32];
  std::snprintf(idText, sizeof idText, "synthetic-%03d", id);
  m.subjectId = idText;
  std::vector<std::int64_t> remap(subj.positions.size(), -1);
  for (std::size_t i = 0; i < subj.positions.size(); ++i) {
    if (subj.headWeight[i] < 0.999f) continue;
    remap[i] = static_cast<std::int64_t>(m.vertices.size());
    m.vertices.push_back(subj.positions[i]);
    m.normals.push_back(subj.normals[i]);
    const bool face =
        subj.normals[i].y() > 0.2f &&
        std::abs(subj.positions[i].x()) < 0.5f * static_cast<float>(eyeWidthMm) + 10.0f &&
        subj.positions[i].z() > chinZ - 5.0f && subj.positions[i].z() < browZ + 40.0f;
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
      id, eyeWidthMm, static_cast<double>(axisScale.x()), static_cast<double>(axisScale.y()),
      static_cast<double>(axisScale.z()), static_cast<double>(tone));
  m.provenance = prov;
  subj.tone = tone;
  return subj;
}

}  // namespace nasion::sim
