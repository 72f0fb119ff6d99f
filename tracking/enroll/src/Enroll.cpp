#include "nasion/tracking/enroll/Enroll.hpp"

#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <unordered_map>

#include "nasion/tracking/enroll/HeadRegistration.hpp"

namespace nasion::enroll {

namespace {

using core::Vec3;
constexpr double kDeg = std::numbers::pi / 180.0;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The face region in the head frame of the registration (origin at the first frame's nasion,
// S_head axes from its landmarks): chin to well above the brows, in front of the ears.
struct FaceBox {
  double zMin = 0, zMax = 0, halfWidth = 0, yMin = -60.0;
  bool contains(const Vec3& p) const noexcept {
    return p.z() > zMin && p.z() < zMax && std::abs(p.x()) < halfWidth && p.y() > yMin;
  }
};

FaceBox faceBox(const std::array<Vec3, 68>& lm) {
  FaceBox b;
  double brow = -1e9;
  for (std::size_t i = 17; i <= 26; ++i) brow = std::max(brow, lm[i].z());
  b.zMin = lm[8].z() - 8.0;
  b.zMax = brow + 45.0;
  b.halfWidth = std::max(0.5 * std::abs(lm[36].x() - lm[45].x()) + 30.0,
                         0.5 * std::abs(lm[0].x() - lm[16].x()) + 10.0);
  return b;
}

// The template grid: cells of (azimuth about the vertical axis x = 0, y = kAxisY; height z).
class CylinderGrid {
 public:
  static constexpr double kAxisY = -80.0, kRadius = 90.0, kMaxAzimuth = 100.0 * kDeg;
  CylinderGrid(const FaceBox& box, double cellMm)
      : m_z0(box.zMin), m_dz(cellMm), m_dTheta(cellMm / kRadius) {
    m_nTheta = static_cast<int>(2 * kMaxAzimuth / m_dTheta) + 1;
    m_nZ = static_cast<int>((box.zMax - box.zMin) / m_dz) + 1;
    m_cells.assign(static_cast<std::size_t>(m_nTheta) * static_cast<std::size_t>(m_nZ), Cell{});
  }
  struct Cell {
    Vec3 sum = Vec3::Zero();
    double r = 0, r2 = 0;
    std::uint32_t n = 0;
  };
  static double radius(const Vec3& p) noexcept { return std::hypot(p.x(), p.y() - kAxisY); }
  int index(const Vec3& p) const noexcept {
    const double th = std::atan2(p.x(), p.y() - kAxisY);
    const int i = static_cast<int>(std::floor((th + kMaxAzimuth) / m_dTheta));
    const int j = static_cast<int>(std::floor((p.z() - m_z0) / m_dz));
    if (i < 0 || j < 0 || i >= m_nTheta || j >= m_nZ) return -1;
    return j * m_nTheta + i;
  }
  Cell& at(int k) noexcept { return m_cells[static_cast<std::size_t>(k)]; }
  int nTheta() const noexcept { return m_nTheta; }
  int nZ() const noexcept { return m_nZ; }
  void clear() { std::fill(m_cells.begin(), m_cells.end(), Cell{}); }

 private:
  double m_z0, m_dz, m_dTheta;
  int m_nTheta = 0, m_nZ = 0;
  std::vector<Cell> m_cells;
};

struct Template {
  FaceScan scan;  // vertices and triangles (head frame of the registration)
  double rmsMm = 0;
};

// Visits every point of the frames in use inside the box, in the head frame.
template <class F>
void forEachPoint(std::span<const EnrollFrame> frames, const std::vector<core::Se3>& head_T_ref,
                  const std::vector<std::uint8_t>& use, const FaceBox& box, F&& f) {
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!use[i]) continue;
    const core::Mat3 R = head_T_ref[i].rotationMatrix();
    const Vec3 t = head_T_ref[i].translation();
    for (const auto& pts : frames[i].points) {
      for (const auto& p : pts) {
        const Vec3 h = R * p.cast<double>() + t;
        if (box.contains(h)) f(h);
      }
    }
  }
}

// The registered points merged by cell: the mean of each cell's points within 3 mm (radially) of
// the cell's first mean, meshed over the grid's quads of four valid cells.
Template buildTemplate(std::span<const EnrollFrame> frames,
                       const std::vector<core::Se3>& head_T_ref,
                       const std::vector<std::uint8_t>& use, const FaceBox& box,
                       const EnrollOptions& o, double cellMm) {
  CylinderGrid grid(box, cellMm);
  forEachPoint(frames, head_T_ref, use, box, [&](const Vec3& h) {
    const int k = grid.index(h);
    if (k < 0) return;
    auto& c = grid.at(k);
    c.r += CylinderGrid::radius(h);
    ++c.n;
  });
  std::vector<double> meanR(static_cast<std::size_t>(grid.nTheta() * grid.nZ()), 0.0);
  for (std::size_t k = 0; k < meanR.size(); ++k) {
    const auto& c = grid.at(static_cast<int>(k));
    meanR[k] = c.n ? c.r / c.n : 0.0;
  }
  grid.clear();
  forEachPoint(frames, head_T_ref, use, box, [&](const Vec3& h) {
    const int k = grid.index(h);
    if (k < 0) return;
    const double r = CylinderGrid::radius(h);
    if (std::abs(r - meanR[static_cast<std::size_t>(k)]) > 3.0) return;
    auto& c = grid.at(k);
    c.sum += h;
    c.r += r;
    c.r2 += r * r;
    ++c.n;
  });
  Template t;
  std::vector<std::int64_t> vi(meanR.size(), -1);
  double ss = 0, nn = 0;
  for (std::size_t k = 0; k < meanR.size(); ++k) {
    const auto& c = grid.at(static_cast<int>(k));
    if (c.n < o.minCellCount) continue;
    vi[k] = static_cast<std::int64_t>(t.scan.vertices.size());
    t.scan.vertices.push_back((c.sum / c.n).cast<float>());
    ss += c.r2 - c.r * c.r / c.n;
    nn += c.n;
  }
  t.rmsMm = nn > 0 ? std::sqrt(std::max(0.0, ss / nn)) : 0;
  const auto edgeOk = [&](std::int64_t a, std::int64_t b) {
    return (t.scan.vertices[static_cast<std::size_t>(a)] -
            t.scan.vertices[static_cast<std::size_t>(b)])
               .norm() < 4.0f * static_cast<float>(cellMm);
  };
  const int nt = grid.nTheta();
  for (int j = 0; j + 1 < grid.nZ(); ++j) {
    for (int i = 0; i + 1 < nt; ++i) {
      const auto cell = [&](int ii, int jj) {
        const int k = jj * nt + ii;
        return vi[static_cast<std::size_t>(k)];
      };
      const std::int64_t a = cell(i, j), b = cell(i + 1, j), c = cell(i, j + 1),
                         d = cell(i + 1, j + 1);
      if (a < 0 || b < 0 || c < 0 || d < 0) continue;
      if (!edgeOk(a, b) || !edgeOk(a, c) || !edgeOk(b, d) || !edgeOk(c, d) || !edgeOk(b, c))
        continue;
      // Azimuth grows towards +x, z upwards: (a, c, b) faces away from the axis.
      const auto u = [](std::int64_t x) { return static_cast<std::uint32_t>(x); };
      t.scan.triangles.push_back({u(a), u(c), u(b)});
      t.scan.triangles.push_back({u(b), u(c), u(d)});
    }
  }
  return t;
}

// The frame's points in box (with the pose given), evenly subsampled to at most n.
std::vector<Vec3> icpSource(const EnrollFrame& f, const core::Se3& head_T_ref, const FaceBox& box,
                            std::size_t n) {
  std::vector<Vec3> all;
  for (const auto& pts : f.points) {
    for (const auto& p : pts) {
      const Vec3 q = p.cast<double>();
      if (box.contains(head_T_ref * q)) all.push_back(q);
    }
  }
  if (all.size() <= n) return all;
  std::vector<Vec3> out;
  out.reserve(n);
  const double step = static_cast<double>(all.size()) / static_cast<double>(n);
  for (std::size_t k = 0; k < n; ++k)
    out.push_back(all[static_cast<std::size_t>(static_cast<double>(k) * step)]);
  return out;
}

// The skin bias: the median of the frames' samples, removed from every point along its ray.
void removeBias(std::span<EnrollFrame> frames, const DepthCameras& cams, bool estimate,
                EnrollReport& rep) {
  std::vector<double> s;
  for (const auto& f : frames)
    for (float b : f.biasSamples) s.push_back(b);
  rep.biasSamples = s.size();
  rep.skinBiasMm = estimate && s.size() >= 20 ? std::clamp(median(s), -10.0, 10.0) : 0.0;
  if (rep.skinBiasMm == 0.0) return;
  for (auto& f : frames) {
    for (int c = 0; c < 2; ++c) {
      for (auto& p : f.points[c]) {
        const Vec3 d = p.cast<double>() - cams.centre[c];
        const double z = d.dot(cams.axis[c]);
        if (z > 1.0) p = (p.cast<double>() - rep.skinBiasMm * d / z).cast<float>();
      }
    }
  }
}

std::vector<Eigen::Vector3f> vertexNormals(const std::vector<Eigen::Vector3f>& v,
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

}  // namespace

core::Expected<FrameRegistration> registerFaceFrames(std::span<const EnrollFrame> frames,
                                                     const EnrollOptions& o, EnrollReport& rep) {
  const std::size_t n = frames.size();
  std::size_t first = n;
  for (std::size_t i = 0; i < n && first == n; ++i)
    if (frames[i].haveLandmarks) first = i;
  if (first == n)
    return core::makeError(
        "no face: the landmarks were found in both colour images of no frame (is the subject in "
        "front of both cameras?)");
  FrameRegistration g;
  g.head_T_ref.assign(n, core::Se3());
  g.used.assign(n, 0);
  g.icpRms.assign(n, 0.0);
  const core::Se3 head_T_ref0 = headFrameFromLandmarks(frames[first].landmarks);
  std::array<Vec3, 68> refLm;
  for (std::size_t k = 0; k < 68; ++k) refLm[k] = head_T_ref0 * frames[first].landmarks[k];
  const FaceBox box = faceBox(refLm);
  // Seeds: the landmarks (brows, nose, eyes) fitted rigidly to the first frame's.
  std::vector<Vec3> src, dst;
  for (std::size_t k = 17; k < 48; ++k) dst.push_back(refLm[k]);
  std::vector<std::uint8_t> seeded(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!frames[i].haveLandmarks) continue;
    src.assign(frames[i].landmarks.begin() + 17, frames[i].landmarks.begin() + 48);
    auto T = fitRigid(src, dst);
    if (!T.ok()) continue;
    g.head_T_ref[i] = *T;
    seeded[i] = 1;
    g.used[i] = frames[i].points[0].size() + frames[i].points[1].size() >= o.minPoints;
  }
  std::vector<std::string> why(n);
  for (int round = 0; round < o.rounds; ++round) {
    // Registered against a template of twice the cell (a quarter of the triangles to search).
    const Template tmpl = buildTemplate(frames, g.head_T_ref, g.used, box, o, 2.0 * o.cellMm);
    if (tmpl.scan.triangles.size() < 100)
      return core::makeError("the face template has too few cells: too few usable frames");
    const Surface surf(tmpl.scan.vertices, tmpl.scan.triangles, 4.0);
    IcpCriteria c;
    c.maxIterations = 12;
    c.maxDistanceMm = round == 0 ? 8.0 : 5.0;
    c.finalDistanceMm = round == 0 ? 3.0 : 2.0;
    bool havePrev = false;
    core::Se3 prev;
    for (std::size_t i = 0; i < n; ++i) {
      const EnrollFrame& f = frames[i];
      g.used[i] = 0;
      if (f.points[0].size() + f.points[1].size() < o.minPoints) {
        why[i] = "too few depth points";
        continue;
      }
      // Round 0 starts from the landmark seed; later rounds from the last round's pose.
      const bool own = round == 0 ? seeded[i] != 0 : g.icpRms[i] > 0;
      if (!own && !havePrev) {
        why[i] = "no landmarks and no registered neighbour";
        continue;
      }
      const core::Se3 start = own ? g.head_T_ref[i] : prev;
      const std::vector<Vec3> pts = icpSource(f, start, box, o.icpPoints);
      const IcpResult r = icpPointToPlane(pts, surf, start, c);
      if (r.status == IcpStatus::TooFewPoints || pts.size() < o.minPoints / 2) {
        why[i] = "too few points near the template";
        continue;
      }
      if (r.rmsMm > o.maxIcpRmsMm || r.inlierFraction < o.minInlierFraction) {
        why[i] = "registration residual (blur, occlusion or expression)";
        continue;
      }
      g.head_T_ref[i] = r.target_T_source;
      g.icpRms[i] = r.rmsMm;
      g.used[i] = 1;
      prev = r.target_T_source;
      havePrev = true;
    }
  }
  Template tmpl = buildTemplate(frames, g.head_T_ref, g.used, box, o, o.cellMm);
  g.scan = std::move(tmpl.scan);
  g.first = first;
  std::vector<double> rms;
  std::vector<std::pair<std::string, std::size_t>> rejected;
  for (std::size_t i = 0; i < n; ++i) {
    if (g.used[i]) {
      rms.push_back(g.icpRms[i]);
      continue;
    }
    auto it = std::find_if(rejected.begin(), rejected.end(),
                           [&](const auto& x) { return x.first == why[i]; });
    if (it == rejected.end())
      rejected.emplace_back(why[i], 1);
    else
      ++it->second;
  }
  rep.rejected = rejected;
  rep.framesUsed = rms.size();
  rep.registrationRmsMm = median(rms);
  rep.templateRmsMm = tmpl.rmsMm;
  rep.templateVertices = g.scan.vertices.size();
  // The range of motion relative to the first frame (head axes: yaw about z, pitch about x).
  for (std::size_t i = 0; i < n; ++i) {
    if (!g.used[i]) continue;
    const Vec3 w =
        core::logSo3(g.head_T_ref[first].rotation() * g.head_T_ref[i].rotation().conjugate()) /
        kDeg;
    rep.yawLeftDeg = std::max(rep.yawLeftDeg, w.z());
    rep.yawRightDeg = std::max(rep.yawRightDeg, -w.z());
    rep.pitchUpDeg = std::max(rep.pitchUpDeg, w.x());
    rep.pitchDownDeg = std::max(rep.pitchDownDeg, -w.x());
  }
  if (rep.framesUsed < o.minFrames) {
    return core::makeError("too few usable frames: " + std::to_string(rep.framesUsed) + " of " +
                           std::to_string(n) + " (need " + std::to_string(o.minFrames) +
                           "; a longer scan, or less motion blur and occlusion)");
  }
  return g;
}

namespace {

// The 68 landmarks in the registration's head frame: per landmark the component-wise median over
// the used frames that face the cameras (within 20 deg of yaw and 15 of pitch of the first).
std::array<Vec3, 68> headLandmarks(std::span<const EnrollFrame> frames,
                                   const FrameRegistration& g) {
  const std::size_t first = g.first;
  std::vector<std::size_t> pick, any;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!g.used[i] || !frames[i].haveLandmarks) continue;
    any.push_back(i);
    const Vec3 w =
        core::logSo3(g.head_T_ref[first].rotation() * g.head_T_ref[i].rotation().conjugate());
    if (std::abs(w.z()) < 20 * kDeg && std::abs(w.x()) < 15 * kDeg) pick.push_back(i);
  }
  if (pick.size() < 5) pick = any;
  std::array<Vec3, 68> lm;
  std::vector<double> c[3];
  for (std::size_t k = 0; k < 68; ++k) {
    for (auto& x : c) x.clear();
    for (std::size_t i : pick) {
      const Vec3 p = g.head_T_ref[i] * frames[i].landmarks[k];
      for (int a = 0; a < 3; ++a) c[a].push_back(p[a]);
    }
    lm[k] = Vec3(median(c[0]), median(c[1]), median(c[2]));
  }
  return lm;
}

// Coverage: the fraction of the face region (as the synthetic subjects' mask: facing forward,
// chin to 40 mm above the brows, within 10 mm beside the outer eye corners) of the model that has
// data within 3 mm.
double faceCoverage(const phm::HeadModel& m, const Surface& data) {
  double brow = -1e9;
  for (std::size_t i = 17; i <= 26; ++i) brow = std::max(brow, m.landmarks[i].z());
  const double halfWidth = 0.5 * (m.landmarks[45] - m.landmarks[36]).norm() + 10.0;
  std::size_t in = 0, covered = 0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    const Vec3 p = m.vertices[i].cast<double>();
    if (m.normals[i].y() <= 0.2f || std::abs(p.x()) >= halfWidth ||
        p.z() <= m.landmarks[8].z() - 5.0 || p.z() >= brow + 40.0)
      continue;
    ++in;
    Vec3 q, nn;
    if (data.closest(p, 3.0, q, nn)) ++covered;
  }
  return in ? static_cast<double>(covered) / static_cast<double>(in) : 0.0;
}

}  // namespace

void subdivide(std::vector<Eigen::Vector3f>& v, std::vector<Triangle>& tris) {
  std::unordered_map<std::uint64_t, std::uint32_t> mid;
  const auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    auto [it, fresh] = mid.try_emplace(key, static_cast<std::uint32_t>(v.size()));
    if (fresh) v.push_back(0.5f * (v[a] + v[b]));
    return it->second;
  };
  std::vector<Triangle> out;
  out.reserve(tris.size() * 4);
  for (const Triangle& t : tris) {
    const std::uint32_t ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]),
                        ca = midpoint(t[2], t[0]);
    out.push_back({t[0], ab, ca});
    out.push_back({ab, t[1], bc});
    out.push_back({ca, bc, t[2]});
    out.push_back({ab, bc, ca});
  }
  tris = std::move(out);
}

double refineAlongNormals(std::vector<Eigen::Vector3f>& v, const std::vector<Triangle>& tris,
                          const Surface& data, double stiffness, double anchor, int iterations,
                          double maxDistanceMm) {
  RefineSchedule s;
  s.iterations = iterations;
  s.startStiffness = s.endStiffness = stiffness;
  s.startDistanceMm = s.endDistanceMm = maxDistanceMm;
  s.anchor = anchor;
  return refineAlongNormals(v, tris, data, s);
}

double refineAlongNormals(std::vector<Eigen::Vector3f>& v, const std::vector<Triangle>& tris,
                          const Surface& data, const RefineSchedule& sched) {
  const int iterations = sched.iterations;
  const double anchor = sched.anchor;
  const std::size_t n = v.size();
  // The membrane: stiffness / 2 per triangle edge (an inner edge is in two triangles).
  std::vector<Eigen::Triplet<double>> lap;
  lap.reserve(tris.size() * 12);
  for (const Triangle& t : tris) {
    for (int e = 0; e < 3; ++e) {
      const int a = static_cast<int>(t[static_cast<std::size_t>(e)]);
      const int b = static_cast<int>(t[static_cast<std::size_t>((e + 1) % 3)]);
      const double w = 0.5;
      lap.emplace_back(a, a, w);
      lap.emplace_back(b, b, w);
      lap.emplace_back(a, b, -w);
      lap.emplace_back(b, a, -w);
    }
  }
  double rms = 0;
  const int nn = static_cast<int>(n);
  for (int it = 0; it <= iterations; ++it) {
    // Coarse to fine (Amberg et al. 2007's schedule): far correspondences and a stiff membrane
    // first, then nearer ones and a softer one; geometric steps from start to end.
    const double f =
        iterations > 1 ? std::min(1.0, static_cast<double>(it) / (iterations - 1)) : 1.0;
    const double maxDistanceMm =
        sched.startDistanceMm * std::pow(sched.endDistanceMm / sched.startDistanceMm, f);
    const double stiffness =
        sched.startStiffness * std::pow(sched.endStiffness / sched.startStiffness, f);
    const auto normals = vertexNormals(v, tris);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(nn), r = Eigen::VectorXd::Zero(nn);
    double ss = 0;
    std::size_t m = 0;
    for (std::size_t i = 0; i < n; ++i) {
      Vec3 q, qn;
      const Vec3 p = v[i].cast<double>(), ni = normals[i].cast<double>();
      if (!data.closest(p, maxDistanceMm, q, qn)) continue;
      const double cosA = qn.dot(ni);
      if (cosA < 0.5) continue;
      const Vec3 d = q - p;
      // The data's tangent plane at q met along the vertex normal; a closest point far to the
      // side (beyond the data's edge) is no correspondence.
      if ((d - ni * ni.dot(d)).norm() >
          sched.sidewaysMm + sched.sidewaysRatio * std::abs(ni.dot(d)))
        continue;
      const double ri = std::clamp(qn.dot(d) / cosA, -maxDistanceMm, maxDistanceMm);
      w[static_cast<int>(i)] = 1.0;
      r[static_cast<int>(i)] = ri;
      ss += ri * ri;
      ++m;
    }
    rms = m ? std::sqrt(ss / static_cast<double>(m)) : 0.0;
    if (it == iterations) break;
    std::vector<Eigen::Triplet<double>> trip = lap;
    for (auto& x : trip) x = Eigen::Triplet<double>(x.row(), x.col(), x.value() * stiffness);
    for (int i = 0; i < nn; ++i) trip.emplace_back(i, i, w[i] + anchor);
    Eigen::SparseMatrix<double> A(nn, nn);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
    if (solver.info() != Eigen::Success) break;
    const Eigen::VectorXd disp = solver.solve(w.cwiseProduct(r));
    for (std::size_t i = 0; i < n; ++i)
      v[i] += static_cast<float>(disp[static_cast<int>(i)]) * normals[i];
  }
  return rms;
}

core::Expected<EnrollResult> enrollFromFrames(const LinearHead& prior,
                                              std::span<EnrollFrame> frames,
                                              const DepthCameras& cameras,
                                              const std::string& subjectId,
                                              const EnrollOptions& o) {
  EnrollResult out;
  EnrollReport& rep = out.report;
  rep.framesGiven = frames.size();
  if (frames.size() < o.minFrames) {
    return core::makeError("too short: " + std::to_string(frames.size()) +
                           " synchronous frames (need " + std::to_string(o.minFrames) + ")");
  }
  removeBias(frames, cameras, o.estimateBias, rep);
  auto g = registerFaceFrames(frames, o, rep);
  if (!g.ok()) return g.error();
  if (std::min(rep.yawLeftDeg, rep.yawRightDeg) < o.minTurnDeg) {
    char m[200];
    std::snprintf(m, sizeof m,
                  "the scan does not cover the face: the head turned %.0f deg one way and %.0f "
                  "the other (need %.0f each way; ask the patient to turn slowly left and right)",
                  rep.yawLeftDeg, rep.yawRightDeg, o.minTurnDeg);
    return core::makeError(m);
  }
  FaceScan scan = g->scan;
  scan.landmarks = headLandmarks(frames, *g);
  auto fit = fitHeadToFace(prior, scan, subjectId, o.fit);
  if (!fit.ok()) return fit.error();
  rep.fitRmsMm = fit->report.faceRmsMm;
  rep.scale = fit->report.fit.scale;
  // The template and landmarks in the model's S_head.
  const core::Se3& T = fit->report.head_T_scan;
  for (auto& p : scan.vertices) p = (T * p.cast<double>()).cast<float>();
  for (auto& p : scan.landmarks) p = T * p;
  const Surface data(scan.vertices, scan.triangles, 4.0);
  phm::HeadModel& m = out.model;
  m = std::move(fit->model);
  subdivide(m.vertices, m.triangles);
  RefineSchedule sched;
  sched.iterations = o.refineIterations;
  sched.startStiffness = o.stiffness;
  sched.endStiffness = o.endStiffness;
  sched.startDistanceMm = o.refineStartDistanceMm;
  sched.endDistanceMm = o.refineEndDistanceMm;
  sched.anchor = o.anchor;
  sched.sidewaysMm = o.refineSidewaysMm;
  sched.sidewaysRatio = o.refineSidewaysRatio;
  refineAlongNormals(m.vertices, m.triangles, data, sched);
  if (auto s = annotateHead(m, scan.landmarks, data); !s.ok()) return s.error();
  // The report's residuals on the final surface.
  const Surface final(m.vertices, m.triangles);
  double ss = 0;
  std::size_t near = 0;
  for (const auto& v : scan.vertices) {
    Vec3 q, nn;
    if (!final.closest(v.cast<double>(), 5.0, q, nn)) continue;
    ss += (q - v.cast<double>()).squaredNorm();
    ++near;
  }
  rep.faceRmsMm = near ? std::sqrt(ss / static_cast<double>(near)) : 0.0;
  std::vector<double> lmd;
  for (const auto& p : scan.landmarks) {
    Vec3 q, nn;
    lmd.push_back(final.closest(p, 30.0, q, nn) ? (q - p).norm() : 30.0);
  }
  rep.landmarkMedianMm = median(lmd);
  rep.landmarkMaxMm = *std::max_element(lmd.begin(), lmd.end());
  rep.coverage = faceCoverage(m, data);
  if (rep.coverage < o.minCoverage) {
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "the scan covers %.0f %% of the face (need %.0f %%): keep the face in view of "
                  "both cameras, forehead free, and turn slowly",
                  100 * rep.coverage, 100 * o.minCoverage);
    return core::makeError(msg);
  }
  // PROV: the fit's, with the enrollment's figures.
  char extra[400];
  std::snprintf(extra, sizeof extra,
                ",\"enroll\":{\"frames_used\":%zu,\"frames_given\":%zu,\"skin_bias_mm\":%.3f,"
                "\"template_rms_mm\":%.4f,\"refined_face_rms_mm\":%.4f,\"coverage\":%.4f,"
                "\"refinement\":\"normal displacement, %d iterations, membrane %.2f to %.2f, "
                "correspondences within %.1f to %.1f mm, anchor %.3f\"}}",
                rep.framesUsed, rep.framesGiven, rep.skinBiasMm, rep.templateRmsMm, rep.faceRmsMm,
                rep.coverage, o.refineIterations, o.stiffness, o.endStiffness,
                o.refineStartDistanceMm, o.refineEndDistanceMm, o.anchor);
  if (!m.provenance.empty() && m.provenance.back() == '}') m.provenance.pop_back();
  m.provenance += extra;
  out.scan = std::move(scan);
  return out;
}

}  // namespace nasion::enroll
