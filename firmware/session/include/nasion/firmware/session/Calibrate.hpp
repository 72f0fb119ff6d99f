// Calibration of a session's rig (`nasion calibrate SESSION_DIR`): the board found in the
// color images of every N-th synchronous capture pair of master.mkv and subordinate.mkv,
// ref_T_sub solved by tracking/calib with each device's factory intrinsics (the calibration
// attachment), the rig with the recordings' serials, and the report (JSON).
#pragma once

#include <string>

#include "nasion/tracking/calib/DepthScale.hpp"
#include "nasion/tracking/calib/RigCalib.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Rig.hpp"

namespace nasion::firmware {

struct CalibrateSessionOptions {
  int every = 5;  // examine every N-th synchronous pair
  calib::RigCalibOptions solver;
  // Refuse when the depth cameras measure the board more than 3 % off SPEC's size (a wrong
  // square size; calib/DepthScale.hpp). false: report it only.
  bool checkScale = true;
};

struct SessionCalibration {
  calib::RigCalibResult result;
  core::RigCalibration rig;   // when ok(): ref_T_sub, serials and color_T_depth of the recordings
  int pairs = 0;              // synchronous pairs in the recordings
  int examined = 0;           // of which examined (every N-th)
  int found[2] = {0, 0};      // views with the board, master and subordinate
  int mismatches = 0;         // views with a board other than SPEC
  calib::ScaleVerdict scale;  // the board's size in SPEC against the depth cameras
  std::string refusal;        // why there is no rig (empty when ok())
  bool ok() const noexcept { return refusal.empty(); }
};

// An error only for bad input (a recording that does not open, no calibration attachment, no
// MJPEG color); a refusal (too few views, degenerate coverage, another board) is a result.
core::Expected<SessionCalibration> calibrateSession(const std::string& dir,
                                                    const calib::BoardSpec& board,
                                                    const CalibrateSessionOptions& o = {});

// The report: views found / used / rejected and why, RMS and per-view RMS, coverage, sigma.
std::string calibrationReport(const SessionCalibration& c, const calib::BoardSpec& board,
                              const std::string& dir);

// Writes through a temporary file beside path and a rename: a reader never sees a partial file.
core::Status writeFileAtomically(const std::string& path, const std::string& text);

}  // namespace nasion::firmware
