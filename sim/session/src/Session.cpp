#include "nasion/sim/session/Session.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "Recordings.hpp"
#include "Reference.hpp"
#include "nasion/hal/camera/TriggerTrack.hpp"
#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/hal/camera/mkv/MkvWriter.hpp"
#include "nasion/sim/scene/Rig.hpp"
#include "nasion/sim/session/Device.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
#include "nasion/tracking/core/Random.hpp"

namespace nasion::sim {

namespace {

using core::makeError;
using core::Se3;

// session.json: every option the session was made with.
std::string sessionJson(const SessionOptions& o, const Rig& rig, std::int64_t frames) {
  std::ostringstream s;
  s.precision(10);
  s << "{\n  \"generator\": \"nasion synth\",\n  \"format\": 1,\n"
    << "  \"preset\": \"" << toString(o.preset) << "\",\n  \"subject\": " << o.subject
    << ",\n  \"seed\": " << o.seed << ",\n  \"color\": \"" << core::toString(o.color)
    << "\",\n  \"depth\": \"NFOV_UNBINNED\",\n  \"fps\": 30,\n  \"frames\": " << frames
    << ",\n  \"distance_mm\": " << o.distanceMm << ",\n  \"wall_mm\": " << o.wallMm
    << ",\n  \"subordinate_delay_us\": " << kSubordinateDelayUs << ",\n  \"serials\": [\""
    << rig.serial[0] << "\", \"" << rig.serial[1] << "\"],\n"
    << "  \"sensor\": {\"depth_noise_a_mm\": " << o.sensor.depthNoiseAMm
    << ", \"depth_noise_b_mm\": " << o.sensor.depthNoiseBMm
    << ", \"depth_skin_bias_mm\": " << o.sensor.depthSkinBiasMm
    << ", \"depth_max_incidence_deg\": " << o.sensor.depthMaxIncidenceDeg
    << ", \"flying_jump_mm\": " << o.sensor.flyingJumpMm
    << ", \"flying_probability\": " << o.sensor.flyingProbability
    << ", \"depth_min_mm\": " << o.sensor.depthMinMm
    << ", \"depth_max_mm\": " << o.sensor.depthMaxMm
    << ", \"color_read_noise\": " << o.sensor.colorReadNoise
    << ", \"color_shot_noise\": " << o.sensor.colorShotNoise
    << ", \"exposure\": " << o.sensor.exposure << ", \"jpeg_quality\": " << o.sensor.jpegQuality
    << ", \"motion_blur_ms\": " << o.sensor.motionBlurMs << "},\n  \"occlusions\": [";
  for (std::size_t i = 0; i < o.occlusions.size(); ++i) {
    const auto& oc = o.occlusions[i];
    s << (i ? ", " : "") << "{\"start_s\": " << oc.startS << ", \"duration_s\": " << oc.durationS
      << ", \"kind\": \"" << (oc.kind == Occlusion::Kind::Hand ? "hand" : "operator") << "\"}";
  }
  s << "],\n  \"drops\": [";
  for (std::size_t i = 0; i < o.drops.size(); ++i) {
    const auto& d = o.drops[i];
    s << (i ? ", " : "") << "{\"device\": \"" << (d.device == 0 ? "master" : "subordinate")
      << "\", \"start_s\": " << d.startS << ", \"duration_s\": " << d.durationS << "}";
  }
  s << "],\n  \"random_drop_probability\": " << o.randomDropProbability << ",\n  \"triggers_s\": [";
  for (std::size_t i = 0; i < o.triggerTimesS.size(); ++i)
    s << (i ? ", " : "") << o.triggerTimesS[i];
  s << "],\n  \"reference\": " << (o.reference ? "true" : "false");
  if (o.rigBump) {
    const Se3& b = o.rigBump->sub_T_bumped;
    s << ",\n  \"rig_bump\": {\"at_s\": " << o.rigBump->atS << ", \"sub_T_bumped\": {\"q_wxyz\": ["
      << b.rotation().w() << ", " << b.rotation().x() << ", " << b.rotation().y() << ", "
      << b.rotation().z() << "], \"t_mm\": [" << b.translation().x() << ", " << b.translation().y()
      << ", " << b.translation().z() << "]}}";
  }
  s << "\n}\n";
  return s.str();
}

core::Status writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  f.close();
  if (!f) return makeError(path + ": cannot write");
  return core::Ok{};
}

core::Status checkSubject(const Subject& s) {
  const std::size_t n = s.positions.size();
  if (n == 0 || s.headWeight.size() != n || s.normals.size() != n || s.albedo.size() != n ||
      s.photoUv.size() != n || s.photoWeight.size() != n)
    return makeError("synthetic head: per-vertex attributes do not match the vertices");
  return core::Ok{};
}

// The simulated TMS pulses: one rising-edge block each on the master's trigger track, written as
// the master's clock passes them.
class TriggerWriter {
 public:
  explicit TriggerWriter(std::vector<double> timesS) : m_timesS(std::move(timesS)) {
    std::sort(m_timesS.begin(), m_timesS.end());
  }
  // Every pulse up to session time tS (s).
  core::Status writeUpTo(double tS, hal::mkv::MkvWriter& master) {
    while (m_next < m_timesS.size() && m_timesS[m_next] <= tS) {
      const auto block = hal::encodeTrigger({static_cast<std::uint32_t>(m_next), 1, 0});
      const std::int64_t tp =
          kFirstTimestampUs + static_cast<std::int64_t>(std::llround(m_timesS[m_next] * 1e6));
      if (auto s = master.writeCustom(0, tp, block); !s.ok()) return s;
      ++m_next;
    }
    return core::Ok{};
  }

 private:
  std::vector<double> m_timesS;
  std::size_t m_next = 0;
};

// One truth.csv row: ref_T_head at the master's device time, and the preset's segment.
void appendTruth(std::string& truth, std::int64_t tUs, std::int64_t frame, const Se3& ref_T_head,
                 const char* segment) {
  core::PoseRow pr;
  pr.tUs = tUs;
  pr.seq = static_cast<std::uint64_t>(frame);
  pr.valid = true;
  std::snprintf(pr.status, sizeof pr.status, "TRUTH");
  pr.ref_T_head = ref_T_head;
  char row[256];
  const std::size_t len = core::formatPoseRow(pr, row, sizeof row);
  truth.append(row, len);
  truth += ',';
  truth += segment;
  truth += '\n';
}

}  // namespace

// Both devices' recordings, as k4arecorder writes them in wired-sync mode; the master carries the
// trigger track.
core::Status openRecordings(const SessionOptions& o, const Rig& rig, Recordings& writer) {
  for (int d = 0; d < 2; ++d) {
    hal::mkv::RecordingSpec spec;
    spec.config.colorResolution = o.color;
    spec.config.syncMode = d == 0 ? hal::WiredSyncMode::Master : hal::WiredSyncMode::Subordinate;
    spec.config.subordinateDelayOffMasterUs = d == 0 ? 0 : kSubordinateDelayUs;
    spec.device = {rig.serial[d], "1.6.110", "1.6.79"};
    spec.calibrationJson = rig.calibrationJson[d];
    if (d == 0) spec.customTracks.push_back({hal::kTriggerTrackName, hal::kTriggerCodecId, {}});
    spec.dateUtc = 1767225600;  // 2026-01-01T00:00:00Z: a fixed date keeps the files reproducible
    spec.uidSeed = core::splitMix64(o.seed * 31 + static_cast<std::uint64_t>(o.subject) * 7 +
                                    static_cast<std::uint64_t>(d) + 1);
    auto w =
        hal::mkv::MkvWriter::create(o.outDir + (d == 0 ? "/master.mkv" : "/subordinate.mkv"), spec);
    if (!w.ok()) return w.error();
    writer[static_cast<std::size_t>(d)] = std::move(w.value());
  }
  return core::Ok{};
}

core::Status writeCapture(const std::uint8_t* rgb, const core::Intrinsics& Kc,
                          const std::uint16_t* depthMm, const std::uint16_t* ir,
                          const core::Intrinsics& Kd, int jpegQuality, std::int64_t tUs,
                          std::int64_t frame, hal::mkv::MkvWriter& writer) {
  const auto jpeg = hal::jpeg::encode(rgb, Kc.width, Kc.height, Kc.width * 3,
                                      hal::jpeg::PixelFormat::Rgb24, jpegQuality, 1);
  hal::Capture c;
  c.color = {jpeg.data(), jpeg.size(), Kc.width, Kc.height, 0, tUs};
  const std::size_t dn = static_cast<std::size_t>(Kd.width) * Kd.height;
  c.depth = {reinterpret_cast<const std::uint8_t*>(depthMm),
             dn * 2,
             Kd.width,
             Kd.height,
             Kd.width * 2,
             tUs};
  c.ir = {
      reinterpret_cast<const std::uint8_t*>(ir), dn * 2, Kd.width, Kd.height, Kd.width * 2, tUs};
  c.deviceTimestampUs = tUs;
  c.sequence = static_cast<std::uint64_t>(frame);
  return writer.writeCapture(c);
}

core::Status writeSession(const SessionOptions& o, const Subject& subject,
                          const std::function<void(const Progress&)>& progress) {
  if (auto v = validate(o); !v.ok()) return v;
  if (auto v = checkSubject(subject); !v.ok()) return v;
  auto rigE = makeRig(o.ref_T_sub);
  if (!rigE.ok()) return rigE.error();
  const Rig& rig = rigE.value();
  std::error_code ec;
  std::filesystem::create_directories(o.outDir, ec);
  if (ec) return makeError(o.outDir + ": cannot create the directory: " + ec.message());

  const Trajectory traj = Trajectory::make(o.preset, o.seed);
  const double duration = o.durationS > 0 ? o.durationS : traj.naturalDurationS();
  const std::int64_t frames = static_cast<std::int64_t>(std::floor(duration * 30.0 + 1e-9));
  const Se3 neutral = neutralPose(o.distanceMm);
  const DeviceRenderer::PoseAt poseAt = [&](double t, Se3& h, Se3& torso) {
    const HeadMotion m = traj.at(t);
    h = applyMotion(neutral, m);
    torso = Se3(core::Quat::Identity(), m.translationMm) * neutral;
  };

  Recordings writer;
  if (auto s = openRecordings(o, rig, writer); !s.ok()) return s;
  DeviceRenderer master(rig, 0, o, subject), sub(rig, 1, o, subject);
  DeviceRenderer* dev[2] = {&master, &sub};
  TriggerWriter triggers(o.triggerTimesS);
  std::string truth = std::string(core::kPoseCsvHeader) + ",segment\n";
  bool bumped = false;
  for (std::int64_t k = 0; k < frames; ++k) {
    const std::int64_t tm = frameTimestampUs(k);
    const double tS = static_cast<double>(tm - kFirstTimestampUs) * 1e-6;
    if (auto s = triggers.writeUpTo(tS, *writer[0]); !s.ok()) return s;
    if (o.rigBump && !bumped && tS >= o.rigBump->atS) {
      sub.moveTo(rig.calibration.ref_T_sub * o.rigBump->sub_T_bumped);
      bumped = true;
    }
    for (std::size_t d = 0; d < 2; ++d) {
      const std::int64_t td = tm + (d == 0 ? 0 : kSubordinateDelayUs);
      const double t = static_cast<double>(td - kFirstTimestampUs) * 1e-6;
      if (dropped(o.drops, o.randomDropProbability, o.seed, static_cast<int>(d), t, k)) continue;
      dev[d]->render(t, k, poseAt);
      if (auto s = writeCapture(dev[d]->colorRgb(), dev[d]->colorIntrinsics(), dev[d]->depthMm(),
                                dev[d]->ir(), dev[d]->depthIntrinsics(), o.sensor.jpegQuality, td,
                                k, *writer[d]);
          !s.ok())
        return s;
    }
    Se3 h, torso;
    poseAt(tS, h, torso);
    appendTruth(truth, tm, k, h, traj.segmentAt(tS));
    if (progress) progress({k + 1, frames});
  }
  for (auto& w : writer) {
    if (auto s = w->close(); !s.ok()) return s;
  }
  if (auto s = writeText(o.outDir + "/truth.csv", truth); !s.ok()) return s;
  if (auto s = core::saveRig(rig.calibration, o.outDir + "/rig.json"); !s.ok()) return s;
  if (auto s = writeText(o.outDir + "/session.json", sessionJson(o, rig, frames)); !s.ok())
    return s;
  if (o.reference) {
    if (auto s = writeText(o.outDir + "/reference.csv", referenceCsv(o, duration, poseAt)); !s.ok())
      return s;
  }
  return phm::savePhm(subject.model, o.outDir + "/subject.phm");
}

}  // namespace nasion::sim
