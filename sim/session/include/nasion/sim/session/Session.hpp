// A synthetic session: every option of `nasion synth`, and the writer of its directory
// (sim/README.md): the two devices' Azure Kinect recordings, truth.csv, rig.json, session.json,
// optionally reference.csv, and subject.phm.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "nasion/sim/scene/Motion.hpp"
#include "nasion/sim/scene/Rig.hpp"  // the devices' timing: truth.csv's timestamps
#include "nasion/sim/scene/Scene.hpp"
#include "nasion/sim/sensor/Sensor.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::sim {

struct SessionOptions {
  std::string outDir;
  Preset preset = Preset::Protocol;
  int subject = 0;
  std::uint64_t seed = 1;
  core::ColorResolution color = core::ColorResolution::R1080p;
  double distanceMm = 700.0;  // S_ref z of the nasion in the neutral pose
  double durationS = 0.0;     // 0: the preset's natural length
  double wallMm = 1600.0;     // the wall behind the subject (S_ref z)
  SensorOptions sensor;
  std::vector<Occlusion> occlusions;
  std::vector<DropWindow> drops;
  double randomDropProbability = 0.0;  // per subordinate frame
  std::vector<double> triggerTimesS;   // simulated TMS pulses (s from the start)
  bool reference = false;              // also write reference.csv (NDI-like marker tracker)
  double referenceClockOffsetMs = 1234.5;
  double referenceNoiseMm = 0.25;  // NDI Polaris Vicra volumetric accuracy, RMS
  double referenceNoiseDeg = 0.1;
  double referenceRateHz = 20.0;
  double referenceDropProbability = 0.00672;  // the study's NDI failure rate (0.672 %)
  // The subordinate's pose (--subordinate-pose); none: the default rig (sim/scene/Rig.hpp).
  std::optional<core::Se3> ref_T_sub;
  // The cart bumped (--rig-bump): from session time atS on, the subordinate is where
  // ref_T_sub * sub_T_bumped puts it (sub_T_bumped in its color frame), while rig.json keeps the
  // rig it was calibrated as.
  struct RigBump {
    double atS = 0;
    core::Se3 sub_T_bumped;
  };
  std::optional<RigBump> rigBump;
};

// Checks ranges; the error names the option.
core::Status validate(const SessionOptions& o);

struct Progress {
  std::int64_t frame = 0, frames = 0;
};

// Renders and writes master.mkv, subordinate.mkv, truth.csv, rig.json, session.json, when asked
// reference.csv, and last subject.phm (its presence marks a complete session) into o.outDir
// (created if missing). Deterministic in (o, subject).
core::Status writeSession(const SessionOptions& o, const Subject& subject,
                          const std::function<void(const Progress&)>& progress = {});

}  // namespace nasion::sim
