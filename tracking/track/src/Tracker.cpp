#include "nasion/tracking/track/Tracker.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "Gates.hpp"
#include "GenericFace.hpp"
#include "nasion/tracking/depth/DepthAgreement.hpp"
#include "nasion/tracking/stereo/Pnp.hpp"
#include "nasion/tracking/stereo/Triangulation.hpp"

namespace nasion::track {

namespace {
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

fusion::FusionConfig fusionConfig(const TrackerConfig& c) noexcept {
  fusion::FusionConfig f;
  f.landmarkSigmaPx = c.landmarkSigmaPx;
  f.landmarkHuberPx = c.landmarkHuberPx;
  f.depth.maxPoints = c.maxDepthPoints;
  f.depth.sigmaMm = c.depthSigmaMm;
  f.depth.huberMm = c.depthHuberMm;
  f.depth.gateMm = c.depthGateMm;
  f.criteria.maxIterations = c.iterations;
  return f;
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
    : m_config(config),
      m_rig(rig),
      m_detector(detector),
      m_phmLandmarks(phm.landmarks),
      m_model(usesPhm(config.method) ? m_phmLandmarks : detail::kGenericFace),
      m_solver(fusionConfig(config), rig.color, rig.depth, m_model, phm),
      m_filter(config.filter),
      m_faces(m_phmLandmarks),
      m_rigMonitor(config.rigCheck) {
  const auto sub = landmarks::subsetIndices(config.subset);
  m_subset.assign(sub.begin(), sub.end());
  m_obs.reserve(std::size_t{2} * 68);
  m_inliers.reserve(std::size_t{2} * 68);
}

void Tracker::reset() noexcept {
  m_motion.reset();
  m_haveSeen = false;
}

bool Tracker::reacquireFromDepth(std::int64_t tUs, const CameraInput in[2]) noexcept {
  if (m_config.method != Method::Fused || m_config.reacquireFromDepthS <= 0 || !m_haveSeen)
    return false;
  const double age = static_cast<double>(tUs - m_seenUs) * 1e-6;
  if (age <= 0 || age > m_config.reacquireFromDepthS) return false;
  Se3 T;
  if (predict(tUs, T) || seedAt(tUs, T)) return false;  // it has a pose to look around already
  depth::DepthImages depth;
  for (int c = 0; c < 2; ++c) depth.image[c] = in[c].depth;
  if (!depth.any()) return false;
  const fusion::SolveResult d =
      m_solver.solveDepthOnly(m_seen, depth, m_depthBiasMm, m_config.iterations);
  if (!passesFallbackGates(m_config, d)) return false;
  m_seen = d.ref_T_head;  // the head may move while it is hidden: follow it
  m_seenUs = tUs;
  m_motion.setSeed(tUs, d.ref_T_head);
  return true;
}

bool Tracker::predict(std::int64_t tUs, Se3& out) const noexcept {
  if (m_config.method == Method::Marle) return false;
  return m_motion.predict(tUs, m_config.maxCoastS, out);
}

bool Tracker::seedAt(std::int64_t tUs, Se3& out) const noexcept {
  if (m_config.method != Method::Fused) return false;
  return m_motion.seedAt(tUs, m_config.maxCoastS, out);
}

void Tracker::planRois(std::int64_t tUs, Roi out[2]) const noexcept {
  Se3 T;
  const bool predicted = predict(tUs, T) || seedAt(tUs, T);
  for (int c = 0; c < 2; ++c) {
    const core::Intrinsics& K = m_rig.color[c].K;
    Roi& r = out[c];
    r = {0, 0, K.width, K.height, 2, true};
    if (c == 1 && !usesSubordinateColor(m_config.method)) r.wanted = false;
    if (m_config.method == Method::Marle || !predicted) continue;
    if (!m_faces.regionAround(m_rig.color[c], T, r)) continue;
    if (m_config.method == Method::DepthPhm) r.wanted = false;  // landmarks only to acquire
  }
}

bool Tracker::icp(const CameraInput in[2], Se3& T, int iterations, Quality& q) noexcept {
  depth::DepthImages depth;
  for (int c = 0; c < 2; ++c) depth.image[c] = in[c].depth;
  const fusion::SolveResult r = m_solver.solveDepthOnly(T, depth, m_depthBiasMm, iterations);
  T = r.ref_T_head;
  q = r.quality;
  return r.ok();
}

Tracker::Frame Tracker::beginFrame(std::int64_t tUs, const CameraInput in[2],
                                   TrackResult& res) noexcept {
  if (!in[0].color) res.degraded |= kMasterColorMissing;
  if (!in[1].color) res.degraded |= kSubordinateColorMissing;
  if (in[0].depth == nullptr) res.degraded |= kMasterDepthMissing;
  if (in[1].depth == nullptr) res.degraded |= kSubordinateDepthMissing;
  Frame f;
  f.tUs = tUs;
  f.hasPrediction = predict(tUs, f.predicted);
  f.trackingDepthOnly = m_config.method == Method::DepthPhm && f.hasPrediction;
  f.hasSeed = !f.hasPrediction && seedAt(tUs, f.seed);
  m_motion.clearSeed();  // used once
  for (int c = 0; c < 2; ++c) f.depth.image[c] = in[c].depth;
  return f;
}

bool Tracker::usesColor(const Frame& f, int camera) const noexcept {
  return !(camera == 1 && !usesSubordinateColor(m_config.method)) && !f.trackingDepthOnly;
}

void Tracker::fitLandmarks(const Frame& f, const CameraInput in[2], TrackResult& res) noexcept {
  const auto t0 = Clock::now();
  for (int c = 0; c < 2; ++c) {
    m_have[c] = false;
    if (!usesColor(f, c)) continue;
    // Landmarks fitted around a seed need the full-resolution regions planRois() asked for.
    if (f.hasSeed && in[c].scale != 1) continue;
    m_have[c] = m_faces.fit(m_detector, m_rig.color[c], in[c], f.around(), m_points[c]);
  }
  (f.hasPrediction ? res.times.landmarksMs : res.times.detectMs) = msSince(t0);
}

TrackResult Tracker::track(std::int64_t tUs, const CameraInput in[2]) noexcept {
  TrackResult res;
  const Frame f = beginFrame(tUs, in, res);
  fitLandmarks(f, in, res);
  return finishFrame(f, res);
}

TrackResult Tracker::track(std::int64_t tUs, const CameraInput in[2],
                           const FittedLandmarks& fitted) noexcept {
  TrackResult res;
  const Frame f = beginFrame(tUs, in, res);
  for (int c = 0; c < 2; ++c) {
    m_have[c] = usesColor(f, c) && fitted.have[c];
    if (m_have[c]) m_points[c] = fitted.points[c];
  }
  return finishFrame(f, res);
}

void Tracker::collectObservations() noexcept {
  m_obs.clear();
  const Method m = m_config.method;
  const bool masterOnly = m == Method::Mono || m == Method::MonoPhm || m == Method::Marle;
  for (int c = 0; c < 2; ++c) {
    if (!m_have[c] || (masterOnly && c != 0)) continue;
    for (std::uint8_t i : m_subset)
      m_obs.push_back({c, i, Vec2(m_points[c][i].x, m_points[c][i].y)});
  }
}

TrackResult Tracker::finishFrame(const Frame& f, TrackResult& res) noexcept {
  collectObservations();
  const auto t1 = Clock::now();
  bool ok = false;
  switch (m_config.method) {
    case Method::Fused:
      ok = solveFused(f, res);
      break;
    case Method::Stereo:
    case Method::StereoPhm:
      ok = solveStereo(res);
      break;
    case Method::Mono:
    case Method::MonoPhm:
    case Method::Marle:
      ok = solveMono(f, res);
      break;
    case Method::DepthPhm:
      ok = solveDepth(f, res);
      break;
  }
  res.times.solveMs = msSince(t1) - m_initMs;
  res.times.initMs = m_initMs;
  m_initMs = 0;
  if (!ok) {
    res.outcome =
        (m_have[0] || m_have[1] || f.trackingDepthOnly) ? Outcome::Rejected : Outcome::NoFace;
    res.reason = res.outcome == Outcome::NoFace ? "no face" : "no solution";
    res.rig = m_rigMonitor.state();
    if (!f.hasPrediction) m_motion.reset();
    return res;
  }
  res.outcome = f.hasPrediction ? Outcome::Tracked : Outcome::Acquired;
  gate(f, res);
  sampleRig(f, res);  // from the fused pose, before the filter smooths it
  commit(f, res);
  applyRigCheck(f, res);
  return res;
}

bool Tracker::stereoPose(Se3& T) const noexcept {
  Vec2 a[68], b[68];
  Vec3 model[68];
  std::size_t n = 0;
  for (std::uint8_t i : m_subset) {
    a[n] = Vec2(m_points[0][i].x, m_points[0][i].y);
    b[n] = Vec2(m_points[1][i].x, m_points[1][i].y);
    model[n++] = m_model[i];
  }
  return stereo::alignToLandmarkPairs(m_rig.color[0], {a, n}, m_rig.color[1], {b, n}, {model, n},
                                      m_config.landmarkSigmaPx, 8.0, T) >= 0;
}

bool Tracker::initialPose(const Se3* predicted, Se3& T) noexcept {
  const ScopeTimer timer{m_initMs};
  if (predicted != nullptr) {
    T = *predicted;
    return true;
  }
  if (m_have[0] && m_have[1] && stereoPose(T)) return true;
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
  return stereo::solvePnp(m_rig.color[cam], {model, n}, {px, n}, m_config.landmarkHuberPx, T) >= 0;
}

bool Tracker::resolveWithoutOutliers(const Se3& T, const depth::DepthImages& depth,
                                     fusion::SolveResult& out) noexcept {
  m_inliers.clear();
  const double limit2 = m_config.landmarkOutlierPx * m_config.landmarkOutlierPx;
  for (const fusion::LandmarkObservation& o : m_obs) {
    const View& v = m_rig.color[o.camera];
    Vec2 uv;
    if (core::project(v.K, v.cam_T_ref * (T * m_model[o.index]), uv) &&
        (uv - o.uv).squaredNorm() <= limit2)
      m_inliers.push_back(o);
  }
  if (m_inliers.size() == m_obs.size() ||
      static_cast<double>(m_inliers.size()) <
          m_config.minLandmarkInlierRatio * static_cast<double>(m_obs.size()))
    return false;
  out = m_solver.solveFused(T, m_inliers, depth, m_depthBiasMm);
  return out.ok();
}

bool Tracker::solveFused(const Frame& f, TrackResult& res) noexcept {
  Se3 start;
  if (f.hasSeed && !f.hasPrediction) {
    // A seed (an acquisition's pose whose landmarks failed at half resolution, or the depth
    // term's re-acquisition): the landmarks were fitted around it; solve from it.
    m_initMs = 0;
    start = f.seed;
  } else if (!initialPose(f.prediction(), start)) {
    return false;
  }
  depth::DepthImages depth = f.depth;
  fusion::SolveResult fused = m_solver.solveFused(start, m_obs, depth, m_depthBiasMm);
  // A face the depth cameras barely measure (nearer than their range): the landmarks alone.
  if (depth.any() && !m_obs.empty() && fused.quality.depthCoverage < m_config.minDepthCoverage) {
    const double coverage = fused.quality.depthCoverage;
    depth = {};
    fused = m_solver.solveFused(start, m_obs, depth, m_depthBiasMm);
    fused.quality.depthCoverage = coverage;  // what the depth cameras measured, for the record
    res.degraded |= kDepthOutOfRange;
  }
  // Per-landmark quality: landmarks far from where the pose puts them are dropped and the pose
  // solved again (only when some are; the gate then judges the landmarks kept).
  if (fused.ok() && m_config.landmarkOutlierPx > 0) {
    fusion::SolveResult trimmed;
    if (resolveWithoutOutliers(fused.ref_T_head, depth, trimmed)) fused = trimmed;
  }
  res.quality = fused.quality;
  res.covariance = fused.covariance;
  // Landmarks that fail their gate would reject the frame although the depth cameras still see
  // the face: while tracking, fall back to the depth term alone (the running depth bias
  // applied), flagged. Without a prediction the start pose came from those landmarks: no.
  const bool landmarksBad = !fused.ok() || failsLandmarkGate(m_config, fused.quality);
  if (landmarksBad && f.hasPrediction && depth.any()) {
    const fusion::SolveResult d =
        m_solver.solveDepthOnly(start, f.depth, m_depthBiasMm, m_config.iterations);
    if (passesFallbackGates(m_config, d)) {
      res.ref_T_head = d.ref_T_head;
      res.quality = d.quality;
      res.covariance = d.covariance;
      res.degraded |= kLandmarksUnusable;
      return true;
    }
  }
  if (!fused.ok()) return false;
  res.ref_T_head = fused.ref_T_head;
  m_frameBiasMm = fused.depthBiasMm;
  return true;
}

bool Tracker::landmarkQualityAt(const Se3& T, TrackResult& res) const noexcept {
  // One pass over the landmark reprojections at T (the pass's own update is not kept).
  const fusion::SolveResult q = m_solver.solveLandmarksOnly(T, m_obs, 1);
  res.quality = q.quality;
  res.covariance = q.covariance;
  if (!q.ok()) return false;
  res.ref_T_head = T;
  return true;
}

bool Tracker::solveStereo(TrackResult& res) noexcept {
  Se3 T;
  if (!m_have[0] || !m_have[1] || !initialPose(nullptr, T)) return false;
  return landmarkQualityAt(T, res);
}

bool Tracker::solveMono(const Frame& f, TrackResult& res) noexcept {
  if (!m_have[0]) return false;
  const bool fromPrediction = f.hasPrediction && m_config.method != Method::Marle;
  Se3 T = fromPrediction ? f.predicted : facingCamera(m_rig.color[0]);
  Vec3 model[68];
  Vec2 px[68];
  std::size_t n = 0;
  for (const fusion::LandmarkObservation& o : m_obs) {
    model[n] = m_model[o.index];
    px[n++] = o.uv;
  }
  if (stereo::solvePnp(m_rig.color[0], {model, n}, {px, n}, m_config.landmarkHuberPx, T) < 0)
    return false;
  return landmarkQualityAt(T, res);
}

bool Tracker::solveDepth(const Frame& f, TrackResult& res) noexcept {
  Se3 T;
  if (!f.depth.any() || !initialPose(f.prediction(), T)) return false;
  const fusion::SolveResult d =
      m_solver.solveDepthOnly(T, f.depth, m_depthBiasMm, m_config.iterations);
  res.quality = d.quality;
  res.covariance = d.covariance;
  if (!d.ok()) return false;
  res.ref_T_head = d.ref_T_head;
  return true;
}

void Tracker::gate(const Frame& f, TrackResult& res) noexcept {
  const double sigma = positionSigmaMm(res.covariance, res.ref_T_head);
  // The study's methods only get the sanity gate on the landmarks (they put out a pose whenever
  // they find the face, as in the study); the box's methods get every gate.
  const bool ours = m_config.method == Method::Fused || m_config.method == Method::DepthPhm;
  res.reason = failedGate(m_config, res.quality, sigma, ours, res.ref_T_head, f.prediction());
  if (res.reason[0] == '\0' && (res.degraded & kDepthOutOfRange) && !m_config.landmarksOnlyValid)
    res.reason = "face nearer than the depth range";
  res.valid = res.reason[0] == '\0';
  res.depthBiasMm = m_depthBiasMm;
  if (!res.valid && m_config.method == Method::Fused && !f.hasPrediction &&
      failedOnlyLandmarkGate(m_config, res.quality, sigma))
    m_motion.setSeed(f.tUs, res.ref_T_head);
}

void Tracker::sampleRig(const Frame& f, const TrackResult& res) noexcept {
  const RigCheckConfig& rc = m_config.rigCheck;
  if (!rc.enabled || m_config.method != Method::Fused || !res.valid ||
      f.depth.image[0] == nullptr || f.depth.image[1] == nullptr)
    return;
  if (rc.statistic == RigStatistic::DepthAgreement) {
    // Both depth cameras are enough (the landmarks only steer the fused pose, which says where
    // the face is).
    if ((res.degraded & ~kLandmarksUnusable) != 0 ||
        res.quality.depthCoverage < rc.minDepthCoverage || ++m_rigFrames < rc.everyFrames)
      return;
    m_rigFrames = 0;
    const ScopeTimer timer{m_rigCheckMs};
    const depth::DepthAgreementResult a =
        depth::depthAgreement(m_solver.depthTerm(), f.depth, res.ref_T_head, m_depthBiasMm);
    if (!a.ok() || a.points < rc.minCameraDepthPoints || a.rmsMm > rc.maxCameraIcpRmsMm) return;
    // correction = ref_T_sub(true) * ref_T_sub(rig)^-1: the disagreement is its inverse.
    m_rigMonitor.add(f.tUs, a.correction.inverse());
    return;
  }
  if (res.degraded != 0 || !m_have[0] || !m_have[1]) return;
  if (++m_rigFrames < rc.everyFrames) return;
  m_rigFrames = 0;
  const ScopeTimer timer{m_rigCheckMs};
  // m_obs holds the master's observations, then the subordinate's (collectObservations).
  const auto split = static_cast<std::size_t>(
      std::find_if(m_obs.begin(), m_obs.end(),
                   [](const fusion::LandmarkObservation& o) { return o.camera == 1; }) -
      m_obs.begin());
  const std::span<const fusion::LandmarkObservation> obs[2] = {std::span(m_obs).first(split),
                                                               std::span(m_obs).subspan(split)};
  Se3 alone[2];
  for (int c = 0; c < 2; ++c) {
    depth::DepthImages d;
    d.image[c] = f.depth.image[c];
    const fusion::SolveResult r = m_solver.solveFused(res.ref_T_head, obs[c], d, m_depthBiasMm);
    const Quality& q = r.quality;
    if (!r.ok() || q.landmarks < rc.minCameraLandmarks || q.depthPoints < rc.minCameraDepthPoints ||
        q.reprojRmsPx > rc.maxCameraReprojRmsPx || q.icpRmsMm > rc.maxCameraIcpRmsMm)
      return;
    alone[c] = r.ref_T_head;
  }
  m_rigMonitor.add(f.tUs, alone[1] * alone[0].inverse());
}

void Tracker::applyRigCheck(const Frame& f, TrackResult& res) noexcept {
  res.times.rigCheckMs = m_rigCheckMs;
  m_rigCheckMs = 0;
  if (!m_config.rigCheck.enabled || m_config.method != Method::Fused) return;
  res.rig = m_rigMonitor.update(f.tUs, res.ref_T_head.translation());
  if (!res.rig.suspect) return;
  res.degraded |= kCalibrationSuspect;
  if (m_config.rigCheck.invalidate && res.valid) {
    res.valid = false;
    res.reason = "calibration suspect";
  }
}

void Tracker::commit(const Frame& f, TrackResult& res) noexcept {
  if (!res.valid) {
    res.outcome = Outcome::Rejected;
    if (!f.hasPrediction) m_motion.reset();
    return;
  }
  m_motion.remember(f.tUs, res.ref_T_head);  // the tracker predicts from its own poses
  m_haveSeen = true;
  m_seen = res.ref_T_head;
  m_seenUs = f.tUs;
  if (m_config.filter.enabled) {  // the filter only smooths the output
    if (!f.hasPrediction) m_filter.reset();
    res.ref_T_head = m_filter.update(f.tUs, res.ref_T_head, res.covariance, &res.covariance);
  }
  // The running depth bias: a slow average of the frames' estimates (it is a property of the
  // sensor on this subject's skin, not of the frame).
  if (m_config.method == Method::Fused && res.quality.landmarks > 0 && res.quality.depthPoints > 0)
    m_depthBiasMm += 0.05 * (m_frameBiasMm - m_depthBiasMm);
}

}  // namespace nasion::track
