// nasion calibrate: the rig's ref_T_sub from a calibration session of a board (tracking/calib),
// or a stereo pair of ordinary cameras from image pairs. Writes rig.json (tracking/core/README.md)
// atomically and a JSON report; refuses, saying what to do instead, when the views cannot give a
// trustworthy extrinsic.
#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "Commands.hpp"
#include "nasion/firmware/session/Calibrate.hpp"
#include "nasion/tracking/calib/RigCalib.hpp"
#include "nasion/tracking/calib/StereoPair.hpp"
#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/core/Rig.hpp"

namespace nasion::cli {

namespace {

using nlohmann::json;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

struct CalibrateArgs {
  std::string session, board, out, report, left, right;
  int every = 5;
  bool quiet = false;
};

int fail(const std::string& message) {
  std::fprintf(stderr, "nasion calibrate: %s\n", message.c_str());
  return 1;
}

int runSession(const CalibrateArgs& a, const calib::BoardSpec& board) {
  firmware::CalibrateSessionOptions o;
  o.every = a.every;
  auto c = firmware::calibrateSession(a.session, board, o);
  if (!c.ok()) return fail(c.error().message);
  if (!a.report.empty()) {
    if (auto s = firmware::writeFileAtomically(a.report,
                                               firmware::calibrationReport(*c, board, a.session));
        !s.ok())
      return fail(s.error().message);
  }
  if (!c->ok()) return fail(c->refusal);
  if (c->scale.warn || c->scale.views == 0)
    std::fprintf(stderr, "nasion calibrate: warning: %s\n", c->scale.message.c_str());
  if (auto s = firmware::writeFileAtomically(a.out, core::serializeRig(c->rig)); !s.ok())
    return fail(s.error().message);
  if (!a.quiet) {
    const calib::RigCalibResult& r = c->result;
    const core::Vec3& t = r.ref_T_sub.translation();
    std::printf(
        "nasion calibrate: %s: %d of %d views used, RMS %.3f px; ref_T_sub t = (%.3f, %.3f, "
        "%.3f) mm, sigma (%.3f, %.3f, %.3f) mm, (%.4f, %.4f, %.4f) deg\n",
        a.out.c_str(), r.viewsUsed, c->examined, r.rmsPx, t.x(), t.y(), t.z(), r.sigma[0],
        r.sigma[1], r.sigma[2], r.sigma[3] * kRadToDeg, r.sigma[4] * kRadToDeg,
        r.sigma[5] * kRadToDeg);
  }
  return 0;
}

std::vector<std::string> globSorted(const std::string& pattern) {
  std::vector<std::string> out;
  glob_t g{};
  if (::glob(pattern.c_str(), 0, nullptr, &g) == 0) {
    for (std::size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  }
  globfree(&g);
  std::sort(out.begin(), out.end());
  return out;
}

json cameraJson(const calib::PinholeCamera& c) {
  return {{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}, {"dist", c.dist}};
}

int runPairs(const CalibrateArgs& a, const calib::BoardSpec& board) {
  const std::vector<std::string> files[2] = {globSorted(a.left), globSorted(a.right)};
  if (files[0].empty()) return fail("--left '" + a.left + "': no files match");
  if (files[0].size() != files[1].size())
    return fail("--left matches " + std::to_string(files[0].size()) + " files, --right " +
                std::to_string(files[1].size()) + ": pairs are taken in name order, one each");
  std::vector<std::array<calib::BoardCorners, 2>> pairs;
  int width = 0, height = 0;
  std::string firstFile;  // the image that set width x height
  for (std::size_t i = 0; i < files[0].size(); ++i) {
    std::array<calib::BoardCorners, 2> pr;
    for (int c = 0; c < 2; ++c) {
      const std::string& f = files[c][i];
      const cv::Mat img = cv::imread(f, cv::IMREAD_GRAYSCALE);
      if (img.empty()) return fail(f + ": not an image OpenCV can read");
      if (width == 0) {
        width = img.cols;
        height = img.rows;
        firstFile = f;
      } else if (img.cols != width || img.rows != height) {
        std::string why = f;
        why += " is " + std::to_string(img.cols) + "x" + std::to_string(img.rows);
        why += " but " + firstFile + " is " + std::to_string(width) + "x" + std::to_string(height);
        why += ": every image of a pair set must be one size";
        return fail(why);
      }
      const auto d =
          calib::detectBoard(board, {img.data, img.cols, img.rows, static_cast<int>(img.step)});
      if (d.status == calib::DetectStatus::Found) pr[static_cast<std::size_t>(c)] = d.corners;
    }
    calib::agreeChessboardOrder(board, pr[0], pr[1]);
    pairs.push_back(pr);
  }
  const calib::StereoPairResult r = calib::calibrateStereoPair(board, pairs, width, height);
  if (!r.ok) return fail(r.message);
  json j = {{"rms_px", r.rmsPx},
            {"views_used", r.viewsUsed},
            {"left", cameraJson(r.left)},
            {"right", cameraJson(r.right)},
            {"R",
             {r.R(0, 0), r.R(0, 1), r.R(0, 2), r.R(1, 0), r.R(1, 1), r.R(1, 2), r.R(2, 0),
              r.R(2, 1), r.R(2, 2)}},
            {"T_mm", {r.T_mm.x(), r.T_mm.y(), r.T_mm.z()}}};
  if (auto s = firmware::writeFileAtomically(a.out, j.dump(2) + "\n"); !s.ok())
    return fail(s.error().message);
  if (!a.quiet)
    std::printf("nasion calibrate: %s: %d pairs used, RMS %.3f px, baseline %.2f mm\n",
                a.out.c_str(), r.viewsUsed, r.rmsPx, r.T_mm.norm());
  return 0;
}

}  // namespace

Run addCalibrate(CLI::App& cmd) {
  auto a = std::make_shared<CalibrateArgs>();
  cmd.footer(
      "A session of a board moved through both Kinects' views (master.mkv, subordinate.mkv):\n"
      "ref_T_sub into rig.json, from each device's factory intrinsics. Or, with --left and\n"
      "--right, a stereo pair of ordinary cameras from image pairs (OpenCV's model).");
  cmd.add_option("SESSION_DIR", a->session, "the calibration session")->type_name("DIR");
  cmd.add_option("--board", a->board,
                 "chessboard:COLSxROWS:SQUARE_MM (inner corners) or "
                 "charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT] (squares)")
      ->required()
      ->type_name("SPEC");
  cmd.add_option("--out", a->out, "rig.json (session) or the stereo JSON (image pairs)")
      ->required()
      ->type_name("FILE");
  cmd.add_option("--report", a->report, "also write the report (JSON)")->type_name("FILE");
  cmd.add_option("--every", a->every, "examine every N-th synchronous pair")
      ->type_name("N")
      ->check(CLI::Range(1, 1000));
  cmd.add_option("--left", a->left, "left images (quoted glob, sorted by name)")->type_name("GLOB");
  cmd.add_option("--right", a->right, "right images, paired with --left in order")
      ->type_name("GLOB");
  cmd.add_flag("--quiet", a->quiet, "no summary line");
  return [a] {
    auto board = calib::parseBoardSpec(a->board);
    if (!board.ok()) return usageError("calibrate", "--board: " + board.error().message);
    const bool pairs = !a->left.empty() || !a->right.empty();
    if (pairs && (a->left.empty() || a->right.empty() || !a->session.empty()))
      return usageError("calibrate", "image pairs need --left and --right, and no SESSION_DIR");
    if (!pairs && a->session.empty())
      return usageError("calibrate", "give SESSION_DIR, or --left and --right");
    return pairs ? runPairs(*a, board.value()) : runSession(*a, board.value());
  };
}

}  // namespace nasion::cli
