// Enrollment of a face-scan session (`nasion enroll SESSION_DIR --out FILE.phm`): reads only
// master.mkv, subordinate.mkv and rig.json; per synchronous pair, the 68 landmarks in both colour
// images (BlazeFace / HOG to find the face, then dlib's shape predictor at full resolution),
// triangulated through the exact lens models, and both depth cameras' points around the face, in
// S_ref; then tracking/enroll (enrollFromFrames) makes the PHM. Refusals (too short, one camera
// missing, no face, too few usable frames, too little turn or coverage) say what is missing.
#pragma once

#include <cstdint>
#include <string>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/enroll/Enroll.hpp"

namespace nasion::firmware {

struct EnrollSessionOptions {
  std::string priorDir;   // the MakeHuman head (assets/makehuman-head)
  std::string subjectId;  // empty: the session directory's name
  std::string rigPath;    // empty: SESSION_DIR/rig.json
  int every = 2;          // every N-th synchronous pair is measured
  enroll::EnrollOptions enroll;
};

struct EnrollSessionResult {
  enroll::EnrollResult result;
  std::size_t pairs = 0;          // synchronous pairs in the recordings
  std::size_t measured = 0;       // of them, the ones measured (every N-th)
  std::size_t withLandmarks = 0;  // measured pairs whose landmarks triangulated within the gate
  double measureSeconds = 0, fitSeconds = 0;
};

core::Expected<EnrollSessionResult> enrollSession(const std::string& dir,
                                                  const EnrollSessionOptions& options);

// The report (JSON): frames, rejections by reason, skin bias, registration and template RMS,
// range of motion, fit and face residuals, coverage, landmark residuals, times.
std::string enrollReportJson(const EnrollSessionResult& r);
// A one-paragraph summary for stdout.
std::string enrollSummary(const EnrollSessionResult& r);

}  // namespace nasion::firmware
