// A synthetic calibration session (`nasion synth --preset calibration`): a printed board on a
// rigid white plate moved by hand through the field of view both Kinects share, rendered through
// each device's own color and depth lens models (the board's pattern evaluated exactly at each
// pixel's viewing ray, 4 x 4 samples per pixel) and the sensor model (color noise, MJPEG; depth
// noise, flying pixels, incidence), in front of the wall. Writes master.mkv, subordinate.mkv,
// rig.json (the true rig), truth.csv (ref_T_board of every master capture, segment "board") and
// session.json. No subject.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "nasion/sim/session/Session.hpp"
#include "nasion/tracking/calib/Board.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::sim {

struct CalibrationSessionOptions {
  SessionOptions session;  // outDir, seed, color, durationS (0: 12 s), sensor, ref_T_sub
  calib::BoardSpec board;
  double plateMarginMm = 20.0;  // white plate beyond the printed squares
};

inline constexpr double kCalibrationDurationS = 12.0;

// The hand's motion: ref_T_board at session time tS (s), the board's centre 0.55..1.05 m from
// the rig between the cameras, tilted up to about 30 deg, seeded sums of slow sinusoids.
core::Se3 calibrationBoardPose(const calib::BoardSpec& board, std::uint64_t seed, double tS);

// One camera's view of the plate (any lens model core::Intrinsics describes, e.g. OpenCV's
// k1, k2, p1, p2, k3), 8-bit gray with the sensor's color noise from stream `seed`, K.width x
// K.height. For the image-pair calibration's tests.
std::vector<std::uint8_t> renderBoardImage(const core::Intrinsics& K, const core::Se3& cam_T_board,
                                           const calib::BoardSpec& board, double plateMarginMm,
                                           const SensorOptions& sensor, std::uint64_t seed);

core::Status writeCalibrationSession(const CalibrationSessionOptions& o,
                                     const std::function<void(const Progress&)>& progress = {});

}  // namespace nasion::sim
