// Offline tracking of a session directory, shared by `nasion track` and the benchmarks.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "nasion/hal/camera/CapturePairer.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/track/Tracker.hpp"

namespace nasion::cli {

struct TrackSessionOptions {
  std::string sessionDir;
  std::string phmPath;  // empty: SESSION_DIR/subject.phm
  std::string rigPath;  // empty: SESSION_DIR/rig.json
  track::TrackerConfig config;
  bool blazeFace = true;  // acquire with BlazeFace first (as the appliance); false: dlib HOG only
  // Called after each pair (benchmarks): the result, with its stage times.
  std::function<void(const track::TrackResult&, double decodeMs)> onFrame;
};

struct TrackSummary {
  // pairs: rows tracked (every pair the pairer formed, and every master alone).
  std::uint64_t pairs = 0, valid = 0, unpaired = 0, corrupt = 0;
  hal::PairingCounters pairing;  // what the pairing formed and skipped
  double trackMsP50 = 0, trackMsP99 = 0, decodeMsP50 = 0, decodeMsP99 = 0, totalMsP50 = 0,
         totalMsP99 = 0;
};

// Writes the Pose CSV text (header and one row per pair) into csv.
core::Status trackSession(const TrackSessionOptions& o, std::string& csv, TrackSummary* summary);

}  // namespace nasion::cli
