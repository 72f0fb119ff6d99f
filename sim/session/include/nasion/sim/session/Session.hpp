// The synthetic Azure Kinect rig and session writer behind `nasion synth`.
//
// Scene (sim/README.md): two virtual Azure Kinects mounted coplanar,
// 355 mm apart horizontally, master = left = S_ref, each with a real device's depth-to-color
// geometry and lens model (the calibration of a retail unit, embedded in the library) and that
// calibration attached to its recording; a textured subject (sim/subject) moving along a motion
// preset in front of a wall; a sensor model for depth and color. Output: one session directory.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nasion/hal/camera/Camera.hpp"
#include "nasion/sim/raster/Raster.hpp"
#include "nasion/sim/raster/Shade.hpp"
#include "nasion/sim/scene/Motion.hpp"
#include "nasion/sim/scene/Rig.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/Rig.hpp"

namespace nasion::sim {

// Every realism parameter, with its default (sources in the README).
struct SensorOptions {
  // Depth (time of flight).
  double depthNoiseAMm = 0.5;  // sigma(z) = a + b (z / 1 m)^2
  double depthNoiseBMm = 0.5;
  double depthSkinBiasMm = 2.0;        // systematic offset on skin and hair (subsurface scattering)
  double depthMaxIncidenceDeg = 80.0;  // invalid beyond this angle between ray and surface normal
  double flyingJumpMm = 30.0;          // a depth edge: neighbours differing by more than this
  double flyingProbability = 0.5;      // chance an edge pixel is a mixed (flying) pixel
  double depthMinMm = 500.0;           // NFOV unbinned operating range
  double depthMaxMm = 3860.0;
  // Color.
  double colorReadNoise = 1.5;   // DN (8-bit), sigma of the signal-independent noise
  double colorShotNoise = 0.04;  // DN per DN of signal: sigma^2 = read^2 + shot * I
  double exposure = 1.0;         // gain on the rendered radiance
  int jpegQuality = 90;
  double motionBlurMs = 0.0;  // exposure time integrated over (0: off)
};

struct Occlusion {
  double startS = 0, durationS = 0;
  enum class Kind : std::uint8_t { Hand, Operator } kind = Kind::Hand;
};

struct DropWindow {
  int device = 1;  // 0 master, 1 subordinate
  double startS = 0, durationS = 0;
};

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

// The renderer of one device, exposed for tests and the benchmark.
class DeviceRenderer {
 public:
  DeviceRenderer(const Rig& rig, int device, const SessionOptions& o, const Subject& subject);
  ~DeviceRenderer();
  DeviceRenderer(const DeviceRenderer&) = delete;
  DeviceRenderer& operator=(const DeviceRenderer&) = delete;

  // The head's and the torso's pose (ref_T_head, ref_T_torso) at session time t (s).
  using PoseAt = std::function<void(double t, core::Se3& ref_T_head, core::Se3& ref_T_torso)>;
  // Renders the frame at session time tS (s); noise is seeded by (seed, device, frame); motion
  // blur samples poseAt around tS. Results stay valid until the next call.
  void render(double tS, std::int64_t frame, const PoseAt& poseAt);
  const std::uint8_t* colorRgb() const noexcept;  // width x height x 3
  const std::uint16_t* depthMm() const noexcept;  // 640 x 576
  const std::uint16_t* ir() const noexcept;
  const core::Intrinsics& colorIntrinsics() const noexcept;
  const core::Intrinsics& depthIntrinsics() const noexcept;
  // The color camera's G-buffer of the last render (before noise), for tests.
  const Rasterizer& colorRaster() const noexcept;
  const Rasterizer& depthRaster() const noexcept;
  // S_ref -> this device's color camera.
  const core::Se3& color_T_ref() const noexcept;
  const core::Se3& depth_T_ref() const noexcept;

  struct Impl;

 private:
  Impl* m_impl;
};

}  // namespace nasion::sim
