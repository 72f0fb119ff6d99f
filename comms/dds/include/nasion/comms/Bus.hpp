// The box on DDS (Eclipse Cyclone DDS, C API): one Publisher for the box's topics and their
// ROS 2 mirrors, and a Subscriber for `nasion echo`, tests and integrators. Topics and QoS are
// documented in comms/README.md. No DDS header leaks out of comms/.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "nasion/comms/Messages.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::comms {

// DDS Security (the OMG specification's builtin plugins, Cyclone's as Debian ships them in
// libddsc0debian): every participant authenticated by the CA, governance and permissions signed
// by it. The files are toolchain/make-dds-security.sh's: DIR/ca.pem, DIR/governance.p7s,
// DIR/permissions.p7s, DIR/<identity>.pem and DIR/<identity>.key. comms/README.md, "DDS Security".
struct DdsSecurity {
  bool enabled = false;
  std::string dir;
  std::string identity = "box";
  std::string pluginDir;  // libdds_security_{auth,ac,crypto}.so; empty: the one found at build time
};

// Where the build found Cyclone's security plugins ("" if it did not).
const char* defaultSecurityPluginDir() noexcept;
// The reason this configuration cannot be used (a file missing, the plugins absent), or "".
std::string checkSecurity(const DdsSecurity& s);

struct DdsConfig {
  std::uint32_t domainId = 0;
  // Cyclone DDS configuration: XML text, or file://PATH (e.g. board/loopback/cyclonedds.xml).
  // Empty: Cyclone's defaults (and CYCLONEDDS_URI).
  std::string cycloneConfig;
  int fps = 30;           // HeadPose deadline = 2 frame periods
  bool rosMirror = true;  // also publish rt/nasion/head_pose, rt/tf, rt/nasion/pulse_pose and
                          // rt/diagnostics
  std::string rosFrameId = "nasion_ref";
  std::string rosChildFrameId = "nasion_head";
  DdsSecurity security;
  bool readCommands = false;  // Publisher: also a reader of nasion/command (the appliance's)
};

enum class Topic : std::uint8_t {
  HeadPose,
  TriggerEvent,
  DeviceStatus,
  HeadModel,
  RosHeadPose,
  RosTf,
  RosPulsePose,    // each TMS pulse's head pose (valid ones), geometry_msgs/PoseStamped
  RosDiagnostics,  // each DeviceStatus as diagnostic_msgs/DiagnosticArray
  Command          // the operator's: confirm target, release (the box reads it; nobody else)
};
inline constexpr Topic kAllTopics[] = {
    Topic::HeadPose,    Topic::TriggerEvent, Topic::DeviceStatus, Topic::HeadModel,
    Topic::RosHeadPose, Topic::RosTf,        Topic::RosPulsePose, Topic::RosDiagnostics};
// The box's own topics (it writes these). Topic::Command is the one it reads.
const char* topicName(Topic t) noexcept;  // the DDS topic name, e.g. "nasion/head_pose", "rt/tf"
const char* topicKey(Topic t) noexcept;   // the short name `nasion echo` takes: "head_pose", ...

class Publisher {
 public:
  static core::Expected<std::unique_ptr<Publisher>> create(const DdsConfig& config);
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // Each sets the message's seq and publish time, then writes it (and its ROS mirror) from a
  // preallocated sample. No heap allocation on success.
  core::Status publish(HeadPoseMsg& m) noexcept;
  core::Status publish(TriggerEventMsg& m) noexcept;
  core::Status publish(DeviceStatusMsg& m) noexcept;
  core::Status publish(HeadModelMsg& m) noexcept;

  std::uint64_t writeFailures() const noexcept;
  // Number of readers matched on a topic (for tests and the status page).
  int matchedReaders(Topic t) const noexcept;
  // With readCommands: the commands received since the last call, without waiting (at most
  // out.size()). Each is what a matched writer sent; with security on, only a participant whose
  // signed permissions allow publishing nasion/command can have matched. No heap allocation of
  // ours (Cyclone lends the samples).
  std::size_t takeCommands(std::span<CommandMsg> out) noexcept;
  bool secure() const noexcept;

  struct Impl;

 private:
  explicit Publisher(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

struct RosPoseSample {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  char frameId[32] = {};
  char childFrameId[32] = {};  // TF only
  double position[3] = {};     // metres
  double orientationXyzw[4] = {};
  double covariance[36] = {};  // PoseWithCovarianceStamped only
};

// A received DiagnosticArray (rt/diagnostics), truncated to what nasion sends: three statuses
// (the pipeline, the master camera, the subordinate camera) of up to 16 key/values each.
struct RosDiagnosticsSample {
  static constexpr std::size_t kMaxStatus = 4, kMaxValues = 16;
  struct KeyValue {
    char key[24] = {};
    char value[72] = {};
  };
  struct Status {
    std::uint8_t level = 0;  // OK 0, WARN 1, ERROR 2, STALE 3
    char name[40] = {};
    char message[80] = {};
    char hardwareId[24] = {};
    std::size_t valueCount = 0;
    KeyValue values[kMaxValues];
  };
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  std::size_t statusCount = 0;
  Status status[kMaxStatus];
};

struct Sample {
  Topic topic = Topic::HeadPose;
  HeadPoseMsg pose;
  TriggerEventMsg trigger;
  DeviceStatusMsg status;
  HeadModelMsg model;
  RosPoseSample ros;
  CommandMsg command;
  RosDiagnosticsSample diagnostics;
};

class Subscriber {
 public:
  static core::Expected<std::unique_ptr<Subscriber>> create(const DdsConfig& config,
                                                            std::span<const Topic> topics);
  ~Subscriber();
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  // Waits up to timeoutNs for data, then takes what is there (at most out.size() samples).
  core::Expected<std::size_t> take(std::span<Sample> out, std::int64_t timeoutNs);
  // Writers currently alive on a topic (liveliness), and how many were lost so far.
  int aliveWriters(Topic t) const noexcept;
  int lostWriters(Topic t) const noexcept;
  // Wakes a take() blocked in another thread (shutdown).
  void wake() noexcept;

  struct Impl;

 private:
  explicit Subscriber(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

// A writer of nasion/command (`nasion command`, an operator console, tests). With security on,
// its identity's permissions must allow publishing nasion/command, or create() fails.
class CommandWriter {
 public:
  static core::Expected<std::unique_ptr<CommandWriter>> create(const DdsConfig& config);
  ~CommandWriter();
  CommandWriter(const CommandWriter&) = delete;
  CommandWriter& operator=(const CommandWriter&) = delete;
  // Sets the publish time and writes (reliable); seq is the caller's.
  core::Status send(CommandMsg& m) noexcept;
  int matchedReaders() const noexcept;
  // Waits until every matched reader acknowledged what was sent (at most timeoutNs).
  core::Status waitForAcks(std::int64_t timeoutNs) noexcept;

  struct Impl;

 private:
  explicit CommandWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

}  // namespace nasion::comms
