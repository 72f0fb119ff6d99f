// A recorded session directory (ARCHITECTURE.md, section 5): master.mkv, subordinate.mkv,
// rig.json, and optionally subject.phm and truth.csv. Session::open reads what its caller needs
// (the rig, the two recordings as playback sources with their device calibrations, the PHM, the
// ground truth); every error names the file. Used by `nasion track`, `nasion run --replay`, the
// benchmarks and the hil tests.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Rig.hpp"
#include "nasion/tracking/eval/Eval.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::firmware {

// The files of a session directory by their standard names (DIR/master.mkv, ...).
struct SessionPaths {
  std::string dir, master, subordinate, rig, phm, truth;
  static SessionPaths in(const std::string& dir);
};

// Whether a file is read: not at all, when it exists, or always (missing is an error).
enum class Load : std::uint8_t { Skip, IfPresent, Required };

struct SessionOptions {
  std::string rigPath;  // empty: DIR/rig.json
  std::string phmPath;  // empty: DIR/subject.phm
  // master.mkv and subordinate.mkv as playback sources (with their calibration attachments);
  // false for work on poses alone (a benchmark's cached subjects whose recordings were removed).
  bool recordings = true;
  std::size_t poolDepth = 8;  // capture buffers per recording
  Load phm = Load::Required;
  Load truth = Load::IfPresent;
};

struct Session {
  SessionPaths paths;  // with the rig and PHM as given in SessionOptions
  core::RigCalibration rig;
  // [0] master, [1] subordinate: the playback sources and their devices' calibrations (empty and
  // default when the recordings were not opened).
  std::unique_ptr<hal::RecordedSource> recording[2];
  core::DeviceCalibration calibration[2];
  std::optional<phm::HeadModel> phm;
  std::optional<std::vector<eval::Sample>> truth;  // ground truth by master device time (Pose CSV)

  static core::Expected<Session> open(const std::string& dir, const SessionOptions& options = {});

  // The master's recorded mode (fps, color resolution, depth mode, sync delays); needs the
  // recordings.
  const hal::DeviceConfig& masterConfig() const { return recording[0]->info().config; }
  const hal::DeviceConfig& subordinateConfig() const { return recording[1]->info().config; }
};

}  // namespace nasion::firmware
