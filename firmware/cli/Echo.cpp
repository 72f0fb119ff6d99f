// nasion echo [TOPIC] [--json] [--count N] [--timeout-s T] [--domain D] [--config FILE]
//             [--security DIR [--identity NAME]]
//             [--watch-liveliness]
// Subscribes to the box's topics and prints the samples, like `ros2 topic echo`. Exit code 0
// when N samples arrived, 1 on timeout, 2 on bad usage. JSON keys: comms/README.md.
#include <time.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "Commands.hpp"
#include "nasion/comms/Bus.hpp"
#include "nasion/firmware/InstallPaths.hpp"

namespace nasion::cli {

namespace {

using namespace nasion::comms;  // NOLINT(google-build-using-namespace)

std::int64_t monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void printPose(const char* prefix, const core::Se3& T) {
  const core::Quat& q = T.rotation();
  const core::Vec3& t = T.translation();
  std::printf("%s\"q_wxyz\":[%.9f,%.9f,%.9f,%.9f],\"t_mm\":[%.4f,%.4f,%.4f]", prefix, q.w(), q.x(),
              q.y(), q.z(), t.x(), t.y(), t.z());
}

// A temperature for JSON: null when unknown (NaN is not JSON).
const char* temperature(float c) {
  static thread_local char buf[24];
  if (std::isnan(c)) return "null";
  std::snprintf(buf, sizeof buf, "%.2f", static_cast<double>(c));
  return buf;
}

void printJson(const Sample& s, std::int64_t receiveNs) {
  std::printf("{\"topic\":\"%s\",\"receive_monotonic_ns\":%lld,", topicKey(s.topic),
              static_cast<long long>(receiveNs));
  switch (s.topic) {
    case Topic::HeadPose: {
      const HeadPoseMsg& m = s.pose;
      std::printf(
          "\"seq\":%llu,\"capture_sequence\":%llu,\"device_time_us\":%lld,\"host_monotonic_ns\":%"
          "lld,"
          "\"host_wall_ns\":%lld,\"publish_monotonic_ns\":%lld,\"valid\":%s,\"status\":\"%s\","
          "\"method\":\"%s\"",
          static_cast<unsigned long long>(m.seq),
          static_cast<unsigned long long>(m.captureSequence),
          static_cast<long long>(m.deviceTimeUs), static_cast<long long>(m.hostMonotonicNs),
          static_cast<long long>(m.hostWallNs), static_cast<long long>(m.publishMonotonicNs),
          m.valid ? "true" : "false", toString(m.status), toString(m.method));
      printPose(",", m.ref_T_head);
      std::printf(",\"covariance\":[");
      for (int i = 0; i < 36; ++i) std::printf("%s%.6g", i ? "," : "", m.covariance(i / 6, i % 6));
      std::printf(
          "],\"landmark_rms_px\":%.4f,\"icp_rms_mm\":%.4f,\"inlier_ratio\":%.4f,\"latency_ms\":%."
          "4f}\n",
          m.landmarkRmsPx, m.icpRmsMm, m.inlierRatio, m.latencyMs);
      break;
    }
    case Topic::TriggerEvent: {
      const TriggerEventMsg& m = s.trigger;
      std::printf(
          "\"seq\":%llu,\"kernel_monotonic_ns\":%lld,\"device_time_us\":%lld,\"publish_monotonic_"
          "ns\":%lld,"
          "\"pose_valid\":%s,\"pose_age_ms\":%.4f,\"status\":\"%s\"",
          static_cast<unsigned long long>(m.seq), static_cast<long long>(m.kernelMonotonicNs),
          static_cast<long long>(m.deviceTimeUs), static_cast<long long>(m.publishMonotonicNs),
          m.poseValid ? "true" : "false", m.poseAgeMs, toString(m.status));
      printPose(",", m.ref_T_head);
      std::printf("}\n");
      break;
    }
    case Topic::DeviceStatus: {
      const DeviceStatusMsg& m = s.status;
      std::printf(
          "\"seq\":%llu,\"device_time_us\":%lld,\"publish_monotonic_ns\":%lld,\"state\":\"%s\","
          "\"sync\":\"%s\","
          "\"reason\":\"%s\",\"cpu_percent\":%.2f,\"latency_p50_ms\":%.3f,\"latency_p99_ms\":%.3f,"
          "\"poses_published\":%llu,\"triggers_published\":%llu,\"rig_disagreement_mm\":%.3f,"
          "\"rig_disagreement_deg\":%.4f,\"calibration_suspect\":%s,\"cameras\":[",
          static_cast<unsigned long long>(m.seq), static_cast<long long>(m.deviceTimeUs),
          static_cast<long long>(m.publishMonotonicNs), toString(m.state), toString(m.sync),
          m.reason, m.cpuPercent, m.latencyP50Ms, m.latencyP99Ms,
          static_cast<unsigned long long>(m.posesPublished),
          static_cast<unsigned long long>(m.triggersPublished),
          static_cast<double>(m.rigDisagreementMm), static_cast<double>(m.rigDisagreementDeg),
          m.calibrationSuspect ? "true" : "false");
      for (int i = 0; i < 2; ++i) {
        const CameraStatusMsg& c = m.cameras[i];
        std::printf(
            "%s{\"serial\":\"%s\",\"role\":\"%s\",\"connected\":%s,\"usb_speed_mbps\":%u,\"fps\":%."
            "2f,\"drops\":%llu,\"color_firmware\":\"%s\",\"depth_firmware\":\"%s\","
            "\"sync_jacks_known\":%s,\"sync_in_cable\":%s,\"sync_out_cable\":%s,\"losses\":%u,"
            "\"reopens\":%u,\"temperature_c\":%s}",
            i ? "," : "", c.serial, c.role == CameraRole::Master ? "MASTER" : "SUBORDINATE",
            c.connected ? "true" : "false", c.usbSpeedMbps, c.fps,
            static_cast<unsigned long long>(c.drops), c.colorFirmware, c.depthFirmware,
            c.syncJacksKnown ? "true" : "false", c.syncInCable ? "true" : "false",
            c.syncOutCable ? "true" : "false", c.losses, c.reopens, temperature(c.temperatureC));
      }
      std::printf("]}\n");
      break;
    }
    case Topic::HeadModel: {
      const HeadModelMsg& m = s.model;
      std::printf(
          "\"seq\":%llu,\"device_time_us\":%lld,\"publish_monotonic_ns\":%lld,\"subject_id\":\"%"
          "s\",\"points\":[",
          static_cast<unsigned long long>(m.seq), static_cast<long long>(m.deviceTimeUs),
          static_cast<long long>(m.publishMonotonicNs), m.subjectId);
      for (std::uint32_t i = 0; i < m.pointCount; ++i) {
        std::printf("%s{\"name\":\"%s\",\"p_mm\":[%.4f,%.4f,%.4f]}", i ? "," : "", m.points[i].name,
                    m.points[i].pMm.x(), m.points[i].pMm.y(), m.points[i].pMm.z());
      }
      std::printf("]}\n");
      break;
    }
    case Topic::RosDiagnostics: {
      const RosDiagnosticsSample& d = s.diagnostics;
      std::printf("\"stamp\":{\"sec\":%d,\"nanosec\":%u},\"status\":[", d.sec, d.nanosec);
      for (std::size_t i = 0; i < d.statusCount; ++i) {
        const RosDiagnosticsSample::Status& st = d.status[i];
        std::printf(
            "%s{\"level\":%u,\"name\":\"%s\",\"message\":\"%s\",\"hardware_id\":\"%s\","
            "\"values\":{",
            i ? "," : "", static_cast<unsigned>(st.level), st.name, st.message, st.hardwareId);
        for (std::size_t k = 0; k < st.valueCount; ++k)
          std::printf("%s\"%s\":\"%s\"", k ? "," : "", st.values[k].key, st.values[k].value);
        std::printf("}}");
      }
      std::printf("]}\n");
      break;
    }
    case Topic::RosHeadPose:
    case Topic::RosPulsePose:
    case Topic::RosTf: {
      const RosPoseSample& r = s.ros;
      std::printf("\"stamp\":{\"sec\":%d,\"nanosec\":%u},\"frame_id\":\"%s\",", r.sec, r.nanosec,
                  r.frameId);
      if (s.topic == Topic::RosTf) std::printf("\"child_frame_id\":\"%s\",", r.childFrameId);
      std::printf("\"position_m\":[%.7f,%.7f,%.7f],\"orientation_xyzw\":[%.9f,%.9f,%.9f,%.9f]",
                  r.position[0], r.position[1], r.position[2], r.orientationXyzw[0],
                  r.orientationXyzw[1], r.orientationXyzw[2], r.orientationXyzw[3]);
      if (s.topic == Topic::RosHeadPose) {
        std::printf(",\"covariance\":[");
        for (int i = 0; i < 36; ++i) std::printf("%s%.6g", i ? "," : "", r.covariance[i]);
        std::printf("]");
      }
      std::printf("}\n");
      break;
    }
    case Topic::Command:  // echo does not subscribe to it (not a box topic); for completeness
      std::printf("\"seq\":%llu,\"kind\":\"%s\"}\n", static_cast<unsigned long long>(s.command.seq),
                  toString(s.command.kind));
      break;
  }
}

void printText(const Sample& s) {
  switch (s.topic) {
    case Topic::HeadPose: {
      const HeadPoseMsg& m = s.pose;
      const core::Vec3& t = m.ref_T_head.translation();
      const double angle = core::logSo3(m.ref_T_head.rotation()).norm() * 180.0 / M_PI;
      std::printf(
          "head_pose #%llu %-22s %s t=[%8.2f %8.2f %8.2f] mm rot %6.2f deg latency %.2f ms\n",
          static_cast<unsigned long long>(m.seq), toString(m.status),
          m.valid ? "valid  " : "INVALID", t.x(), t.y(), t.z(), angle, m.latencyMs);
      break;
    }
    case Topic::TriggerEvent:
      std::printf("trigger_event #%llu pose %s age %.2f ms\n",
                  static_cast<unsigned long long>(s.trigger.seq),
                  s.trigger.poseValid ? "valid" : "INVALID", s.trigger.poseAgeMs);
      break;
    case Topic::DeviceStatus:
      std::printf("device_status #%llu state %s sync %s %s\n",
                  static_cast<unsigned long long>(s.status.seq), toString(s.status.state),
                  toString(s.status.sync), s.status.reason);
      break;
    case Topic::HeadModel:
      std::printf("head_model subject %s, %u points\n", s.model.subjectId, s.model.pointCount);
      break;
    default:
      printJson(s, monotonicNs());
      break;
  }
}

volatile std::sig_atomic_t g_stop = 0;  // SIGINT/SIGTERM: end after the samples in hand
void onStopSignal(int) {
  g_stop = 1;
}

struct EchoArgs {
  std::vector<std::string> topicNames;
  bool json = false, watch = false;
  long count = -1;       // -1: until interrupted
  double timeoutS = -1;  // -1: none
  std::uint32_t domain = DdsConfig{}.domainId;
  std::string configFile;
  std::string securityDir, identity = "consumer";
};

int runEcho(const EchoArgs& args) {
  std::vector<Topic> topics;
  for (const std::string& n : args.topicNames) {
    if (n == "all") topics.assign(std::begin(kAllTopics), std::end(kAllTopics));
    for (Topic t : kAllTopics) {
      if (n == topicKey(t)) topics.push_back(t);
    }
  }
  const bool json = args.json, watch = args.watch;
  const long count = args.count;
  const double timeoutS = args.timeoutS;
  DdsConfig config;
  if (const char* uri = std::getenv("CYCLONEDDS_URI")) config.cycloneConfig = uri;
  // On a box: the service's own profile, so that a technician's echo sees what it publishes.
  else if (firmware::installPaths().installed)
    config.cycloneConfig = "file://" + firmware::installPaths().etcDir + "/cyclonedds.xml";
  if (!args.configFile.empty()) config.cycloneConfig = "file://" + args.configFile;
  config.domainId = args.domain;
  config.security.enabled = !args.securityDir.empty();
  config.security.dir = args.securityDir;
  config.security.identity = args.identity;
  if (topics.empty()) topics.push_back(Topic::HeadPose);
  auto sub = Subscriber::create(config, topics);
  if (!sub.ok()) {
    std::fprintf(stderr, "nasion echo: %s\n", sub.error().message.c_str());
    return 1;
  }
  std::vector<Sample> samples(32);
  std::vector<int> alive(topics.size(), 0);
  const std::int64_t start = monotonicNs();
  const std::int64_t deadline =
      timeoutS > 0 ? start + static_cast<std::int64_t>(timeoutS * 1e9) : INT64_MAX;
  long received = 0;
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // one line per sample, even into a pipe
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  while ((count < 0 || received < count) && g_stop == 0) {
    const std::int64_t now = monotonicNs();
    if (now >= deadline) {
      std::fprintf(stderr, "nasion echo: timeout after %.1f s with %ld of %ld samples\n", timeoutS,
                   received, count);
      return 1;
    }
    const std::int64_t wait =
        std::min<std::int64_t>(deadline - now, 50'000'000);  // liveliness polls
    auto n = (*sub)->take(samples, wait);
    if (!n.ok()) {
      std::fprintf(stderr, "nasion echo: %s\n", n.error().message.c_str());
      return 1;
    }
    const std::int64_t at = monotonicNs();
    for (std::size_t i = 0; i < *n && (count < 0 || received < count); ++i, ++received) {
      json ? printJson(samples[i], at) : printText(samples[i]);
    }
    if (watch) {
      for (std::size_t k = 0; k < topics.size(); ++k) {
        const int a = (*sub)->aliveWriters(topics[k]);
        if (a < alive[k]) {
          std::printf(
              "{\"event\":\"writer_lost\",\"topic\":\"%s\",\"alive\":%d,\"monotonic_ns\":%lld}\n",
              topicKey(topics[k]), a, static_cast<long long>(monotonicNs()));
        }
        alive[k] = a;
      }
    }
  }
  return 0;
}

}  // namespace

Run addEcho(CLI::App& cmd) {
  auto a = std::make_shared<EchoArgs>();
  cmd.footer(
      "Subscribes to the box's topics and prints the samples, like `ros2 topic echo`.\n"
      "Exit 0 once --count samples arrived or at SIGINT/SIGTERM; 1 when --timeout-s passes\n"
      "first. JSON keys: comms/README.md.");
  std::vector<std::string> names;
  for (Topic t : kAllTopics) names.emplace_back(topicKey(t));
  names.emplace_back("all");
  cmd.add_option("TOPIC", a->topicNames, "the topics (default head_pose), or all")
      ->default_str("")
      ->check(CLI::IsMember(names));
  cmd.add_flag("--json", a->json, "one JSON object per sample");
  cmd.add_option("--count", a->count, "stop after N samples")
      ->type_name("N")
      ->default_str("")
      ->check(positive());
  cmd.add_option("--timeout-s", a->timeoutS, "give up after T seconds (exit 1)")
      ->type_name("T")
      ->default_str("")
      ->check(positive());
  cmd.add_option("--domain", a->domain, "the DDS domain")->type_name("D")->check(within(0, 232));
  cmd.add_option("--config", a->configFile,
                 "the Cyclone DDS profile (default: CYCLONEDDS_URI, else an installed nasion's "
                 "/etc/nasion/cyclonedds.xml, else Cyclone's own)")
      ->type_name("FILE");
  cmd.add_option("--security", a->securityDir,
                 "DDS Security: the directory of toolchain/make-dds-security.sh")
      ->type_name("DIR");
  cmd.add_option("--identity", a->identity, "with --security: whose certificate (DIR/NAME.pem)")
      ->type_name("NAME");
  cmd.add_flag("--watch-liveliness", a->watch,
               "print {\"event\":\"writer_lost\",...} when a publisher dies");
  return [a] { return runEcho(*a); };
}

}  // namespace nasion::cli
