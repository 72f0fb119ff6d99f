// nasion inspect FILE [--json]: describes an Azure Kinect recording (.mkv) or a device
// calibration (calibration.json). JSON keys are stable; see firmware/cli/README.md.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "Commands.hpp"
#include "nasion/hal/camera/mkv/K4aFormat.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/tracking/core/Calibration.hpp"

namespace nasion::cli {

namespace {

using nlohmann::json;
using namespace nasion::core;  // NOLINT(google-build-using-namespace)

constexpr int kGridStepPx = 8;

// Unprojects a grid over the whole image at 1 m and projects it back.
json modeJson(const char* mode, const Intrinsics& K) {
  long valid = 0, total = 0;
  double maxErr = 0.0;
  for (int v = 0; v < K.height; v += kGridStepPx) {
    for (int u = 0; u < K.width; u += kGridStepPx) {
      ++total;
      Vec3 p;
      Vec2 back;
      if (!unproject(K, Vec2(u, v), 1000.0, p) || !project(K, p, back)) continue;
      ++valid;
      maxErr = std::max(maxErr, (back - Vec2(u, v)).norm());
    }
  }
  return {{"mode", mode},
          {"width", K.width},
          {"height", K.height},
          {"fx", K.fx},
          {"fy", K.fy},
          {"cx", K.cx},
          {"cy", K.cy},
          {"k", {K.k1, K.k2, K.k3, K.k4, K.k5, K.k6}},
          {"p1", K.p1},
          {"p2", K.p2},
          {"metric_radius", K.metricRadius},
          {"valid_fraction", static_cast<double>(valid) / static_cast<double>(total)},
          {"roundtrip_max_px", maxErr}};
}

json poseJson(const Se3& T) {
  const Quat& q = T.rotation();
  const Vec3& t = T.translation();
  return {{"q_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"t_mm", {t.x(), t.y(), t.z()}}};
}

void printText(const json& doc) {
  std::printf("%s: Azure Kinect calibration, serial %s\n", doc["file"].get<std::string>().c_str(),
              doc["serial"].get<std::string>().c_str());
  const auto& t = doc["color_T_depth"]["t_mm"];
  std::printf("color_T_depth: t = [%.3f %.3f %.3f] mm, rotation %.3f deg\n", t[0].get<double>(),
              t[1].get<double>(), t[2].get<double>(), doc["color_T_depth_angle_deg"].get<double>());
  std::printf("%-6s %-15s %5s %5s %10s %10s %10s %10s %7s %8s %12s\n", "camera", "mode", "w", "h",
              "fx", "fy", "cx", "cy", "radius", "valid%", "roundtrip px");
  for (const char* cam : {"depth", "color"}) {
    for (const auto& m : doc[cam]) {
      std::printf("%-6s %-15s %5d %5d %10.4f %10.4f %10.4f %10.4f %7.3f %8.2f %12.2e\n", cam,
                  m["mode"].get<std::string>().c_str(), m["width"].get<int>(),
                  m["height"].get<int>(), m["fx"].get<double>(), m["fy"].get<double>(),
                  m["cx"].get<double>(), m["cy"].get<double>(), m["metric_radius"].get<double>(),
                  100.0 * m["valid_fraction"].get<double>(), m["roundtrip_max_px"].get<double>());
    }
  }
}

json tracksJson(const hal::mkv::RecordingInfo& rec) {
  namespace mkv = hal::mkv;
  json tracks = json::array();
  for (const auto& t : rec.tracks) {
    json tj = {{"number", t.number},
               {"name", t.name},
               {"codec_id", t.codecId},
               {"type", t.type == mkv::kTrackVideo      ? "video"
                        : t.type == mkv::kTrackSubtitle ? "subtitle"
                                                        : "other"}};
    if (t.type == mkv::kTrackVideo) {
      tj["width"] = t.pixelWidth;
      tj["height"] = t.pixelHeight;
      if (const auto h =
              mkv::decodeBitmapInfoHeader(t.codecPrivate.data(), t.codecPrivate.size())) {
        const char fcc[5] = {static_cast<char>(h->compression & 0xFF),
                             static_cast<char>((h->compression >> 8) & 0xFF),
                             static_cast<char>((h->compression >> 16) & 0xFF),
                             static_cast<char>(h->compression >> 24), 0};
        tj["fourcc"] = fcc;
      }
    }
    tracks.push_back(tj);
  }
  return tracks;
}

// What walking every capture of a recording finds: frame count, depth/IR ranges, events.
struct CaptureStats {
  std::uint64_t captures = 0;
  int dMin = 65536, dMax = -1, iMin = 65536, iMax = -1;
  std::int64_t first = 0, last = 0;
  std::uint64_t imuSamples = 0;
  std::vector<std::uint64_t> customBlocks;  // per custom track
};

void widenRange(const hal::ImageView& v, int& lo, int& hi) {
  if (!v.present()) return;
  const std::uint16_t* p = v.u16();
  for (std::size_t i = 0; i < v.size / 2; ++i) {
    if (p[i] == 0) continue;  // 0 = invalid
    lo = std::min<int>(lo, p[i]);
    hi = std::max<int>(hi, p[i]);
  }
}

CaptureStats walkCaptures(hal::RecordedSource& s) {
  using namespace nasion::hal;  // NOLINT(google-build-using-namespace)
  CaptureStats st;
  st.customBlocks.assign(s.recording().customTracks.size(), 0);
  PooledCapture pc;
  DataEvent events[256];
  for (;;) {
    const ReadStatus r = s.next(pc);
    const std::size_t n = s.drainEvents(events);
    for (std::size_t i = 0; i < n; ++i) {
      if (events[i].track == kImuTrack) {
        ++st.imuSamples;
      } else if (events[i].track >= 0 &&
                 static_cast<std::size_t>(events[i].track) < st.customBlocks.size()) {
        ++st.customBlocks[static_cast<std::size_t>(events[i].track)];
      }
    }
    if (r == ReadStatus::EndOfStream || r == ReadStatus::Failed) break;
    if (r != ReadStatus::Ok) continue;
    if (st.captures == 0) st.first = pc.capture.deviceTimestampUs;
    st.last = pc.capture.deviceTimestampUs;
    ++st.captures;
    widenRange(pc.capture.depth, st.dMin, st.dMax);
    widenRange(pc.capture.ir, st.iMin, st.iMax);
    pc.frame.reset();
  }
  return st;
}

json recordingJson(const std::string& path, const hal::mkv::RecordingInfo& rec,
                   const CaptureStats& st, const hal::SourceCounters& k) {
  const hal::DeviceConfig& c = rec.config;
  json doc = {{"file", path},
              {"kind", "recording"},
              {"tracks", tracksJson(rec)},
              {"color", c.colorEnabled ? json{{"format", hal::toString(c.colorFormat)},
                                              {"resolution", core::toString(c.colorResolution)}}
                                       : json(nullptr)},
              {"depth_mode",
               c.depthEnabled || c.irEnabled ? json(core::toString(c.depthMode)) : json(nullptr)},
              {"depth", c.depthEnabled},
              {"ir", c.irEnabled},
              {"imu", c.imuEnabled},
              {"fps", c.fps},
              {"frame_count", st.captures},
              {"duration_us", st.captures > 0 ? st.last - st.first + hal::framePeriodUs(c.fps) : 0},
              {"serial", rec.device.serial},
              {"color_firmware", rec.device.colorFirmware},
              {"depth_firmware", rec.device.depthFirmware},
              {"sync_mode", hal::toString(c.syncMode)},
              {"depth_delay_us", c.depthDelayOffColorUs},
              {"subordinate_delay_us", c.subordinateDelayOffMasterUs},
              {"start_offset_us", rec.startOffsetUs},
              {"first_timestamp_us", st.first},
              {"imu_samples", st.imuSamples},
              {"corrupt_blocks", k.corruptBlocks},
              {"incomplete_captures", k.incompleteCaptures},
              {"timestamp_gaps", k.timestampGaps},
              {"finalized", rec.segmentSizeKnown}};
  json custom = json::array();
  for (std::size_t i = 0; i < rec.customTracks.size(); ++i) {
    custom.push_back({{"name", rec.customTracks[i].first}, {"blocks", st.customBlocks[i]}});
  }
  doc["custom_tracks"] = custom;
  doc["depth_range_mm"] = st.dMax >= 0 ? json{{"min", st.dMin}, {"max", st.dMax}} : json(nullptr);
  doc["ir_range"] = st.iMax >= 0 ? json{{"min", st.iMin}, {"max", st.iMax}} : json(nullptr);
  return doc;
}

// The calibration attachment in the recording's modes; false when it does not parse.
bool calibrationJson(const std::string& path, const hal::mkv::RecordingInfo& rec, json& out) {
  out = nullptr;
  if (rec.calibrationJson.empty()) return true;
  auto cal = parseK4aCalibration(rec.calibrationJson, path + ":calibration.json");
  if (!cal.ok()) {
    std::fprintf(stderr, "nasion inspect: %s\n", cal.error().message.c_str());
    return false;
  }
  const hal::DeviceConfig& c = rec.config;
  json cj = {{"serial", cal->serial}};
  auto cam = [](const Intrinsics& K) {
    return json{{"fx", K.fx}, {"fy", K.fy},       {"cx", K.cx},
                {"cy", K.cy}, {"width", K.width}, {"height", K.height}};
  };
  if (c.colorEnabled) {
    if (auto K = colorModeIntrinsics(cal->color, c.colorResolution); K.ok()) cj["color"] = cam(*K);
  }
  if (c.depthEnabled || c.irEnabled) {
    if (auto K = depthModeIntrinsics(cal->depth, c.depthMode); K.ok()) cj["depth"] = cam(*K);
  }
  cj["color_T_depth"] = poseJson(cal->color_T_depth());
  out = cj;
  return true;
}

void printRecording(const json& doc, const hal::mkv::RecordingInfo& rec, const CaptureStats& st,
                    const hal::SourceCounters& k) {
  const hal::DeviceConfig& c = rec.config;
  std::printf("%s: Azure Kinect recording%s\n", doc["file"].get<std::string>().c_str(),
              rec.segmentSizeKnown ? "" : " (not finalized: the writer did not finish)");
  for (const auto& t : doc["tracks"]) {
    std::printf("  track %d %-12s %-16s %s", t["number"].get<int>(),
                t["name"].get<std::string>().c_str(), t["codec_id"].get<std::string>().c_str(),
                t["type"].get<std::string>().c_str());
    if (t.contains("width")) {
      std::printf(" %dx%d %s", t["width"].get<int>(), t["height"].get<int>(),
                  t.value("fourcc", std::string("?")).c_str());
    }
    std::printf("\n");
  }
  std::printf(
      "  %s, %d fps, %llu captures, %.3f s; IMU %s (%llu samples)\n",
      c.colorEnabled
          ? (std::string(hal::toString(c.colorFormat)) + " " + core::toString(c.colorResolution))
                .c_str()
          : "no color",
      c.fps, static_cast<unsigned long long>(st.captures), doc["duration_us"].get<double>() / 1e6,
      c.imuEnabled ? "on" : "off", static_cast<unsigned long long>(st.imuSamples));
  if (c.depthEnabled || c.irEnabled) {
    std::printf("  depth mode %s, depth %s, IR %s\n", core::toString(c.depthMode),
                c.depthEnabled ? "on" : "off", c.irEnabled ? "on" : "off");
  }
  std::printf("  serial %s, firmware color %s depth %s\n", rec.device.serial.c_str(),
              rec.device.colorFirmware.c_str(), rec.device.depthFirmware.c_str());
  std::printf("  sync %s, depth delay %lld us, subordinate delay %lld us, start offset %lld us\n",
              hal::toString(c.syncMode), static_cast<long long>(c.depthDelayOffColorUs),
              static_cast<long long>(c.subordinateDelayOffMasterUs),
              static_cast<long long>(rec.startOffsetUs));
  if (doc["calibration"].is_null()) {
    std::printf("  calibration: none\n");
  } else {
    for (const char* cam : {"color", "depth"}) {
      if (!doc["calibration"].contains(cam)) continue;
      const auto& K = doc["calibration"][cam];
      std::printf("  calibration %s: fx %.3f fy %.3f cx %.3f cy %.3f (%dx%d)\n", cam,
                  K["fx"].get<double>(), K["fy"].get<double>(), K["cx"].get<double>(),
                  K["cy"].get<double>(), K["width"].get<int>(), K["height"].get<int>());
    }
  }
  if (st.dMax >= 0) std::printf("  depth valid range %d..%d mm\n", st.dMin, st.dMax);
  if (st.iMax >= 0) std::printf("  IR range %d..%d\n", st.iMin, st.iMax);
  for (const auto& t : doc["custom_tracks"]) {
    std::printf("  custom track %s: %llu blocks\n", t["name"].get<std::string>().c_str(),
                static_cast<unsigned long long>(t["blocks"].get<std::uint64_t>()));
  }
  if (k.corruptBlocks + k.incompleteCaptures + k.timestampGaps > 0) {
    std::printf("  defects: %llu corrupt blocks, %llu incomplete captures, %llu frames missing\n",
                static_cast<unsigned long long>(k.corruptBlocks),
                static_cast<unsigned long long>(k.incompleteCaptures),
                static_cast<unsigned long long>(k.timestampGaps));
  }
}

int inspectRecording(const std::string& path, bool asJson) {
  auto src = hal::RecordedSource::open(
      path, {.poolDepth = 2, .eventCapacity = 4096, .requireCalibration = false});
  if (!src.ok()) {
    std::fprintf(stderr, "nasion inspect: %s\n", src.error().message.c_str());
    return 1;
  }
  hal::RecordedSource& s = **src;
  const CaptureStats st = walkCaptures(s);
  const hal::SourceCounters k = s.counters();
  json doc = recordingJson(path, s.recording(), st, k);
  int rc = calibrationJson(path, s.recording(), doc["calibration"]) ? 0 : 1;
  doc["truncated"] = s.truncated() ? json(s.lastError()) : json(nullptr);
  if (asJson)
    std::printf("%s\n", doc.dump(2).c_str());
  else
    printRecording(doc, s.recording(), st, k);
  if (s.truncated()) {  // described up to the cut, and reported: the file is damaged
    std::fprintf(stderr, "nasion inspect: %s\n", s.lastError().c_str());
    rc = 1;
  }
  return rc;
}

int inspectCalibration(const std::string& path, bool asJson) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "nasion inspect: %s: cannot open\n", path.c_str());
    return 1;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  const auto cal = parseK4aCalibration(ss.str(), path);
  if (!cal.ok()) {
    std::fprintf(stderr, "nasion inspect: %s\n", cal.error().message.c_str());
    return 1;
  }
  json doc = {
      {"file", path},
      {"kind", "calibration"},
      {"serial", cal->serial},
      {"color_T_depth", poseJson(cal->color_T_depth())},
      {"color_T_depth_angle_deg", logSo3(cal->color_T_depth().rotation()).norm() * 180.0 / M_PI},
      {"depth", json::array()},
      {"color", json::array()}};
  for (DepthMode m : kAllDepthModes) {
    const auto K = depthModeIntrinsics(cal->depth, m);
    if (!K.ok()) {
      std::fprintf(stderr, "nasion inspect: %s: %s\n", path.c_str(), K.error().message.c_str());
      return 1;
    }
    doc["depth"].push_back(modeJson(toString(m), *K));
  }
  for (ColorResolution r : kAllColorResolutions) {
    const auto K = colorModeIntrinsics(cal->color, r);
    if (!K.ok()) {
      std::fprintf(stderr, "nasion inspect: %s: %s\n", path.c_str(), K.error().message.c_str());
      return 1;
    }
    doc["color"].push_back(modeJson(toString(r), *K));
  }
  if (asJson) {
    std::printf("%s\n", doc.dump(2).c_str());
  } else {
    printText(doc);
  }
  return 0;
}

}  // namespace

Run addInspect(CLI::App& cmd) {
  struct Args {
    std::string path;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  cmd.footer(
      "FILE.mkv  an Azure Kinect recording: tracks, modes, fps, frame count, duration,\n"
      "          device and sync facts, calibration in the recording's modes, and the\n"
      "          min/max of valid depth and IR values over all frames\n"
      "FILE      an Azure Kinect calibration.json: per-mode intrinsics for every depth mode\n"
      "          and color resolution, with an unproject->project round-trip check\n"
      "JSON keys: firmware/cli/README.md.");
  cmd.add_option("FILE", a->path, "a recording (.mkv) or a calibration.json")->required();
  cmd.add_flag("--json", a->json, "one JSON document instead of text");
  return [a] {
    const std::string& p = a->path;
    if (p.size() > 4 && p.compare(p.size() - 4, 4, ".mkv") == 0)
      return inspectRecording(p, a->json);
    return inspectCalibration(p, a->json);
  };
}

}  // namespace nasion::cli
