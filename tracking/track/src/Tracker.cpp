#include "nasion/tracking/track/Tracker.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "GenericFace.hpp"

namespace nasion::track {

namespace {
constexpr double kPi = 3.14159265358979323846;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) noexcept {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}
// Writes the time of its scope to `out` (ms).
struct ScopeTimer {
  double& out;
  Clock::time_point t0 = Clock::now();
  ~ScopeTimer() { out = msSince(t0); }
};

bool usesPhm(Method m) noexcept {
  return m == Method::Fused || m == Method::StereoPhm || m == Method::MonoPhm ||
         m == Method::DepthPhm;
}
bool usesSubordinateColor(Method m) noexcept {
  return m == Method::Fused || m == Method::Stereo || m == Method::StereoPhm ||
         m == Method::DepthPhm;
}

// Head frame (RAS) facing a camera (x right, y down, z forward) from 700 mm: the fixed initial
// guess of the monocular methods when there is no prediction.
Se3 facingCamera(const View& v) noexcept {
  core::Mat3 R;
  R << -1, 0, 0, 0, 0, -1, 0, -1, 0;
  return v.cam_T_ref.inverse() * Se3(R, Vec3(0, 0, 700));
}
}  // namespace

const char* toString(Method m) noexcept {
  switch (m) {
    case Method::Fused:
      return "fused";
    case Method::Stereo:
      return "stereo";
    case Method::StereoPhm:
      return "stereo-phm";
    case Method::Mono:
      return "mono";
    case Method::MonoPhm:
      return "mono-phm";
    case Method::DepthPhm:
      return "depth-phm";
    case Method::Marle:
      return "marle";
  }
  return "?";
}

core::Expected<Method> parseMethod(std::string_view text) {
  for (Method m : kAllMethods) {
    if (text == toString(m)) return m;
  }
  return core::makeError(
      "--method: expected fused, stereo, stereo-phm, mono, mono-phm, depth-phm or marle, got '" +
      std::string(text) + "'");
}

double positionSigmaMm(const core::Mat6& cov, const Se3& ref_T_head) noexcept {
  // The head origin p = Exp(d) t ~ t + rho + phi x t: J = [I, -hat(t)].
  Eigen::Matrix<double, 3, 6> J;
  J << core::Mat3::Identity(), -core::hat(ref_T_head.translation());
  const core::Mat3 P = J * cov * J.transpose();
  const Eigen::SelfAdjointEigenSolver<core::Mat3> es(P);
  return std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
}

const char* toString(Outcome o) noexcept {
  switch (o) {
    case Outcome::Tracked:
      return "TRACKED";
    case Outcome::Acquired:
      return "ACQUIRED";
    case Outcome::NoFace:
      return "NO_FACE";
    case Outcome::Rejected:
      return "REJECTED";
  }
  return "?";
}

Tracker::Tracker(const TrackerConfig& config, const RigViews& rig, const phm::HeadModel& phm,
                 landmarks::Detector& detector)
    : m_config(config), m_rig(rig), m_detector(detector), m_filter(config.filter) {
  for (std::size_t i = 0; i < 68; ++i) m_phmLandmarks[i] = phm.landmarks[i];
  m_model = usesPhm(config.method) ? m_phmLandmarks : detail::kGenericFace;
  const auto sub = landmarks::subsetIndices(config.subset);
  m_subset.assign(sub.begin(), sub.end());
  // The PHM's face, evenly subsampled to the configured maximum.
  std::size_t face = 0;
  for (std::uint8_t f : phm.faceMask) face += f;
  const std::size_t stride = std::max<std::size_t>(
      1, (face + config.maxDepthPoints - 1) / std::max<std::size_t>(1, config.maxDepthPoints));
  std::size_t k = 0;
  for (std::size_t i = 0; i < phm.vertices.size() && i < phm.faceMask.size(); ++i) {
    if (!phm.faceMask[i]) continue;
    if (k++ % stride != 0) continue;
    m_facePoints.push_back(phm.vertices[i].cast<double>());
    m_faceNormals.push_back(phm.normals[i].cast<double>());
  }
  for (int c = 0; c < 2; ++c) {
    const core::Intrinsics& K = rig.depth[c].K;
    m_rays[c].assign(static_cast<std::size_t>(K.width) * K.height, Eigen::Vector3f::Zero());
    for (int y = 0; y < K.height; ++y) {
      for (int x = 0; x < K.width; ++x) {
        Vec2 xy;
        if (core::unprojectNormalized(K, Vec2(x, y), xy))
          m_rays[c][static_cast<std::size_t>(y) * K.width + x] =
              Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), 1.0f);
      }
    }
  }
  m_obs.reserve(std::size_t{2} * 68);
  m_tri.reserve(68);
  m_triModel.reserve(68);
  m_triWeight.reserve(68);
}

void Tracker::reset() noexcept {
  m_hasLast = m_hasPrev = false;
  m_velocity.setZero();
}

bool Tracker::predict(std::int64_t tUs, Se3& out) const noexcept {
  if (!m_hasLast || m_config.method == Method::Marle) return false;
  const double dt = static_cast<double>(tUs - m_lastUs) * 1e-6;
  if (dt < 0 || dt > m_config.maxCoastS) return false;
  if (!m_hasPrev || m_lastUs == m_prevUs) {
    out = m_last;
    return true;
  }
  // Constant velocity in the tangent space (left): T(t) = Exp(v dt) T_last, with the smoothed
  // velocity, extrapolated at most kMaxExtrapolationS (beyond that the head is held where it was
  // last seen: extrapolating a velocity through a long gap drives the prediction off the face).
  out = Se3::exp(m_velocity * std::min(dt, kMaxExtrapolationS)) * m_last;
  return true;
}

void Tracker::remember(std::int64_t tUs, const Se3& T) noexcept {
  if (m_hasLast && tUs > m_lastUs) {
    const core::Vec6 v =
        (T * m_last.inverse()).log() / (static_cast<double>(tUs - m_lastUs) * 1e-6);
    // Smoothed over about three frames: single-frame pose noise must not become a velocity.
    m_velocity = m_hasPrev ? core::Vec6(0.6 * m_velocity + 0.4 * v) : v;
  }
  if (m_hasLast) {
    m_prev = m_last;
    m_prevUs = m_lastUs;
    m_hasPrev = true;
  }
  m_last = T;
  m_lastUs = tUs;
  m_hasLast = true;
}

namespace {
// Bounding box of the projected inner-face landmarks (17..67) and the eye-line roll.
bool projectedFace(const View& v, const Se3& T, const std::array<Vec3, 68>& lm, double& cx,
                   double& cy, double& size, double& rollDeg) noexcept {
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  Vec2 e36 = Vec2::Zero(), e45 = Vec2::Zero();
  for (std::size_t i = 17; i < 68; ++i) {
    Vec2 uv;
    if (!core::project(v.K, v.cam_T_ref * (T * lm[i]), uv)) return false;
    x0 = std::min(x0, uv.x());
    y0 = std::min(y0, uv.y());
    x1 = std::max(x1, uv.x());
    y1 = std::max(y1, uv.y());
    if (i == 36) e36 = uv;
    if (i == 45) e45 = uv;
  }
  cx = 0.5 * (x0 + x1);
  cy = 0.5 * (y0 + y1);
  size = std::max(x1 - x0, y1 - y0);
  rollDeg = std::atan2(e45.y() - e36.y(), e45.x() - e36.x()) * 180.0 / kPi;
  return size > 8;
}
}  // namespace

bool Tracker::seedAt(std::int64_t tUs, Se3& out) const noexcept {
  if (!m_hasSeed || m_config.method != Method::Fused) return false;
  const double dt = static_cast<double>(tUs - m_seedUs) * 1e-6;
  if (dt <= 0 || dt > m_config.maxCoastS) return false;
  out = m_seed;
  return true;
}

void Tracker::planRois(std::int64_t tUs, Roi out[2]) const noexcept {
  Se3 T;
  const bool predicted = predict(tUs, T) || seedAt(tUs, T);
  for (int c = 0; c < 2; ++c) {
    const core::Intrinsics& K = m_rig.color[c].K;
    Roi& r = out[c];
    r = {0, 0, K.width, K.height, 2, true};
    if (c == 1 && !usesSubordinateColor(m_config.method)) r.wanted = false;
    if (m_config.method == Method::Marle) continue;
    double cx = 0, cy = 0, size = 0, roll = 0;
    if (!predicted || !projectedFace(m_rig.color[c], T, m_phmLandmarks, cx, cy, size, roll))
      continue;
    if (m_config.method == Method::DepthPhm) r.wanted = false;  // landmarks only to acquire
    // The region the shape predictor samples: the detector-style box and a margin.
    const double half = 0.5 * size * std::max(1.0, m_boxScale) * 1.9;
    r.x = std::clamp(static_cast<int>(cx - half), 0, K.width - 1);
    r.y = std::clamp(static_cast<int>(cy - half), 0, K.height - 1);
    r.width = std::clamp(static_cast<int>(2 * half), 16, K.width - r.x);
    r.height = std::clamp(static_cast<int>(2 * half), 16, K.height - r.y);
    r.scale = 1;
  }
}

bool Tracker::fitLandmarks(int cam, const CameraInput& in, const Se3* predicted, std::int64_t,
                           std::array<landmarks::Point, 68>& out) noexcept {
  if (!in.color || in.gray.data == nullptr) return false;
  const double s = in.scale;
  double cx = 0, cy = 0, size = 0, roll = 0;
  if (predicted != nullptr &&
      projectedFace(m_rig.color[cam], *predicted, m_phmLandmarks, cx, cy, size, roll)) {
    const double bs = size * m_boxScale;
    const landmarks::Box box{static_cast<float>((cx + m_boxDx * size - 0.5 * bs - in.offsetX) / s),
                             static_cast<float>((cy + m_boxDy * size - 0.5 * bs - in.offsetY) / s),
                             static_cast<float>(bs / s), static_cast<float>(bs / s)};
    const landmarks::Face f = m_detector.fit(in.gray, box, static_cast<float>(roll));
    for (std::size_t i = 0; i < 68; ++i)
      out[i] = {static_cast<float>(f.points[i].x * s + in.offsetX),
                static_cast<float>(f.points[i].y * s + in.offsetY)};
    return true;
  }
  // Acquire: face detection (allocates; only here).
  const auto faces = m_detector.detect(in.gray, 0, 0.3, 40.0f);
  if (faces.empty()) return false;
  const landmarks::Face& f = faces[0];
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  for (std::size_t i = 0; i < 68; ++i) {
    out[i] = {static_cast<float>(f.points[i].x * s + in.offsetX),
              static_cast<float>(f.points[i].y * s + in.offsetY)};
    if (i < 17) continue;
    x0 = std::min(x0, static_cast<double>(out[i].x));
    y0 = std::min(y0, static_cast<double>(out[i].y));
    x1 = std::max(x1, static_cast<double>(out[i].x));
    y1 = std::max(y1, static_cast<double>(out[i].y));
  }
  // How the HOG detector's box relates to the landmarks: reused to place boxes while tracking
  // (the shape predictor was trained on HOG boxes; a BlazeFace acquisition keeps the defaults).
  const double lmSize = std::max(x1 - x0, y1 - y0);
  if (lmSize > 8 && std::abs(f.rollDeg) < 1e-3f && !f.fromBlazeFace) {
    const double bw = f.box.width * s;
    m_boxScale = bw / lmSize;
    m_boxDx = (f.box.x * s + in.offsetX + 0.5 * bw - 0.5 * (x0 + x1)) / lmSize;
    m_boxDy = (f.box.y * s + in.offsetY + 0.5 * f.box.height * s - 0.5 * (y0 + y1)) / lmSize;
  }
  return true;
}

bool Tracker::initialPose(const Se3* predicted, Se3& T) noexcept {
  const ScopeTimer timer{m_initMs};
  if (predicted != nullptr) {
    T = *predicted;
    return true;
  }
  if (m_have[0] && m_have[1]) {
    m_tri.clear();
    m_triModel.clear();
    m_triWeight.clear();
    for (std::uint8_t i : m_subset) {
      Vec3 X;
      core::Mat3 C;
      const auto& a = m_points[0][i];
      const auto& b = m_points[1][i];
      if (!triangulate(m_rig.color[0], Vec2(a.x, a.y), m_rig.color[1], Vec2(b.x, b.y),
                       m_config.landmarkSigmaPx, X, &C))
        continue;
      m_tri.push_back(X);
      m_triModel.push_back(m_model[i]);
      m_triWeight.push_back(1.0 / std::max(1e-6, C.trace() / 3.0));
    }
    if (alignRigid(m_triModel, m_tri, m_triWeight, 8.0, T) >= 0) return true;
  }
  const int cam = m_have[0] ? 0 : (m_have[1] ? 1 : -1);
  if (cam < 0) return false;
  T = facingCamera(m_rig.color[cam]);
  Vec3 model[68];
  Vec2 px[68];
  std::size_t n = 0;
  for (std::uint8_t i : m_subset) {
    model[n] = m_model[i];
    px[n++] = Vec2(m_points[cam][i].x, m_points[cam][i].y);
  }
  return solvePnp(m_rig.color[cam], {model, n}, {px, n}, m_config.landmarkHuberPx, T) >= 0;
}

bool Tracker::solve(Se3& T, bool useLandmarks, bool useDepth, const CameraInput in[2], Quality& q,
                    core::Mat6& cov, int iterations, bool estimateBias) noexcept {
  using Mat7 = Eigen::Matrix<double, 7, 7>;
  using Vec7 = Eigen::Matrix<double, 7, 1>;
  const double wl = 1.0 / (m_config.landmarkSigmaPx * m_config.landmarkSigmaPx);
  const double wd = 1.0 / (m_config.depthSigmaMm * m_config.depthSigmaMm);
  // The depth bias b (mm along each depth ray: time of flight reads long on skin) is a 7th
  // parameter when landmarks observe the translation; its prior is the running estimate.
  const bool bias = estimateBias && useLandmarks && useDepth && !m_obs.empty();
  double b = m_depthBiasMm;
  Mat7 H = Mat7::Zero();
  double chi2 = 0;
  int nres = 0;
  for (int it = 0; it < iterations; ++it) {
    H.setZero();
    Vec7 g = Vec7::Zero();
    chi2 = 0;
    nres = 0;
    double lmSe = 0, dSe = 0;
    int lmN = 0, dN = 0, assoc = 0;
    if (useLandmarks) {
      for (const Observation& o : m_obs) {
        const View& v = m_rig.color[o.camera];
        const Vec3 pr = T * m_model[o.index];
        Vec2 uv;
        core::Mat23 J;
        if (!core::project(v.K, v.cam_T_ref * pr, uv, &J)) continue;
        Eigen::Matrix<double, 3, 6> dp;
        dp << core::Mat3::Identity(), -core::hat(pr);
        const Eigen::Matrix<double, 2, 6> Ji = J * v.cam_T_ref.rotationMatrix() * dp;
        const Vec2 r = uv - o.uv;
        const double e = r.norm();
        const double hw = e <= m_config.landmarkHuberPx ? 1.0 : m_config.landmarkHuberPx / e;
        H.topLeftCorner<6, 6>() += (wl * hw) * Ji.transpose() * Ji;
        g.head<6>() += (wl * hw) * Ji.transpose() * r;
        chi2 += wl * hw * e * e;
        nres += 2;
        lmSe += e * e;
        ++lmN;
      }
    }
    if (useDepth) {
      // The association gate tightens: wide to converge, tight at the end so points the depth
      // camera cannot see (nostrils, eye sockets, behind the nose) do not pull the pose.
      const double gate = it < 2
                              ? m_config.depthGateMm
                              : (it < 4 ? 0.5 * m_config.depthGateMm : 0.25 * m_config.depthGateMm);
      const core::Mat3 RT = T.rotationMatrix();
      for (int c = 0; c < 2; ++c) {
        if (in[c].depth == nullptr) continue;
        const View& v = m_rig.depth[c];
        const core::Mat3 Rd = v.cam_T_ref.rotationMatrix();
        const Vec3 td = v.cam_T_ref.translation();
        const int w = v.K.width, h = v.K.height;
        for (std::size_t j = 0; j < m_facePoints.size(); ++j) {
          const Vec3 pr = T * m_facePoints[j];
          const Vec3 nr = RT * m_faceNormals[j];
          const Vec3 qd = Rd * pr + td;
          if ((Rd * nr).dot(qd) >= 0) continue;  // faces away from this camera
          Vec2 uv;
          if (!core::project(v.K, qd, uv)) continue;
          const int x = static_cast<int>(std::lround(uv.x())),
                    y = static_cast<int>(std::lround(uv.y()));
          if (x < 0 || y < 0 || x >= w || y >= h) continue;
          const std::size_t px = static_cast<std::size_t>(y) * w + x;
          const std::uint16_t z = in[c].depth[px];
          const Eigen::Vector3f& ray = m_rays[c][px];
          if (z == 0 || ray.z() == 0) continue;
          ++assoc;
          const Vec3 sd = ray.cast<double>() * static_cast<double>(z);
          const Vec3 u = Rd.transpose() * ray.cast<double>().normalized();  // along the ray, S_ref
          const Vec3 sr = Rd.transpose() * (sd - td) - b * u;  // the measurement, bias removed
          const Vec3 d = pr - sr;
          if (d.norm() > gate) continue;
          const double e = nr.dot(d);
          Vec7 Ji;
          Ji << nr, core::hat(pr) * nr, nr.dot(u);  // d e / d(rho, phi, b); hat(p)^T n = -p x n
          const double hw =
              std::abs(e) <= m_config.depthHuberMm ? 1.0 : m_config.depthHuberMm / std::abs(e);
          H += (wd * hw) * Ji * Ji.transpose();
          g += (wd * hw) * Ji * e;
          chi2 += wd * hw * e * e;
          ++nres;
          dSe += e * e;
          ++dN;
        }
      }
    }
    q.reprojRmsPx = lmN > 0 ? std::sqrt(lmSe / lmN) : -1;
    q.icpRmsMm = dN > 0 ? std::sqrt(dSe / dN) : -1;
    q.inlierRatio = assoc > 0 ? static_cast<double>(dN) / assoc : 0;
    q.landmarks = lmN;
    q.depthPoints = dN;
    if (nres < 6) return false;
    core::Vec6 delta;
    if (bias) {
      // Prior on b: the running estimate, sigma kBiasPriorMm.
      const double wp = 1.0 / (kBiasPriorMm * kBiasPriorMm);
      H(6, 6) += wp;
      g(6) += wp * (b - m_depthBiasMm);
      const Eigen::LDLT<Mat7> ldlt(H);
      if (ldlt.info() != Eigen::Success) return false;
      const Vec7 d7 = -ldlt.solve(g);
      if (!d7.allFinite()) return false;
      delta = d7.head<6>();
      b += d7(6);
    } else {
      const Eigen::LDLT<core::Mat6> ldlt(H.topLeftCorner<6, 6>());
      if (ldlt.info() != Eigen::Success) return false;
      delta = -ldlt.solve(g.head<6>());
      if (!delta.allFinite()) return false;
    }
    T = Se3::exp(delta) * T;
    if (delta.head<3>().norm() < 1e-3 && delta.tail<3>().norm() < 1e-6) break;
  }
  // Covariance from the Hessian (the pose block, the bias marginalised), scaled by the residuals'
  // chi^2 per degree of freedom when it exceeds 1 (correlated landmark errors make the raw
  // Hessian optimistic).
  const double scale = std::max(1.0, chi2 / std::max(1, nres - 6));
  if (bias) {
    cov = H.inverse().topLeftCorner<6, 6>() * scale;
    m_frameBiasMm = b;
  } else {
    cov = H.topLeftCorner<6, 6>().inverse() * scale;
  }
  return cov.allFinite();
}

TrackResult Tracker::track(std::int64_t tUs, const CameraInput in[2]) noexcept {
  TrackResult res;
  if (!in[0].color) res.degraded |= kMasterColorMissing;
  if (!in[1].color) res.degraded |= kSubordinateColorMissing;
  if (in[0].depth == nullptr) res.degraded |= kMasterDepthMissing;
  if (in[1].depth == nullptr) res.degraded |= kSubordinateDepthMissing;
  Se3 predicted;
  const bool hasPrediction = predict(tUs, predicted);
  const Method method = m_config.method;
  const bool trackingDepthOnly = method == Method::DepthPhm && hasPrediction;

  Se3 seed;
  const bool hasSeed = !hasPrediction && seedAt(tUs, seed);
  m_hasSeed = false;
  const Se3* around = hasPrediction ? &predicted : (hasSeed ? &seed : nullptr);
  const auto t0 = Clock::now();
  for (int c = 0; c < 2; ++c) {
    m_have[c] = false;
    if (c == 1 && !usesSubordinateColor(method)) continue;
    if (trackingDepthOnly) continue;
    // Landmarks fitted around a seed need the full-resolution regions planRois() asked for.
    if (hasSeed && in[c].scale != 1) continue;
    m_have[c] = fitLandmarks(c, in[c], around, tUs, m_points[c]);
  }
  (hasPrediction ? res.times.landmarksMs : res.times.detectMs) = msSince(t0);
  m_obs.clear();
  for (int c = 0; c < 2; ++c) {
    if (!m_have[c]) continue;
    if ((method == Method::Mono || method == Method::MonoPhm || method == Method::Marle) && c != 0)
      continue;
    for (std::uint8_t i : m_subset)
      m_obs.push_back({c, i, Vec2(m_points[c][i].x, m_points[c][i].y)});
  }

  Se3 T;
  bool ok = false;
  const bool anyDepth = in[0].depth != nullptr || in[1].depth != nullptr;
  const auto t1 = Clock::now();
  switch (method) {
    case Method::Fused: {
      if (!initialPose(hasPrediction ? &predicted : nullptr, T)) break;
      const Se3 start = T;
      ok = solve(T, !m_obs.empty(), anyDepth, in, res.quality, res.covariance, m_config.iterations,
                 true);
      // Landmarks that fail their gate would reject the frame although the depth cameras still
      // see the face: while tracking, fall back to the depth term alone (the running depth bias
      // applied), flagged. Without a prediction the start pose came from those landmarks: no.
      const bool landmarksBad = !ok || (res.quality.reprojRmsPx >= 0 &&
                                        res.quality.reprojRmsPx > m_config.maxReprojRmsPx);
      if (landmarksBad && hasPrediction && anyDepth) {
        Se3 Td = start;
        Quality qd;
        core::Mat6 cd;
        if (solve(Td, false, true, in, qd, cd, m_config.iterations) &&
            qd.icpRmsMm <= m_config.fallbackMaxIcpRmsMm &&
            qd.inlierRatio >= m_config.fallbackMinInlierRatio &&
            positionSigmaMm(cd, Td) <= m_config.fallbackMaxSigmaMm) {
          T = Td;
          res.quality = qd;
          res.covariance = cd;
          res.degraded |= kLandmarksUnusable;
          ok = true;
        }
      }
      break;
    }
    case Method::Stereo:
    case Method::StereoPhm:
      if (!m_have[0] || !m_have[1] || !initialPose(nullptr, T)) break;
      {
        // The alignment's quality and covariance: one pass over the landmark reprojections at its
        // pose (the pass's own update is not kept).
        Se3 Tq = T;
        ok = solve(Tq, true, false, in, res.quality, res.covariance, 1);
      }
      break;
    case Method::Mono:
    case Method::MonoPhm:
    case Method::Marle: {
      if (!m_have[0]) break;
      T = (hasPrediction && method != Method::Marle) ? predicted : facingCamera(m_rig.color[0]);
      Vec3 model[68];
      Vec2 px[68];
      std::size_t n = 0;
      for (const Observation& o : m_obs) {
        model[n] = m_model[o.index];
        px[n++] = o.uv;
      }
      const double rms = solvePnp(m_rig.color[0], {model, n}, {px, n}, m_config.landmarkHuberPx, T);
      if (rms < 0) break;
      Se3 Tq = T;  // quality and covariance at the PnP pose, as for stereo
      ok = solve(Tq, true, false, in, res.quality, res.covariance, 1);
      break;
    }
    case Method::DepthPhm:
      if (!anyDepth || !initialPose(hasPrediction ? &predicted : nullptr, T)) break;
      ok = solve(T, false, true, in, res.quality, res.covariance, m_config.iterations);
      break;
  }
  res.times.solveMs = msSince(t1) - m_initMs;
  res.times.initMs = m_initMs;
  m_initMs = 0;
  if (!ok) {
    res.outcome =
        (m_have[0] || m_have[1] || trackingDepthOnly) ? Outcome::Rejected : Outcome::NoFace;
    res.reason = res.outcome == Outcome::NoFace ? "no face" : "no solution";
    if (!hasPrediction) reset();
    return res;
  }
  res.ref_T_head = T;
  res.outcome = hasPrediction ? Outcome::Tracked : Outcome::Acquired;
  // Gates.
  const Quality& q = res.quality;
  const double sigma = positionSigmaMm(res.covariance, T);
  // The study's methods only get the sanity gate on the landmarks (they put out a pose whenever
  // they find the face, as in the study); the box's methods get every gate.
  const bool ours = method == Method::Fused || method == Method::DepthPhm;
  if (q.reprojRmsPx >= 0 && q.reprojRmsPx > m_config.maxReprojRmsPx)
    res.reason = "landmark reprojection";
  else if (q.icpRmsMm >= 0 && q.icpRmsMm > m_config.maxIcpRmsMm)
    res.reason = "depth residual";
  else if (q.icpRmsMm >= 0 && q.inlierRatio < m_config.minInlierRatio)
    res.reason = "depth inliers";
  else if (ours && !(sigma <= m_config.maxSigmaMm))
    res.reason = "uncertainty";
  else if (ours && hasPrediction) {
    const core::Vec6 jump = (T * predicted.inverse()).log();
    if (jump.head<3>().norm() > m_config.maxJumpMm ||
        jump.tail<3>().norm() * 180 / kPi > m_config.maxJumpDeg)
      res.reason = "jump from the prediction";
  }
  res.valid = res.reason[0] == '\0';
  res.depthBiasMm = m_depthBiasMm;
  if (!res.valid && method == Method::Fused && !hasPrediction && q.icpRmsMm >= 0 &&
      q.reprojRmsPx > m_config.maxReprojRmsPx && q.icpRmsMm <= m_config.maxIcpRmsMm &&
      q.inlierRatio >= m_config.minInlierRatio && sigma <= m_config.maxSigmaMm) {
    m_seed = T;
    m_seedUs = tUs;
    m_hasSeed = true;
  }
  if (res.valid) {
    remember(tUs, T);  // the tracker predicts from its own poses, the filter only smooths output
    if (m_config.filter.enabled) {
      if (!hasPrediction) m_filter.reset();
      res.ref_T_head = m_filter.update(tUs, T, res.covariance, &res.covariance);
    }
    // The running depth bias: a slow average of the frames' estimates (it is a property of the
    // sensor on this subject's skin, not of the frame).
    if (method == Method::Fused && res.quality.landmarks > 0 && res.quality.depthPoints > 0)
      m_depthBiasMm += 0.05 * (m_frameBiasMm - m_depthBiasMm);
  } else {
    res.outcome = Outcome::Rejected;
    if (!hasPrediction) reset();
  }
  return res;
}

}  // namespace nasion::track
