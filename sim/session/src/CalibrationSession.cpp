#include "nasion/sim/session/CalibrationSession.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "Recordings.hpp"
#include "nasion/sim/sensor/Sensor.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
#include "nasion/tracking/core/Random.hpp"

namespace nasion::sim {

namespace {

using core::Se3;
using core::Vec3;
constexpr double kDeg = std::numbers::pi / 180.0;

// Radiance (8-bit DN at unit exposure) of the plate's white and the print's black, and the wall.
constexpr float kWhite = 215.0f, kBlack = 18.0f, kWall = 120.0f;
constexpr int kSamples = 4;  // per pixel and axis

// (X/Z, Y/Z, 1) of every pixel from the exact inverse of the lens model; zero outside it.
std::vector<Eigen::Vector3f> viewingRays(const core::Intrinsics& K) {
  std::vector<Eigen::Vector3f> out(static_cast<std::size_t>(K.width) * K.height,
                                   Eigen::Vector3f::Zero());
  for (int y = 0; y < K.height; ++y) {
    for (int x = 0; x < K.width; ++x) {
      core::Vec2 xy;
      if (core::unprojectNormalized(K, core::Vec2(x, y), xy))
        out[static_cast<std::size_t>(y) * K.width + x] =
            Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), 1.0f);
    }
  }
  return out;
}

// One camera seeing the plate in front of the wall: radiance (gray, 8-bit DN at unit exposure).
class BoardCamera {
 public:
  BoardCamera(const core::Intrinsics& K, const calib::BoardSpec& board, double plateMarginMm)
      : m_K(K), m_board(board), m_pattern(board), m_marginMm(plateMarginMm), m_ray(viewingRays(K)) {
    m_background.resize(m_ray.size());
    for (std::size_t i = 0; i < m_ray.size(); ++i) {
      const Eigen::Vector3f& r = m_ray[i];
      // Vignetting of the wide-angle lens (cos^4, mild), black outside the lens model.
      const float c = r.z() > 0 ? 1.0f / r.norm() : 0.0f;
      m_background[i] = r.z() > 0 ? kWall * (0.55f + 0.45f * c * c * c * c) : 0.0f;
    }
    m_radiance.resize(m_ray.size());
    m_boardXy.resize(m_ray.size());
  }

  const core::Intrinsics& intrinsics() const noexcept { return m_K; }
  const std::vector<float>& radiance() const noexcept { return m_radiance; }
  bool onPlate(double bx, double by) const noexcept {
    const double m = m_marginMm;
    return bx >= -m && by >= -m && bx < m_board.widthMm() + m && by < m_board.heightMm() + m;
  }

  void render(const Se3& cam_T_board) {
    m_radiance = m_background;
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    if (!plateBox(cam_T_board, x0, y0, x1, y1)) return;
    const Eigen::Matrix3d R = cam_T_board.rotationMatrix();
    const Vec3& t = cam_T_board.translation();
    const Vec3 nrm = R.col(2);
    const double nt = nrm.dot(t);
    // Board coordinates (mm) where each pixel's ray meets the board plane (NaN: it does not).
    const int W = m_K.width;
    for (int y = y0 - 1; y <= y1; ++y) {
      for (int x = x0 - 1; x <= x1; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * W + x;
        const Vec3 d = m_ray[i].cast<double>();
        const double dn = nrm.dot(d);
        Eigen::Vector2d b(std::nan(""), std::nan(""));
        if (d.z() > 0 && std::abs(dn) > 1e-9 && nt / dn > 0)
          b = (R.transpose() * (d * (nt / dn) - t)).head<2>();
        m_boardXy[i] = b;
      }
    }
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) shadePixel(x, y, nrm);
    }
  }

 private:
  // The pixel bounding box of the plate (its outline projected), clipped to the image.
  bool plateBox(const Se3& cam_T_board, int& x0, int& y0, int& x1, int& y1) const {
    const double m = m_marginMm, w = m_board.widthMm() + m, h = m_board.heightMm() + m;
    double minX = 1e9, minY = 1e9, maxX = -1e9, maxY = -1e9;
    bool any = false;
    for (int k = 0; k <= 64; ++k) {
      const double a = k / 64.0;
      const Vec3 outline[4] = {{-m + a * (w + m), -m, 0},
                               {-m + a * (w + m), h, 0},
                               {-m, -m + a * (h + m), 0},
                               {w, -m + a * (h + m), 0}};
      for (const Vec3& p : outline) {
        core::Vec2 uv;
        if (!core::project(m_K, cam_T_board * p, uv)) continue;
        any = true;
        minX = std::min(minX, uv.x());
        minY = std::min(minY, uv.y());
        maxX = std::max(maxX, uv.x());
        maxY = std::max(maxY, uv.y());
      }
    }
    x0 = std::max(1, static_cast<int>(std::floor(std::max(minX, -1.0))) - 2);
    y0 = std::max(1, static_cast<int>(std::floor(std::max(minY, -1.0))) - 2);
    x1 = std::min(m_K.width - 1, static_cast<int>(std::ceil(std::min(maxX, 1e6))) + 3);
    y1 = std::min(m_K.height - 1, static_cast<int>(std::ceil(std::min(maxY, 1e6))) + 3);
    return any && x1 > x0 && y1 > y0;
  }

  // The pixel's footprint on the board from the neighbours' board coordinates (a local affine
  // map), sampled kSamples x kSamples; samples off the plate see the wall.
  void shadePixel(int x, int y, const Vec3& nrm) {
    const int W = m_K.width;
    const std::size_t i = static_cast<std::size_t>(y) * W + x;
    const Eigen::Vector2d& c = m_boardXy[i];
    const Eigen::Vector2d& l = m_boardXy[i - 1];
    const Eigen::Vector2d& r = m_boardXy[i + 1];
    const Eigen::Vector2d& u = m_boardXy[i - static_cast<std::size_t>(W)];
    const Eigen::Vector2d& d = m_boardXy[i + static_cast<std::size_t>(W)];
    if (!std::isfinite(c.x()) || !std::isfinite(l.x()) || !std::isfinite(r.x()) ||
        !std::isfinite(u.x()) || !std::isfinite(d.x()))
      return;
    const Eigen::Vector2d jx = (r - l) * 0.5, jy = (d - u) * 0.5;
    const double ex = std::abs(jx.x()) + std::abs(jy.x()), ey = std::abs(jx.y()) + std::abs(jy.y());
    if (!onPlate(c.x() + ex, c.y() + ey) && !onPlate(c.x() - ex, c.y() - ey) &&
        !onPlate(c.x() + ex, c.y() - ey) && !onPlate(c.x() - ex, c.y() + ey))
      return;
    // Lambert shading of the plate under diffuse room light: brighter when it faces the camera.
    const Vec3 ray = m_ray[i].cast<double>().normalized();
    const float shade = static_cast<float>(0.55 + 0.45 * std::abs(nrm.dot(ray)));
    float sum = 0;
    for (int sy = 0; sy < kSamples; ++sy) {
      for (int sx = 0; sx < kSamples; ++sx) {
        const double ox = (sx + 0.5) / kSamples - 0.5, oy = (sy + 0.5) / kSamples - 0.5;
        const Eigen::Vector2d b = c + ox * jx + oy * jy;
        if (!onPlate(b.x(), b.y()))
          sum += m_background[i];
        else
          sum += (m_pattern.black(b.x(), b.y()) ? kBlack : kWhite) * shade;
      }
    }
    m_radiance[i] = sum / (kSamples * kSamples);
  }

  core::Intrinsics m_K;
  calib::BoardSpec m_board;
  calib::BoardPattern m_pattern;
  double m_marginMm;
  std::vector<Eigen::Vector3f> m_ray;
  std::vector<float> m_background, m_radiance;
  std::vector<Eigen::Vector2d> m_boardXy;
};

// One synthetic Kinect seeing the plate: its color camera (BoardCamera) and its depth camera.
class BoardDevice {
 public:
  BoardDevice(const Rig& rig, int device, const CalibrationSessionOptions& o)
      : m_o(o),
        m_device(device),
        m_color(core::colorModeIntrinsics(rig.device[device].color, o.session.color).value(),
                o.board, o.plateMarginMm),
        m_Kd(core::depthModeIntrinsics(rig.device[device].depth, core::DepthMode::NfovUnbinned)
                 .value()),
        m_colorTref(device == 0 ? Se3() : rig.calibration.ref_T_sub.inverse()),
        m_depthTref(rig.device[device].color_T_depth().inverse() * m_colorTref) {
    m_depthRay = viewingRays(m_Kd);
    const std::size_t nd = m_depthRay.size();
    m_rgbRadiance.resize(m_color.radiance().size() * 3);
    m_wallDepth.assign(nd, 0.0f);
    const Se3 refTd = m_depthTref.inverse();
    for (std::size_t i = 0; i < nd; ++i) {
      if (m_depthRay[i].z() <= 0) continue;
      const Vec3 d = refTd.rotationMatrix() * m_depthRay[i].cast<double>();
      if (d.z() > 1e-9)
        m_wallDepth[i] = static_cast<float>((o.session.wallMm - refTd.translation().z()) / d.z());
    }
    m_clean.resize(nd);
    m_cos.resize(nd);
    m_skin.assign(nd, 0);
    m_unitRay.resize(nd);
    for (std::size_t i = 0; i < nd; ++i) m_unitRay[i] = m_depthRay[i].normalized();
    m_depth.resize(nd);
    m_ir.resize(nd);
  }

  void render(const Se3& ref_T_board, std::int64_t frame) {
    m_color.render(m_colorTref * ref_T_board);
    const std::vector<float>& g = m_color.radiance();
    for (std::size_t i = 0; i < g.size(); ++i)
      m_rgbRadiance[3 * i] = m_rgbRadiance[3 * i + 1] = m_rgbRadiance[3 * i + 2] = g[i];
    exposeStatic(m_rgbRadiance, m_o.session.sensor, frameSeed(frame, 0xC0102ull), m_rgb);
    renderDepth(m_depthTref * ref_T_board, frame);
  }
  const std::uint8_t* rgb() const { return m_rgb.data(); }
  const std::uint16_t* depth() const { return m_depth.data(); }
  const std::uint16_t* ir() const { return m_ir.data(); }
  const core::Intrinsics& colorIntrinsics() const { return m_color.intrinsics(); }
  const core::Intrinsics& depthIntrinsics() const { return m_Kd; }

 private:
  void renderDepth(const Se3& cam_T_board, std::int64_t frame) {
    const Eigen::Matrix3d R = cam_T_board.rotationMatrix();
    const Vec3& t = cam_T_board.translation();
    const Vec3 nrm = R.col(2);
    const double nt = nrm.dot(t);
    for (std::size_t i = 0; i < m_depthRay.size(); ++i) {
      m_clean[i] = m_wallDepth[i];
      m_cos[i] = m_unitRay[i].z();
      const Vec3 d = m_depthRay[i].cast<double>();
      const double dn = nrm.dot(d);
      if (d.z() <= 0 || std::abs(dn) < 1e-9 || nt / dn <= 0) continue;
      const double z = nt / dn;  // the ray has z = 1: this is the point's camera z
      const Vec3 q = R.transpose() * (d * z - t);
      if (!m_color.onPlate(q.x(), q.y()) || (m_wallDepth[i] > 0 && z >= m_wallDepth[i])) continue;
      m_clean[i] = static_cast<float>(z);
      m_cos[i] = static_cast<float>(std::abs(nrm.dot(m_unitRay[i].cast<double>())));
    }
    const DepthScene scene{m_Kd.width, m_Kd.height, m_clean, m_cos, m_skin, m_unitRay};
    senseDepth(scene, m_o.session.sensor, frameSeed(frame, 0xDE97ull), m_depth.data(), m_ir.data());
  }

  std::uint64_t frameSeed(std::int64_t frame, std::uint64_t salt) const noexcept {
    return m_o.session.seed ^ (static_cast<std::uint64_t>(frame) << 20) ^
           (static_cast<std::uint64_t>(m_device) << 60) ^ salt;
  }

  const CalibrationSessionOptions& m_o;
  int m_device;
  BoardCamera m_color;
  core::Intrinsics m_Kd;
  Se3 m_colorTref, m_depthTref;
  std::vector<Eigen::Vector3f> m_depthRay, m_unitRay;
  std::vector<float> m_rgbRadiance, m_wallDepth, m_clean, m_cos;
  std::vector<std::uint8_t> m_skin, m_rgb;
  std::vector<std::uint16_t> m_depth, m_ir;
};

std::string calibrationSessionJson(const CalibrationSessionOptions& o, const Rig& rig,
                                   std::int64_t frames) {
  std::ostringstream s;
  s.precision(10);
  const Se3& e = rig.calibration.ref_T_sub;
  s << "{\n  \"generator\": \"nasion synth\",\n  \"format\": 1,\n  \"preset\": \"calibration\",\n"
    << "  \"board\": \"" << calib::toString(o.board)
    << "\",\n  \"plate_margin_mm\": " << o.plateMarginMm << ",\n  \"seed\": " << o.session.seed
    << ",\n  \"color\": \"" << core::toString(o.session.color)
    << "\",\n  \"depth\": \"NFOV_UNBINNED\",\n  \"fps\": 30,\n"
    << "  \"frames\": " << frames << ",\n  \"wall_mm\": " << o.session.wallMm
    << ",\n  \"subordinate_delay_us\": " << kSubordinateDelayUs << ",\n  \"serials\": [\""
    << rig.serial[0] << "\", \"" << rig.serial[1] << "\"],\n  \"ref_T_sub\": {\"q_wxyz\": ["
    << e.rotation().w() << ", " << e.rotation().x() << ", " << e.rotation().y() << ", "
    << e.rotation().z() << "], \"t_mm\": [" << e.translation().x() << ", " << e.translation().y()
    << ", " << e.translation().z() << "]}\n}\n";
  return s.str();
}

}  // namespace

std::vector<std::uint8_t> renderBoardImage(const core::Intrinsics& K, const Se3& cam_T_board,
                                           const calib::BoardSpec& board, double plateMarginMm,
                                           const SensorOptions& sensor, std::uint64_t seed) {
  BoardCamera cam(K, board, plateMarginMm);
  cam.render(cam_T_board);
  std::vector<std::uint8_t> gray;
  exposeStatic(cam.radiance(), sensor, seed, gray);
  return gray;
}

Se3 calibrationBoardPose(const calib::BoardSpec& board, std::uint64_t seed, double tS) {
  core::SplitMix64 r{seed * 7919 + 17};
  double phase[6];
  for (double& p : phase) p = r.uniform() * 2 * std::numbers::pi;
  const auto wave = [&](int k, double periodS) {
    return std::sin(2 * std::numbers::pi * tS / periodS + phase[k]);
  };
  const Vec3 centre(177.5 + 110 * wave(0, 7.3), 80 * wave(1, 5.3), 800 + 250 * wave(2, 9.1));
  const Vec3 rot(30 * kDeg * wave(3, 4.1), 30 * kDeg * wave(4, 6.7), 12 * kDeg * wave(5, 8.3));
  const Se3 centred(core::Quat::Identity(), Vec3(-board.widthMm() / 2, -board.heightMm() / 2, 0));
  return Se3(core::expSo3(rot), centre) * centred;
}

core::Status writeCalibrationSession(const CalibrationSessionOptions& o,
                                     const std::function<void(const Progress&)>& progress) {
  if (auto v = validate(o.session); !v.ok()) return v;
  if (!(o.plateMarginMm >= 0 && o.plateMarginMm <= 200))
    return core::makeError("plate margin: expected 0..200 mm");
  auto rigE = makeRig(o.session.ref_T_sub);
  if (!rigE.ok()) return rigE.error();
  const Rig& rig = rigE.value();
  std::error_code ec;
  std::filesystem::create_directories(o.session.outDir, ec);
  if (ec)
    return core::makeError(o.session.outDir + ": cannot create the directory: " + ec.message());
  const double duration = o.session.durationS > 0 ? o.session.durationS : kCalibrationDurationS;
  const auto frames = static_cast<std::int64_t>(std::floor(duration * 30.0 + 1e-9));

  Recordings writer;
  SessionOptions rec = o.session;
  rec.triggerTimesS.clear();
  if (auto s = openRecordings(rec, rig, writer); !s.ok()) return s;
  BoardDevice master(rig, 0, o), sub(rig, 1, o);
  BoardDevice* dev[2] = {&master, &sub};
  std::string truth = std::string(core::kPoseCsvHeader) + ",segment\n";
  for (std::int64_t k = 0; k < frames; ++k) {
    const std::int64_t tm = frameTimestampUs(k);
    for (std::size_t d = 0; d < 2; ++d) {
      const std::int64_t td = tm + (d == 0 ? 0 : kSubordinateDelayUs);
      const double t = static_cast<double>(td - kFirstTimestampUs) * 1e-6;
      if (dropped(o.session.drops, o.session.randomDropProbability, o.session.seed,
                  static_cast<int>(d), t, k))
        continue;
      dev[d]->render(calibrationBoardPose(o.board, o.session.seed, t), k);
      if (auto s = writeCapture(dev[d]->rgb(), dev[d]->colorIntrinsics(), dev[d]->depth(),
                                dev[d]->ir(), dev[d]->depthIntrinsics(),
                                o.session.sensor.jpegQuality, td, k, *writer[d]);
          !s.ok())
        return s;
    }
    core::PoseRow pr;
    pr.tUs = tm;
    pr.seq = static_cast<std::uint64_t>(k);
    pr.valid = true;
    std::snprintf(pr.status, sizeof pr.status, "TRUTH");
    pr.ref_T_head = calibrationBoardPose(o.board, o.session.seed,
                                         static_cast<double>(tm - kFirstTimestampUs) * 1e-6);
    char row[256];
    truth.append(row, core::formatPoseRow(pr, row, sizeof row));
    truth += ",board\n";
    if (progress) progress({k + 1, frames});
  }
  for (auto& w : writer) {
    if (auto s = w->close(); !s.ok()) return s;
  }
  const std::string& dir = o.session.outDir;
  if (auto s = core::saveRig(rig.calibration, dir + "/rig.json"); !s.ok()) return s;
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"/truth.csv", truth},
                                   {"/session.json", calibrationSessionJson(o, rig, frames)}}) {
    std::ofstream f(dir + name, std::ios::binary);
    f << text;
    f.close();
    if (!f) return core::makeError(dir + name + ": cannot write");
  }
  return core::Ok{};
}

}  // namespace nasion::sim
