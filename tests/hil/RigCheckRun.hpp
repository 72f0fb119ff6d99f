// The rig check over a rendered session whose subordinate is bumped at bumpS: the session
// tracked through the real playback, pairing, ROI decode and fused tracker with the rig check on,
// and what it flagged before and after the bump. For hil.rig_check and rig_check_figures.
#pragma once

#include <algorithm>
#include <cstdio>
#include <string>

#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::test {

struct RigCheckFigures {
  bool ok = false;
  std::string error;
  int framesBefore = 0, validBefore = 0, flaggedBefore = 0, framesAfter = 0, validFlagged = 0;
  double firstFlagS = -1;                    // after the bump (-1: never)
  double lastMm = -1, lastDeg = -1;          // the check's figure at the end
  double maxBeforeMm = 0, maxBeforeDeg = 0;  // before the bump
};

// `model`: the PHM to track with (the session's own when null).
inline RigCheckFigures trackRigCheck(const std::string& dir, const phm::HeadModel* model,
                                     const track::RigCheckConfig& check, double bumpS,
                                     landmarks::Detector& detector) {
  RigCheckFigures f;
  firmware::SessionOptions o;
  auto session = firmware::Session::open(dir, o);
  if (!session.ok()) {
    f.error = session.error().message;
    return f;
  }
  auto views = firmware::rigViews(*session);
  if (!views.ok()) {
    f.error = views.error().message;
    return f;
  }
  track::TrackerConfig tc;
  tc.rigCheck = check;
  tc.rigCheck.enabled = true;
  firmware::TrackStage stage(tc, *views, model ? *model : *session->phm, detector);
  hal::PairingConfig pc;
  pc.subordinateDelayUs = session->subordinateConfig().subordinateDelayOffMasterUs;
  hal::SourcePairer pairer(*session->recording[0], *session->recording[1], pc);
  hal::CapturePair pair;
  std::int64_t t0 = -1;
  while (pairer.next(pair)) {
    if (pair.alone()) continue;
    const std::int64_t t = pair.master.capture.deviceTimestampUs;
    if (t0 < 0) t0 = t;
    const double s = static_cast<double>(t - t0) * 1e-6;
    const auto r = stage.process(&pair.master.capture, &pair.subordinate.capture);
    const bool flagged = (r.degraded & track::kCalibrationSuspect) != 0;
    if (s < bumpS) {
      ++f.framesBefore;
      f.validBefore += r.valid ? 1 : 0;
      f.flaggedBefore += flagged ? 1 : 0;
      f.maxBeforeMm = std::max(f.maxBeforeMm, r.rig.displacementMm);
      f.maxBeforeDeg = std::max(f.maxBeforeDeg, r.rig.rotationDeg);
    } else {
      ++f.framesAfter;
      if (flagged && f.firstFlagS < 0) f.firstFlagS = s - bumpS;
      if (flagged && r.valid) ++f.validFlagged;
    }
    f.lastMm = r.rig.displacementMm;
    f.lastDeg = r.rig.rotationDeg;
  }
  f.ok = true;
  return f;
}

}  // namespace nasion::test
