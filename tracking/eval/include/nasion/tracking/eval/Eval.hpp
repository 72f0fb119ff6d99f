// The study's evaluation (docs/architecture.md, section 1): per sequence, translation RMSD (mm) and
// rotation RMSD (deg) of the estimated ref_T_head against a reference, the failure rate (% of
// frames without a valid pose), and a per-DoF breakdown (the reference's `segment` column:
// sway, surge, heave, roll, pitch, yaw, ...).
//
// A reference in another frame and on another clock (an optical marker tracker) is aligned first,
// as the study did: in time by maximising the cross-correlation of the two angular-speed signals,
// then in space by the two rigid transforms that minimise the trajectory difference
//   est_T(t) ~ ref_T_other * other_T_marker(t + dt) * marker_T_head,
// with a grid search over dt around the correlation peak.
#pragma once

#include <string>
#include <vector>

#include "nasion/tracking/core/PoseCsv.hpp"

namespace nasion::eval {

struct Sample {
  std::int64_t tUs = 0;
  bool valid = false;
  core::Se3 pose;
  std::string segment;  // from the reference's segment column, if any
};

struct Errors {
  std::size_t frames = 0, valid = 0;
  double translationRmsdMm = 0, rotationRmsdDeg = 0;
  double failureRatePct = 0;
};

struct DofErrors {
  std::string segment;
  Errors errors;
};

struct Alignment {
  bool applied = false;
  double timeOffsetMs = 0;  // added to the estimate's time to find the reference sample
  core::Se3 est_T_ref;      // the reference's frame in the estimate's
  core::Se3 marker_T_head;  // the estimate's body in the reference's body frame
};

struct Report {
  Errors overall;
  std::vector<DofErrors> perDof;
  Alignment alignment;
  std::vector<double> translationErrorMm, rotationErrorDeg;  // per matched valid frame
  std::vector<std::int64_t> errorTimesUs;
};

// Reads a Pose CSV with an optional `segment` column (after the standard ones).
core::Expected<std::vector<Sample>> loadSamples(const std::string& path);

// Estimate vs reference on the same clock and frame: matched by equal t_us (within toleranceUs).
Report compare(const std::vector<Sample>& est, const std::vector<Sample>& ref,
               std::int64_t toleranceUs = 2000);
// The same after aligning the reference in time and space (see above); maxOffsetMs bounds dt.
// Refused (an error saying why) when the estimate spans more than kMaxAlignSpanS (its 10 ms grid
// is sized from the span), or when fewer than kMinAlignPairs valid estimates find a reference
// pose at every offset searched: there is then nothing to align, and no figure to report.
core::Expected<Report> compareAligned(const std::vector<Sample>& est,
                                      const std::vector<Sample>& ref, double maxOffsetMs = 3000);
inline constexpr double kMaxAlignSpanS = 4 * 3600;  // 1.44 M grid points, 11.5 MB per signal
inline constexpr std::size_t kMinAlignPairs = 10;

}  // namespace nasion::eval
