#include "nasion/firmware/session/Calibrate.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <vector>

#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/tracking/core/Calibration.hpp"

namespace nasion::firmware {

namespace {

using nlohmann::json;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// One recording of the session: its source, calibration and color intrinsics.
struct Device {
  std::unique_ptr<hal::RecordedSource> source;
  core::DeviceCalibration calibration;
  core::Intrinsics K;
  calib::DepthView depth;  // intrinsics and extrinsic of the depth camera (mm set per capture)
  std::string serial;
};

core::Expected<Device> openDevice(const std::string& path) {
  Device d;
  hal::RecordedSourceOptions so;
  so.poolDepth = 4;
  auto src = hal::RecordedSource::open(path, so);
  if (!src.ok()) return src.error();
  d.source = std::move(src.value());
  auto cal = core::parseK4aCalibration(d.source->info().calibrationJson, path);
  if (!cal.ok()) return cal.error();
  d.calibration = cal.value();
  const hal::DeviceConfig& c = d.source->info().config;
  if (!c.colorEnabled || c.colorFormat != hal::ColorFormat::Mjpg)
    return core::makeError(path + ": no MJPEG color track (the board is found in color images)");
  auto K = core::colorModeIntrinsics(d.calibration.color, c.colorResolution);
  if (!K.ok()) return K.error();
  d.K = K.value();
  if (c.depthEnabled) {
    auto Kd = core::depthModeIntrinsics(d.calibration.depth, c.depthMode);
    if (Kd.ok()) d.depth.K = Kd.value();
    d.depth.depth_T_color = d.calibration.color_T_depth().inverse();
  }
  d.serial = !d.calibration.serial.empty() ? d.calibration.serial : d.source->info().device.serial;
  return d;
}

// Decodes a capture's color to gray and finds the board.
calib::DetectResult detect(const calib::BoardSpec& board, hal::jpeg::Decoder& dec,
                           const hal::Capture& c, std::vector<std::uint8_t>& gray) {
  gray.resize(static_cast<std::size_t>(c.color.width) * c.color.height);
  const auto r = dec.decode({c.color.data, c.color.size}, hal::jpeg::PixelFormat::Gray8,
                            gray.data(), gray.size(), c.color.width);
  if (r.status != hal::jpeg::DecodeStatus::Ok) {
    calib::DetectResult bad;
    bad.detail = std::string("color frame does not decode: ") + dec.lastError();
    return bad;
  }
  return calib::detectBoard(board, {gray.data(), c.color.width, c.color.height, c.color.width});
}

struct Collected {
  std::vector<calib::RigView> views;
  std::vector<double> depthRatios;  // measured / predicted depth at the board, per camera view
  int pairs = 0, mismatches = 0, found[2] = {0, 0};
  std::string mismatchDetail;
};

// Every `every`-th synchronous pair: the subordinate's capture within half a frame of the
// master's time plus the recorded subordinate delay.
Collected collectViews(const calib::BoardSpec& board, Device dev[2], int every) {
  Collected out;
  const hal::DeviceConfig& mc = dev[0].source->info().config;
  const std::int64_t delay = dev[1].source->info().config.subordinateDelayOffMasterUs;
  const std::int64_t half = hal::framePeriodUs(mc.fps) / 2;
  hal::jpeg::Decoder dec;
  std::vector<std::uint8_t> gray;
  hal::PooledCapture sub;
  bool haveSub = false, subEnded = false;
  for (std::int64_t k = 0;; ++k) {
    hal::PooledCapture m;
    const hal::ReadStatus st = dev[0].source->next(m);
    if (st == hal::ReadStatus::Corrupt || st == hal::ReadStatus::PoolExhausted) continue;
    if (st != hal::ReadStatus::Ok) break;
    const std::int64_t want = m.capture.deviceTimestampUs + delay;
    while (!subEnded && (!haveSub || sub.capture.deviceTimestampUs < want - half)) {
      hal::PooledCapture next;
      const hal::ReadStatus ss = dev[1].source->next(next);
      if (ss == hal::ReadStatus::Corrupt || ss == hal::ReadStatus::PoolExhausted) continue;
      if (ss != hal::ReadStatus::Ok) {
        subEnded = true;
        break;
      }
      sub = std::move(next);
      haveSub = true;
    }
    if (!haveSub || std::abs(sub.capture.deviceTimestampUs - want) > half) continue;
    if (out.pairs++ % every != 0) continue;
    calib::RigView v;
    v.tUs = m.capture.deviceTimestampUs;
    const hal::Capture* caps[2] = {&m.capture, &sub.capture};
    for (int c = 0; c < 2; ++c) {
      const calib::DetectResult d = detect(board, dec, *caps[c], gray);
      if (d.status == calib::DetectStatus::Found) {
        v.cam[c] = d.corners;
        ++out.found[c];
        calib::DepthView dv = dev[c].depth;
        double ratio = 0;
        if (caps[c]->depth.present() && dv.K.width > 0) {
          dv.mm = caps[c]->depth.u16();
          if (calib::boardDepthRatio(board, d.corners, dev[c].K, dv, ratio))
            out.depthRatios.push_back(ratio);
        }
      } else {
        v.missing[c] = std::string(calib::toString(d.status)) + ": " + d.detail;
        if (d.status == calib::DetectStatus::Mismatch) {
          ++out.mismatches;
          out.mismatchDetail = d.detail;
        }
      }
    }
    calib::agreeChessboardOrder(board, v.cam[0], v.cam[1]);
    out.views.push_back(std::move(v));
  }
  return out;
}

json poseJson(const core::Se3& T) {
  const core::Quat& q = T.rotation();
  return {{"q_wxyz", {q.w(), q.x(), q.y(), q.z()}},
          {"t_mm", {T.translation().x(), T.translation().y(), T.translation().z()}}};
}

json reportJson(const std::string& dir, const calib::BoardSpec& board,
                const SessionCalibration& col) {
  const calib::RigCalibResult& r = col.result;
  json views = json::array();
  int rejected = 0;
  for (const auto& v : r.views) {
    json j = {{"t_us", v.tUs}, {"used", v.used}, {"corners", {v.corners[0], v.corners[1]}}};
    if (v.used) {
      j["rms_px"] = {v.rmsPx[0], v.rmsPx[1]};
      j["outlier_corners"] = v.outlierCorners;
      j["board_distance_mm"] =
          (v.ref_T_board * core::Vec3(board.widthMm() / 2, board.heightMm() / 2, 0)).z();
    } else {
      j["reason"] = v.reason;
      ++rejected;
    }
    views.push_back(j);
  }
  const Eigen::Vector3d phi = core::logSo3(r.ref_T_sub.rotation());
  json rep = {
      {"session", dir},
      {"board", calib::toString(board)},
      {"status", calib::toString(r.status)},
      {"message", col.refusal.empty() ? r.message : col.refusal},
      {"synchronous_pairs", col.pairs},
      {"views_examined", col.examined},
      {"board_mismatches", col.mismatches},
      {"views_found", {{"master", col.found[0]}, {"subordinate", col.found[1]}}},
      {"views_used", r.viewsUsed},
      {"views_rejected", rejected},
      {"rms_px", r.rmsPx},
      {"iterations", r.iterations},
      {"coverage", {{"master", r.coverage[0]}, {"subordinate", r.coverage[1]}}},
      {"board_distance_mm", {r.depthMinMm, r.depthMaxMm}},
      {"tilt_spread_deg", r.tiltSpreadDeg},
      {"board_scale",
       {{"depth_ratio", col.scale.ratio},
        {"views", col.scale.views},
        {"measured_square_mm", col.scale.measuredSquareMm},
        {"spec_square_mm", board.squareMm},
        {"verdict", col.scale.refuse ? "refused" : (col.scale.warn ? "warning" : "ok")},
        {"message", col.scale.message}}},
      {"ref_T_sub", poseJson(r.ref_T_sub)},
      {"rotation_vector_deg", {phi.x() * kRadToDeg, phi.y() * kRadToDeg, phi.z() * kRadToDeg}},
      {"sigma",
       {{"t_mm", {r.sigma[0], r.sigma[1], r.sigma[2]}},
        {"r_deg", {r.sigma[3] * kRadToDeg, r.sigma[4] * kRadToDeg, r.sigma[5] * kRadToDeg}}}},
      {"views", views}};
  return rep;
}

}  // namespace

// Writes text to path through a temporary file in the same directory and a rename, so a reader
// never sees a partial file.
core::Status writeFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << text;
    f.flush();
    if (!f) return core::makeError(tmp + ": cannot write");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return core::makeError(path + ": cannot replace: " + ec.message());
  return core::Ok{};
}

core::Expected<SessionCalibration> calibrateSession(const std::string& dir,
                                                    const calib::BoardSpec& board,
                                                    const CalibrateSessionOptions& o) {
  Device dev[2];
  const std::string paths[2] = {dir + "/master.mkv", dir + "/subordinate.mkv"};
  for (int d = 0; d < 2; ++d) {
    auto opened = openDevice(paths[d]);
    if (!opened.ok()) return opened.error();
    dev[d] = std::move(opened.value());
  }
  const Collected col = collectViews(board, dev, std::max(1, o.every));
  SessionCalibration c;
  c.pairs = col.pairs;
  c.examined = static_cast<int>(col.views.size());
  c.found[0] = col.found[0];
  c.found[1] = col.found[1];
  c.mismatches = col.mismatches;
  if (col.found[0] + col.found[1] == 0) {
    c.refusal = col.mismatches > 0
                    ? "the board in the recordings does not match " + calib::toString(board) +
                          " (" + col.mismatchDetail + "): give the SPEC of the board recorded"
                    : "no " + calib::toString(board) + " found in any of the " +
                          std::to_string(c.examined) +
                          " views examined: check --board (inner corners for a chessboard, "
                          "squares for ChArUco) and that the board was in view";
    return c;
  }
  const core::Intrinsics K[2] = {dev[0].K, dev[1].K};
  c.scale = calib::judgeBoardScale(board, col.depthRatios);
  c.result = calib::calibrateRig(board, col.views, K, o.solver);
  if (!c.result.ok()) {
    c.refusal = std::string(calib::toString(c.result.status)) + ": " + c.result.message;
    return c;
  }
  if (c.scale.refuse && o.checkScale) {
    c.refusal = "WrongBoardScale: " + c.scale.message;
    return c;
  }
  c.rig.ref_T_sub = c.result.ref_T_sub;
  c.rig.master = {dev[0].serial, dev[0].calibration.color_T_depth()};
  c.rig.subordinate = {dev[1].serial, dev[1].calibration.color_T_depth()};
  return c;
}

std::string calibrationReport(const SessionCalibration& c, const calib::BoardSpec& board,
                              const std::string& dir) {
  return reportJson(dir, board, c).dump(2) + "\n";
}

}  // namespace nasion::firmware
