// Publisher and Subscriber on the Cyclone DDS C API: prepare (participant, topics, QoS built
// explicitly and deleted right after use), run (write preallocated samples; take through a
// waitset woken by a guard condition for shutdown), finalize (delete the participant).
#include "nasion/comms/Bus.hpp"

#include <dds/dds.h>
#include <time.h>

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "Nasion.h"
#include "Ros2.h"

namespace nasion::comms {

using core::makeError;
using core::Ok;
using core::Status;

namespace {

constexpr std::size_t kTopicCount = static_cast<std::size_t>(Topic::Command) + 1;  // the last
std::size_t idx(Topic t) {
  return static_cast<std::size_t>(t);
}

std::int64_t nowNs(clockid_t clock) noexcept {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string ddsError(const char* what, dds_return_t rc) {
  return std::string("dds: ") + what + ": " + dds_strretcode(rc);
}

const dds_topic_descriptor_t* descriptor(Topic t) {
  switch (t) {
    case Topic::HeadPose:
      return &nasion_msg_HeadPose_desc;
    case Topic::TriggerEvent:
      return &nasion_msg_TriggerEvent_desc;
    case Topic::DeviceStatus:
      return &nasion_msg_DeviceStatus_desc;
    case Topic::HeadModel:
      return &nasion_msg_HeadModel_desc;
    case Topic::RosHeadPose:
      return &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc;
    case Topic::RosTf:
      return &tf2_msgs_msg_dds__TFMessage__desc;
    case Topic::RosPulsePose:
      return &geometry_msgs_msg_dds__PoseStamped__desc;
    case Topic::Command:
      return &nasion_msg_Command_desc;
    case Topic::RosDiagnostics:
      return &diagnostic_msgs_msg_dds__DiagnosticArray__desc;
  }
  return nullptr;
}

// The QoS of each topic (comms/README.md). Readers and writers use the same.
dds_qos_t* topicQos(Topic t, int fps) {
  dds_qos_t* q = dds_create_qos();
  // A writer that stops asserting is reported to readers within 0.5 s (participant lease is set
  // to 1 s in the box's Cyclone profile, for a killed process).
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, DDS_MSECS(500));
  switch (t) {
    case Topic::HeadPose:
      dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      dds_qset_deadline(q, DDS_SECS(2) / (fps > 0 ? fps : 30));
      break;
    case Topic::TriggerEvent:  // no pulse may be lost
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
      dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
      dds_qset_resource_limits(q, 8192, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      break;
    case Topic::DeviceStatus:
    case Topic::HeadModel:  // late joiners get the last one
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
      break;
    case Topic::RosHeadPose:  // reliable writer: matches ROS readers of either reliability
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(10));
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      break;
    case Topic::RosPulsePose:  // every pulse, as the TriggerEvent: reliable, keep all
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
      dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
      dds_qset_resource_limits(q, 8192, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      break;
    case Topic::RosDiagnostics:  // ROS 2's default profile: reliable, volatile, keep last 10
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      break;
    case Topic::RosTf:  // tf2's listener QoS: reliable, volatile, keep last 100
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(10));
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      break;
    case Topic::Command:  // volatile: a confirmation never applies to a later session
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 8);
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      break;
  }
  return q;
}

bool isFile(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// The participant QoS of DDS Security: the three builtin plugins and this identity's files
// (the property names of the DDS Security specification, as Cyclone 0.10 reads them).
dds_qos_t* securityQos(const DdsSecurity& sec) {
  const std::string lib = sec.pluginDir.empty() ? defaultSecurityPluginDir() : sec.pluginDir;
  const std::string file = "file:" + sec.dir + "/";
  dds_qos_t* q = dds_create_qos();
  dds_qset_prop(q, "dds.sec.auth.library.path", (lib + "/libdds_security_auth.so").c_str());
  dds_qset_prop(q, "dds.sec.auth.library.init", "init_authentication");
  dds_qset_prop(q, "dds.sec.auth.library.finalize", "finalize_authentication");
  dds_qset_prop(q, "dds.sec.crypto.library.path", (lib + "/libdds_security_crypto.so").c_str());
  dds_qset_prop(q, "dds.sec.crypto.library.init", "init_crypto");
  dds_qset_prop(q, "dds.sec.crypto.library.finalize", "finalize_crypto");
  dds_qset_prop(q, "dds.sec.access.library.path", (lib + "/libdds_security_ac.so").c_str());
  dds_qset_prop(q, "dds.sec.access.library.init", "init_access_control");
  dds_qset_prop(q, "dds.sec.access.library.finalize", "finalize_access_control");
  dds_qset_prop(q, "dds.sec.auth.identity_ca", (file + "ca.pem").c_str());
  dds_qset_prop(q, "dds.sec.auth.identity_certificate", (file + sec.identity + ".pem").c_str());
  dds_qset_prop(q, "dds.sec.auth.private_key", (file + sec.identity + ".key").c_str());
  dds_qset_prop(q, "dds.sec.access.permissions_ca", (file + "ca.pem").c_str());
  dds_qset_prop(q, "dds.sec.access.governance", (file + "governance.p7s").c_str());
  dds_qset_prop(q, "dds.sec.access.permissions", (file + "permissions.p7s").c_str());
  return q;
}

struct Participant {
  dds_entity_t domain = 0;
  dds_entity_t participant = 0;
  dds_entity_t topics[kTopicCount] = {};
  bool secure = false;

  ~Participant() {
    if (participant > 0) dds_delete(participant);
    if (domain > 0) dds_delete(domain);
  }

  Status open(const DdsConfig& c) {
    if (!c.cycloneConfig.empty()) {
      domain = dds_create_domain(c.domainId, c.cycloneConfig.c_str());
      if (domain == DDS_RETCODE_PRECONDITION_NOT_MET) {
        domain = 0;  // already created in this process (e.g. a publisher and a subscriber): shared
      } else if (domain < 0) {
        return makeError(ddsError("create domain (check the Cyclone configuration)", domain));
      }
    }
    if (c.security.enabled) {
      if (std::string why = checkSecurity(c.security); !why.empty())
        return makeError("dds.security: " + why);
      dds_qos_t* q = securityQos(c.security);
      participant = dds_create_participant(c.domainId, q, nullptr);
      dds_delete_qos(q);
      if (participant < 0) {
        return makeError(ddsError(
            ("create a secure participant as '" + c.security.identity + "' from " + c.security.dir +
             " (are the certificate, its key and the signed documents of one "
             "CA, and is the identity in permissions.p7s?)")
                .c_str(),
            participant));
      }
      secure = true;
      return Ok{};
    }
    participant = dds_create_participant(c.domainId, nullptr, nullptr);
    if (participant < 0) return makeError(ddsError("create participant", participant));
    return Ok{};
  }

  core::Expected<dds_entity_t> topic(Topic t, int fps) {
    if (topics[idx(t)] > 0) return topics[idx(t)];
    dds_qos_t* q = topicQos(t, fps);
    const dds_entity_t e = dds_create_topic(participant, descriptor(t), topicName(t), q, nullptr);
    dds_delete_qos(q);
    if (e < 0) return makeError(ddsError((std::string("create topic ") + topicName(t)).c_str(), e));
    topics[idx(t)] = e;
    return e;
  }
};

void copyPose(const core::Se3& T, double (&q)[4], double (&t)[3]) {
  const core::Quat& r = T.rotation();
  q[0] = r.w(), q[1] = r.x(), q[2] = r.y(), q[3] = r.z();
  for (int i = 0; i < 3; ++i) t[i] = T.translation()(i);
}

core::Se3 poseFrom(const double (&q)[4], const double (&t)[3]) {
  return {core::Quat(q[0], q[1], q[2], q[3]), core::Vec3(t[0], t[1], t[2])};
}

template <std::size_t N, std::size_t M>
void copyText(char (&dst)[N], const char (&src)[M]) {
  static_assert(N >= M);
  std::memcpy(dst, src, M);
  dst[M - 1] = '\0';
}

}  // namespace

const char* defaultSecurityPluginDir() noexcept {
#ifdef NASION_DDS_SECURITY_PLUGIN_DIR
  return NASION_DDS_SECURITY_PLUGIN_DIR;
#else
  return "";
#endif
}

std::string checkSecurity(const DdsSecurity& s) {
  const std::string lib = s.pluginDir.empty() ? defaultSecurityPluginDir() : s.pluginDir;
  for (const char* p : {"auth", "ac", "crypto"}) {
    const std::string f = lib + "/libdds_security_" + p + ".so";
    if (!isFile(f)) {
      return "the DDS Security plugin " + f +
             " is not there (Debian: libddsc0debian; else set dds.security.plugin_dir)";
    }
  }
  if (s.dir.empty()) return "dds.security.dir is empty (toolchain/make-dds-security.sh OUT_DIR)";
  if (s.identity.empty()) return "dds.security.identity is empty";
  for (const char* f : {"ca.pem", "governance.p7s", "permissions.p7s"}) {
    if (!isFile(s.dir + "/" + f))
      return s.dir + "/" + f + ": not found (toolchain/make-dds-security.sh makes it)";
  }
  for (const char* ext : {".pem", ".key"}) {
    const std::string f = s.dir + "/" + s.identity + ext;
    if (!isFile(f)) return f + ": not found (is dds.security.identity right?)";
  }
  return "";
}

namespace {
// A ROS point (or vector) and quaternion into a received sample.
template <class P, class Q>
void rosPose(const P& p, const Q& q, RosPoseSample& o) noexcept {
  o.position[0] = p.x;
  o.position[1] = p.y;
  o.position[2] = p.z;
  o.orientationXyzw[0] = q.x;
  o.orientationXyzw[1] = q.y;
  o.orientationXyzw[2] = q.z;
  o.orientationXyzw[3] = q.w;
}
}  // namespace

const char* topicName(Topic t) noexcept {
  switch (t) {
    case Topic::HeadPose:
      return "nasion/head_pose";
    case Topic::TriggerEvent:
      return "nasion/trigger_event";
    case Topic::DeviceStatus:
      return "nasion/device_status";
    case Topic::HeadModel:
      return "nasion/head_model";
    case Topic::RosHeadPose:
      return "rt/nasion/head_pose";
    case Topic::RosTf:
      return "rt/tf";
    case Topic::RosPulsePose:
      return "rt/nasion/pulse_pose";
    case Topic::Command:
      return "nasion/command";
    case Topic::RosDiagnostics:
      return "rt/diagnostics";
  }
  return "?";
}

const char* topicKey(Topic t) noexcept {
  switch (t) {
    case Topic::HeadPose:
      return "head_pose";
    case Topic::TriggerEvent:
      return "trigger_event";
    case Topic::DeviceStatus:
      return "device_status";
    case Topic::HeadModel:
      return "head_model";
    case Topic::RosHeadPose:
      return "ros_head_pose";
    case Topic::RosTf:
      return "ros_tf";
    case Topic::RosPulsePose:
      return "ros_pulse_pose";
    case Topic::Command:
      return "command";
    case Topic::RosDiagnostics:
      return "ros_diagnostics";
  }
  return "?";
}

// ---- rt/diagnostics ------------------------------------------------------------------------

// The DiagnosticArray mirror of DeviceStatus: one status for the pipeline and one per camera,
// in preallocated samples whose strings point at fixed buffers (no allocation per status).
struct Diagnostics {
  static constexpr std::size_t kStatus = 3, kValues = 12, kText = 72;
  struct Text {
    char key[24] = {};
    char value[kText] = {};
  };
  diagnostic_msgs_msg_dds__DiagnosticArray_ array{};
  diagnostic_msgs_msg_dds__DiagnosticStatus_ status[kStatus]{};
  diagnostic_msgs_msg_dds__KeyValue_ values[kStatus][kValues]{};
  Text text[kStatus][kValues];
  char name[kStatus][40] = {};
  char message[kStatus][kText] = {};
  char hardwareId[kStatus][24] = {};
  char frameId[1] = {};

  void prepare() noexcept {
    array.header.frame_id = frameId;
    array.status._buffer = status;
    array.status._length = kStatus;
    array.status._maximum = kStatus;
    array.status._release = false;
    for (std::size_t i = 0; i < kStatus; ++i) {
      status[i].name = name[i];
      status[i].message = message[i];
      status[i].hardware_id = hardwareId[i];
      status[i].values._buffer = values[i];
      status[i].values._maximum = kValues;
      status[i].values._release = false;
      for (std::size_t k = 0; k < kValues; ++k) {
        values[i][k].key = text[i][k].key;
        values[i][k].value = text[i][k].value;
      }
    }
  }

  template <class... A>
  void add(std::size_t i, const char* key, const char* fmt, A... args) noexcept {
    auto& seq = status[i].values;
    if (seq._length == kValues) return;
    Text& t = text[i][seq._length++];
    std::snprintf(t.key, sizeof t.key, "%s", key);
    std::snprintf(t.value, sizeof t.value, fmt, args...);
  }

  // ROS levels: OK 0, WARN 1, ERROR 2, STALE 3. The pipeline: OK while TRACKING, WARN while it
  // acquires or runs degraded or coasting, ERROR when LOST or in FAULT, STALE before it runs.
  static std::uint8_t pipelineLevel(PipelineState s) noexcept {
    switch (s) {
      case PipelineState::Tracking:
        return 0;
      case PipelineState::Acquire:
      case PipelineState::Coasting:
      case PipelineState::Degraded:
        return 1;
      case PipelineState::Lost:
      case PipelineState::Fault:
        return 2;
      case PipelineState::Boot:
      case PipelineState::Discover:
        break;
    }
    return 3;
  }

  void fillCamera(std::size_t i, const CameraStatusMsg& c) noexcept {
    // A camera: ERROR when not connected; STALE while connected with no frame rate measured
    // (the first second, or frames stopped); WARN when its jacks lack its role's sync cable (the
    // master's Sync Out, the subordinate's Sync In); OK otherwise.
    const bool master = c.role == CameraRole::Master;
    const bool cableMissing = c.syncJacksKnown && !(master ? c.syncOutCable : c.syncInCable);
    status[i].level = !c.connected ? 2 : c.fps <= 0 ? 3 : cableMissing ? 1 : 0;
    std::snprintf(name[i], sizeof name[i], "nasion: camera %s", master ? "master" : "subordinate");
    std::snprintf(hardwareId[i], sizeof hardwareId[i], "%s", c.serial);
    std::snprintf(message[i], sizeof message[i], "%s, %.1f fps", c.connected ? "connected" : "lost",
                  static_cast<double>(c.fps));
    status[i].values._length = 0;
    add(i, "serial", "%s", c.serial);
    add(i, "connected", "%s", c.connected ? "true" : "false");
    add(i, "fps", "%.2f", static_cast<double>(c.fps));
    add(i, "drops", "%llu", static_cast<unsigned long long>(c.drops));
    add(i, "usb_speed_mbps", "%u", static_cast<unsigned>(c.usbSpeedMbps));
    add(i, "color_firmware", "%s", c.colorFirmware);
    add(i, "depth_firmware", "%s", c.depthFirmware);
    add(i, "sync_in_cable", "%s", !c.syncJacksKnown ? "unknown" : c.syncInCable ? "true" : "false");
    add(i, "sync_out_cable", "%s",
        !c.syncJacksKnown ? "unknown"
        : c.syncOutCable  ? "true"
                          : "false");
    add(i, "losses", "%u", c.losses);
    add(i, "reopens", "%u", c.reopens);
    if (!std::isnan(c.temperatureC))
      add(i, "temperature_c", "%.1f", static_cast<double>(c.temperatureC));
  }

  void fill(const DeviceStatusMsg& m, std::int64_t wallNs) noexcept {
    array.header.stamp.sec = static_cast<std::int32_t>(wallNs / 1'000'000'000);
    array.header.stamp.nanosec = static_cast<std::uint32_t>(wallNs % 1'000'000'000);
    status[0].level = pipelineLevel(m.state);
    std::snprintf(name[0], sizeof name[0], "nasion: pipeline");
    std::snprintf(hardwareId[0], sizeof hardwareId[0], "%s", "nasion");
    std::snprintf(message[0], sizeof message[0], "%s%s%s", toString(m.state),
                  m.reason[0] ? ": " : "", m.reason);
    status[0].values._length = 0;
    add(0, "state", "%s", toString(m.state));
    add(0, "reason", "%s", m.reason);
    add(0, "sync", "%s", toString(m.sync));
    add(0, "cpu_percent", "%.1f", static_cast<double>(m.cpuPercent));
    add(0, "latency_p50_ms", "%.2f", static_cast<double>(m.latencyP50Ms));
    add(0, "latency_p99_ms", "%.2f", static_cast<double>(m.latencyP99Ms));
    add(0, "poses_published", "%llu", static_cast<unsigned long long>(m.posesPublished));
    add(0, "triggers_published", "%llu", static_cast<unsigned long long>(m.triggersPublished));
    for (std::size_t i = 0; i < 2; ++i) fillCamera(i + 1, m.cameras[i]);
  }
};

// ---- Publisher ----------------------------------------------------------------------------

struct Publisher::Impl {
  DdsConfig config;
  Participant dds;
  dds_entity_t writers[kTopicCount] = {};
  dds_entity_t commandReader = 0;
  std::uint64_t seq[4] = {};
  std::uint64_t failures = 0;
  // Preallocated samples.
  nasion_msg_HeadPose pose{};
  nasion_msg_TriggerEvent trigger{};
  nasion_msg_DeviceStatus status{};
  nasion_msg_HeadModel model{};
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ rosPose{};
  tf2_msgs_msg_dds__TFMessage_ tf{};
  geometry_msgs_msg_dds__TransformStamped_ tfEntry{};
  geometry_msgs_msg_dds__PoseStamped_ rosPulse{};
  Diagnostics diagnostics;

  Status write(Topic t, const void* sample) noexcept {
    const dds_return_t rc = dds_write(writers[idx(t)], sample);
    if (rc != DDS_RETCODE_OK) {
      ++failures;
      return makeError(ddsError((std::string("write ") + topicName(t)).c_str(), rc));
    }
    return Ok{};
  }
};

Publisher::Publisher(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
Publisher::~Publisher() = default;

core::Expected<std::unique_ptr<Publisher>> Publisher::create(const DdsConfig& config) {
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  if (Status s = impl->dds.open(config); !s.ok()) return s.error();
  for (Topic t : kAllTopics) {
    if (!config.rosMirror && (t == Topic::RosHeadPose || t == Topic::RosTf ||
                              t == Topic::RosPulsePose || t == Topic::RosDiagnostics))
      continue;
    auto topic = impl->dds.topic(t, config.fps);
    if (!topic.ok()) return topic.error();
    dds_qos_t* q = topicQos(t, config.fps);
    const dds_entity_t w = dds_create_writer(impl->dds.participant, *topic, q, nullptr);
    dds_delete_qos(q);
    if (w < 0)
      return makeError(ddsError((std::string("create writer ") + topicName(t)).c_str(), w));
    impl->writers[idx(t)] = w;
  }
  if (config.readCommands) {
    auto topic = impl->dds.topic(Topic::Command, config.fps);
    if (!topic.ok()) return topic.error();
    dds_qos_t* q = topicQos(Topic::Command, config.fps);
    impl->commandReader = dds_create_reader(impl->dds.participant, *topic, q, nullptr);
    dds_delete_qos(q);
    if (impl->commandReader < 0)
      return makeError(ddsError("create reader nasion/command", impl->commandReader));
  }
  // The ROS samples' strings point at the configured frame names; the TF sequence at one entry.
  impl->rosPose.header.frame_id = impl->config.rosFrameId.data();
  impl->rosPulse.header.frame_id = impl->config.rosFrameId.data();
  impl->tfEntry.header.frame_id = impl->config.rosFrameId.data();
  impl->tfEntry.child_frame_id = impl->config.rosChildFrameId.data();
  impl->tf.transforms._buffer = &impl->tfEntry;
  impl->tf.transforms._length = 1;
  impl->tf.transforms._maximum = 1;
  impl->tf.transforms._release = false;
  impl->diagnostics.prepare();
  return std::unique_ptr<Publisher>(new Publisher(std::move(impl)));
}

std::uint64_t Publisher::writeFailures() const noexcept {
  return m_impl->failures;
}

int Publisher::matchedReaders(Topic t) const noexcept {
  dds_publication_matched_status_t st{};
  if (m_impl->writers[idx(t)] <= 0 ||
      dds_get_publication_matched_status(m_impl->writers[idx(t)], &st) != DDS_RETCODE_OK) {
    return 0;
  }
  return static_cast<int>(st.current_count);
}

bool Publisher::secure() const noexcept {
  return m_impl->dds.secure;
}

namespace {
void fromDds(const nasion_msg_Command& s, CommandMsg& m) {
  m.seq = s.seq;
  m.publishMonotonicNs = s.publish_monotonic_ns;
  m.kind = s.kind == nasion_msg_COMMAND_RELEASE ? CommandKind::Release : CommandKind::Confirm;
  m.hasTarget = s.has_target;
  m.targetInHeadMm =
      core::Vec3(s.target_in_head_mm[0], s.target_in_head_mm[1], s.target_in_head_mm[2]);
  m.hasLimits = s.has_limits;
  m.maxMotionMm = s.max_motion_mm;
  m.maxMotionDeg = s.max_motion_deg;
  setText(m.operatorName, s.operator_name);
}
}  // namespace

std::size_t Publisher::takeCommands(std::span<CommandMsg> out) noexcept {
  Impl& p = *m_impl;
  if (p.commandReader <= 0 || out.empty()) return 0;
  constexpr std::uint32_t kBatch = 8;
  void* buffers[kBatch] = {};
  dds_sample_info_t infos[kBatch];
  const auto want = static_cast<std::uint32_t>(std::min<std::size_t>(kBatch, out.size()));
  const dds_return_t k = dds_take(p.commandReader, buffers, infos, want, want);  // loans
  if (k <= 0) return 0;
  std::size_t got = 0;
  for (dds_return_t j = 0; j < k; ++j) {
    if (infos[j].valid_data) fromDds(*static_cast<nasion_msg_Command*>(buffers[j]), out[got++]);
  }
  dds_return_loan(p.commandReader, buffers, k);
  return got;
}

Status Publisher::publish(HeadPoseMsg& m) noexcept {
  Impl& p = *m_impl;
  m.seq = ++p.seq[0];
  m.publishMonotonicNs = nowNs(CLOCK_MONOTONIC);
  nasion_msg_HeadPose& s = p.pose;
  s.seq = m.seq;
  s.capture_sequence = m.captureSequence;
  s.device_time_us = m.deviceTimeUs;
  s.host_monotonic_ns = m.hostMonotonicNs;
  s.host_wall_ns = m.hostWallNs;
  s.publish_monotonic_ns = m.publishMonotonicNs;
  s.valid = m.valid;
  s.status = static_cast<nasion_msg_TrackingStatus>(m.status);
  s.method = static_cast<nasion_msg_TrackingMethod>(m.method);
  copyPose(m.ref_T_head, s.q_wxyz, s.t_mm);
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) s.covariance[r * 6 + c] = m.covariance(r, c);
  }
  s.quality = {m.landmarkRmsPx, m.icpRmsMm, m.inlierRatio};
  s.latency_ms = m.latencyMs;
  Status st = p.write(Topic::HeadPose, &s);
  if (!p.config.rosMirror || !m.valid) return st;  // ROS tools get valid poses only
  // ROS mirror: metres, ROS covariance order, stamped with the capture's wall time.
  auto& r = p.rosPose;
  r.header.stamp.sec = static_cast<std::int32_t>(m.hostWallNs / 1'000'000'000);
  r.header.stamp.nanosec = static_cast<std::uint32_t>(m.hostWallNs % 1'000'000'000);
  const core::Vec3 t = m.ref_T_head.translation() / 1000.0;
  const core::Quat& q = m.ref_T_head.rotation();
  r.pose.pose.position = {t.x(), t.y(), t.z()};
  r.pose.pose.orientation = {q.x(), q.y(), q.z(), q.w()};
  const auto cov = rosCovariance(m.ref_T_head, m.covariance);
  std::memcpy(r.pose.covariance, cov.data(), sizeof r.pose.covariance);
  Status rs = p.write(Topic::RosHeadPose, &r);
  auto& e = p.tfEntry;
  e.header.stamp = r.header.stamp;
  e.transform.translation = {t.x(), t.y(), t.z()};
  e.transform.rotation = {q.x(), q.y(), q.z(), q.w()};
  Status ts = p.write(Topic::RosTf, &p.tf);
  if (!st.ok()) return st;
  if (!rs.ok()) return rs;
  return ts;
}

Status Publisher::publish(TriggerEventMsg& m) noexcept {
  Impl& p = *m_impl;
  ++p.seq[1];
  m.publishMonotonicNs = nowNs(CLOCK_MONOTONIC);
  nasion_msg_TriggerEvent& s = p.trigger;
  s.seq = m.seq;
  s.kernel_monotonic_ns = m.kernelMonotonicNs;
  s.device_time_us = m.deviceTimeUs;
  s.publish_monotonic_ns = m.publishMonotonicNs;
  s.pose_valid = m.poseValid;
  s.pose_age_ms = m.poseAgeMs;
  s.status = static_cast<nasion_msg_TrackingStatus>(m.status);
  copyPose(m.ref_T_head, s.q_wxyz, s.t_mm);
  Status st = p.write(Topic::TriggerEvent, &s);
  if (!p.config.rosMirror || !m.poseValid) return st;  // ROS tools get valid poses only
  // ROS mirror: the head at the pulse, metres, stamped with the pulse's time on the wall clock.
  auto& r = p.rosPulse;
  const std::int64_t wall = m.kernelMonotonicNs + (nowNs(CLOCK_REALTIME) - nowNs(CLOCK_MONOTONIC));
  r.header.stamp.sec = static_cast<std::int32_t>(wall / 1'000'000'000);
  r.header.stamp.nanosec = static_cast<std::uint32_t>(wall % 1'000'000'000);
  const core::Vec3 t = m.ref_T_head.translation() / 1000.0;
  const core::Quat& q = m.ref_T_head.rotation();
  r.pose.position = {t.x(), t.y(), t.z()};
  r.pose.orientation = {q.x(), q.y(), q.z(), q.w()};
  Status rs = p.write(Topic::RosPulsePose, &r);
  return st.ok() ? rs : st;
}

Status Publisher::publish(DeviceStatusMsg& m) noexcept {
  Impl& p = *m_impl;
  m.seq = ++p.seq[2];
  m.publishMonotonicNs = nowNs(CLOCK_MONOTONIC);
  nasion_msg_DeviceStatus& s = p.status;
  s.seq = m.seq;
  s.device_time_us = m.deviceTimeUs;
  s.publish_monotonic_ns = m.publishMonotonicNs;
  for (int i = 0; i < 2; ++i) {
    const CameraStatusMsg& c = m.cameras[i];
    nasion_msg_CameraStatus& d = s.cameras[i];
    copyText(d.serial, c.serial);
    d.role = static_cast<nasion_msg_CameraRole>(c.role);
    d.connected = c.connected;
    d.usb_speed_mbps = c.usbSpeedMbps;
    d.fps = c.fps;
    d.drops = c.drops;
    copyText(d.color_firmware, c.colorFirmware);
    copyText(d.depth_firmware, c.depthFirmware);
    d.sync_jacks_known = c.syncJacksKnown;
    d.sync_in_cable = c.syncInCable;
    d.sync_out_cable = c.syncOutCable;
    d.losses = c.losses;
    d.reopens = c.reopens;
    d.temperature_c = c.temperatureC;
  }
  s.sync = static_cast<nasion_msg_SyncState>(m.sync);
  s.state = static_cast<nasion_msg_PipelineState>(m.state);
  copyText(s.reason, m.reason);
  s.cpu_percent = m.cpuPercent;
  s.latency_p50_ms = m.latencyP50Ms;
  s.latency_p99_ms = m.latencyP99Ms;
  s.poses_published = m.posesPublished;
  s.triggers_published = m.triggersPublished;
  s.rig_disagreement_mm = m.rigDisagreementMm;
  s.rig_disagreement_deg = m.rigDisagreementDeg;
  s.calibration_suspect = m.calibrationSuspect;
  Status st = p.write(Topic::DeviceStatus, &s);
  if (!p.config.rosMirror) return st;
  p.diagnostics.fill(m, nowNs(CLOCK_REALTIME));
  Status ds = p.write(Topic::RosDiagnostics, &p.diagnostics.array);
  return st.ok() ? ds : st;
}

Status Publisher::publish(HeadModelMsg& m) noexcept {
  Impl& p = *m_impl;
  m.seq = ++p.seq[3];
  m.publishMonotonicNs = nowNs(CLOCK_MONOTONIC);
  nasion_msg_HeadModel& s = p.model;
  s.seq = m.seq;
  s.device_time_us = m.deviceTimeUs;
  s.publish_monotonic_ns = m.publishMonotonicNs;
  copyText(s.subject_id, m.subjectId);
  s.point_count = std::min(m.pointCount, HeadModelMsg::kMaxPoints);
  for (std::uint32_t i = 0; i < s.point_count; ++i) {
    copyText(s.points[i].name, m.points[i].name);
    for (int k = 0; k < 3; ++k) s.points[i].p_mm[k] = m.points[i].pMm(k);
  }
  return p.write(Topic::HeadModel, &s);
}

// ---- Subscriber ---------------------------------------------------------------------------

struct Subscriber::Impl {
  Participant dds;
  dds_entity_t readers[kTopicCount] = {};
  dds_entity_t waitset = 0;
  dds_entity_t guard = 0;
  mutable int alive[kTopicCount] = {};
  mutable int lost[kTopicCount] = {};
  // The last sample taken on each transient-local topic (its writer and source time): Cyclone may
  // deliver a late joiner the writer's history and the same sample live (cyclonedds#146), so a
  // head model written once arrived twice (hil.live). A repeat of what was taken is dropped.
  dds_instance_handle_t lastWriter[kTopicCount] = {};
  dds_time_t lastSourceTime[kTopicCount] = {};

  bool repeat(std::size_t i, const dds_sample_info_t& info) noexcept {
    const auto t = static_cast<Topic>(i);
    if (t != Topic::HeadModel && t != Topic::DeviceStatus) return false;
    if (info.publication_handle == lastWriter[i] && info.source_timestamp <= lastSourceTime[i])
      return true;
    lastWriter[i] = info.publication_handle;
    lastSourceTime[i] = info.source_timestamp;
    return false;
  }

  void updateLiveliness(std::size_t i) const noexcept {
    dds_liveliness_changed_status_t st{};
    if (readers[i] > 0 && dds_get_liveliness_changed_status(readers[i], &st) == DDS_RETCODE_OK) {
      alive[i] = static_cast<int>(st.alive_count);
      lost[i] += static_cast<int>(st.not_alive_count_change > 0 ? st.not_alive_count_change : 0);
    }
  }
};

Subscriber::Subscriber(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
Subscriber::~Subscriber() = default;

core::Expected<std::unique_ptr<Subscriber>> Subscriber::create(const DdsConfig& config,
                                                               std::span<const Topic> topics) {
  auto impl = std::make_unique<Impl>();
  if (Status s = impl->dds.open(config); !s.ok()) return s.error();
  impl->waitset = dds_create_waitset(impl->dds.participant);
  impl->guard = dds_create_guardcondition(impl->dds.participant);
  if (impl->waitset < 0 || impl->guard < 0) return makeError("dds: cannot create the waitset");
  dds_waitset_attach(impl->waitset, impl->guard, 0);
  for (Topic t : topics) {
    if (impl->readers[idx(t)] > 0) continue;
    auto topic = impl->dds.topic(t, config.fps);
    if (!topic.ok()) return topic.error();
    dds_qos_t* q = topicQos(t, config.fps);
    const dds_entity_t r = dds_create_reader(impl->dds.participant, *topic, q, nullptr);
    dds_delete_qos(q);
    if (r < 0)
      return makeError(ddsError((std::string("create reader ") + topicName(t)).c_str(), r));
    dds_set_status_mask(r, DDS_DATA_AVAILABLE_STATUS | DDS_LIVELINESS_CHANGED_STATUS);
    impl->readers[idx(t)] = r;
    const dds_return_t rc =
        dds_waitset_attach(impl->waitset, r, static_cast<dds_attach_t>(idx(t) + 1));
    if (rc != DDS_RETCODE_OK) return makeError(ddsError("attach reader", rc));
  }
  return std::unique_ptr<Subscriber>(new Subscriber(std::move(impl)));
}

void Subscriber::wake() noexcept {
  dds_set_guardcondition(m_impl->guard, true);
}

int Subscriber::aliveWriters(Topic t) const noexcept {
  m_impl->updateLiveliness(idx(t));
  return m_impl->alive[idx(t)];
}

int Subscriber::lostWriters(Topic t) const noexcept {
  m_impl->updateLiveliness(idx(t));
  return m_impl->lost[idx(t)];
}

namespace {

void fromDds(const nasion_msg_HeadPose& s, HeadPoseMsg& m) {
  m.seq = s.seq;
  m.captureSequence = s.capture_sequence;
  m.deviceTimeUs = s.device_time_us;
  m.hostMonotonicNs = s.host_monotonic_ns;
  m.hostWallNs = s.host_wall_ns;
  m.publishMonotonicNs = s.publish_monotonic_ns;
  m.valid = s.valid;
  m.status = static_cast<TrackingStatus>(s.status);
  m.method = static_cast<TrackingMethod>(s.method);
  m.ref_T_head = poseFrom(s.q_wxyz, s.t_mm);
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) m.covariance(r, c) = s.covariance[r * 6 + c];
  }
  m.landmarkRmsPx = s.quality.landmark_rms_px;
  m.icpRmsMm = s.quality.icp_rms_mm;
  m.inlierRatio = s.quality.inlier_ratio;
  m.latencyMs = s.latency_ms;
}

void fromDds(const nasion_msg_TriggerEvent& s, TriggerEventMsg& m) {
  m.seq = s.seq;
  m.kernelMonotonicNs = s.kernel_monotonic_ns;
  m.deviceTimeUs = s.device_time_us;
  m.publishMonotonicNs = s.publish_monotonic_ns;
  m.poseValid = s.pose_valid;
  m.poseAgeMs = s.pose_age_ms;
  m.status = static_cast<TrackingStatus>(s.status);
  m.ref_T_head = poseFrom(s.q_wxyz, s.t_mm);
}

void fromDds(const nasion_msg_DeviceStatus& s, DeviceStatusMsg& m) {
  m.seq = s.seq;
  m.deviceTimeUs = s.device_time_us;
  m.publishMonotonicNs = s.publish_monotonic_ns;
  for (int i = 0; i < 2; ++i) {
    copyText(m.cameras[i].serial, s.cameras[i].serial);
    m.cameras[i].role = static_cast<CameraRole>(s.cameras[i].role);
    m.cameras[i].connected = s.cameras[i].connected;
    m.cameras[i].usbSpeedMbps = s.cameras[i].usb_speed_mbps;
    m.cameras[i].fps = s.cameras[i].fps;
    m.cameras[i].drops = s.cameras[i].drops;
    copyText(m.cameras[i].colorFirmware, s.cameras[i].color_firmware);
    copyText(m.cameras[i].depthFirmware, s.cameras[i].depth_firmware);
    m.cameras[i].syncJacksKnown = s.cameras[i].sync_jacks_known;
    m.cameras[i].syncInCable = s.cameras[i].sync_in_cable;
    m.cameras[i].syncOutCable = s.cameras[i].sync_out_cable;
    m.cameras[i].losses = s.cameras[i].losses;
    m.cameras[i].reopens = s.cameras[i].reopens;
    m.cameras[i].temperatureC = s.cameras[i].temperature_c;
  }
  m.sync = static_cast<SyncState>(s.sync);
  m.state = static_cast<PipelineState>(s.state);
  copyText(m.reason, s.reason);
  m.cpuPercent = s.cpu_percent;
  m.latencyP50Ms = s.latency_p50_ms;
  m.latencyP99Ms = s.latency_p99_ms;
  m.posesPublished = s.poses_published;
  m.triggersPublished = s.triggers_published;
  m.rigDisagreementMm = s.rig_disagreement_mm;
  m.rigDisagreementDeg = s.rig_disagreement_deg;
  m.calibrationSuspect = s.calibration_suspect;
}

void fromDds(const nasion_msg_HeadModel& s, HeadModelMsg& m) {
  m.seq = s.seq;
  m.deviceTimeUs = s.device_time_us;
  m.publishMonotonicNs = s.publish_monotonic_ns;
  copyText(m.subjectId, s.subject_id);
  m.pointCount = std::min(s.point_count, HeadModelMsg::kMaxPoints);
  for (std::uint32_t i = 0; i < m.pointCount; ++i) {
    copyText(m.points[i].name, s.points[i].name);
    m.points[i].pMm = core::Vec3(s.points[i].p_mm[0], s.points[i].p_mm[1], s.points[i].p_mm[2]);
  }
}

void fromDds(const diagnostic_msgs_msg_dds__DiagnosticArray_& a, RosDiagnosticsSample& o) {
  o.sec = a.header.stamp.sec;
  o.nanosec = a.header.stamp.nanosec;
  o.statusCount = std::min<std::size_t>(a.status._length, RosDiagnosticsSample::kMaxStatus);
  for (std::size_t i = 0; i < o.statusCount; ++i) {
    const auto& s = a.status._buffer[i];
    RosDiagnosticsSample::Status& d = o.status[i];
    d.level = s.level;
    setText(d.name, s.name ? s.name : "");
    setText(d.message, s.message ? s.message : "");
    setText(d.hardwareId, s.hardware_id ? s.hardware_id : "");
    d.valueCount = std::min<std::size_t>(s.values._length, RosDiagnosticsSample::kMaxValues);
    for (std::size_t k = 0; k < d.valueCount; ++k) {
      setText(d.values[k].key, s.values._buffer[k].key ? s.values._buffer[k].key : "");
      setText(d.values[k].value, s.values._buffer[k].value ? s.values._buffer[k].value : "");
    }
  }
}

void rosHeader(const std_msgs_msg_dds__Header_& h, RosPoseSample& r) {
  r.sec = h.stamp.sec;
  r.nanosec = h.stamp.nanosec;
  setText(r.frameId, h.frame_id);
}

}  // namespace

core::Expected<std::size_t> Subscriber::take(std::span<Sample> out, std::int64_t timeoutNs) {
  Impl& s = *m_impl;
  dds_attach_t triggered[kTopicCount + 1];
  const dds_return_t n = dds_waitset_wait(s.waitset, triggered, kTopicCount + 1, timeoutNs);
  if (n < 0) return makeError(ddsError("wait", n));
  dds_set_guardcondition(s.guard, false);
  std::size_t got = 0;
  for (std::size_t i = 0; i < kTopicCount && got < out.size(); ++i) {
    if (s.readers[i] <= 0) continue;
    s.updateLiveliness(i);
    constexpr std::uint32_t kBatch = 16;
    void* buffers[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const auto want = static_cast<std::uint32_t>(std::min<std::size_t>(kBatch, out.size() - got));
    const dds_return_t k = dds_take(s.readers[i], buffers, infos, want, want);  // loans
    if (k < 0) return makeError(ddsError("take", k));
    for (dds_return_t j = 0; j < k; ++j) {
      if (!infos[j].valid_data || s.repeat(i, infos[j])) continue;
      Sample& o = out[got++];
      o.topic = static_cast<Topic>(i);
      switch (o.topic) {
        case Topic::HeadPose:
          fromDds(*static_cast<nasion_msg_HeadPose*>(buffers[j]), o.pose);
          break;
        case Topic::TriggerEvent:
          fromDds(*static_cast<nasion_msg_TriggerEvent*>(buffers[j]), o.trigger);
          break;
        case Topic::DeviceStatus:
          fromDds(*static_cast<nasion_msg_DeviceStatus*>(buffers[j]), o.status);
          break;
        case Topic::HeadModel:
          fromDds(*static_cast<nasion_msg_HeadModel*>(buffers[j]), o.model);
          break;
        case Topic::RosHeadPose: {
          const auto& p =
              *static_cast<geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(buffers[j]);
          rosHeader(p.header, o.ros);
          rosPose(p.pose.pose.position, p.pose.pose.orientation, o.ros);
          std::memcpy(o.ros.covariance, p.pose.covariance, sizeof o.ros.covariance);
          break;
        }
        case Topic::RosPulsePose: {
          const auto& p = *static_cast<geometry_msgs_msg_dds__PoseStamped_*>(buffers[j]);
          rosHeader(p.header, o.ros);
          rosPose(p.pose.position, p.pose.orientation, o.ros);
          break;
        }
        case Topic::Command:
          fromDds(*static_cast<nasion_msg_Command*>(buffers[j]), o.command);
          break;
        case Topic::RosDiagnostics:
          fromDds(*static_cast<diagnostic_msgs_msg_dds__DiagnosticArray_*>(buffers[j]),
                  o.diagnostics);
          break;
        case Topic::RosTf: {
          const auto& m = *static_cast<tf2_msgs_msg_dds__TFMessage_*>(buffers[j]);
          if (m.transforms._length == 0) {
            --got;
            break;
          }
          const auto& e = m.transforms._buffer[0];
          rosHeader(e.header, o.ros);
          setText(o.ros.childFrameId, e.child_frame_id);
          rosPose(e.transform.translation, e.transform.rotation, o.ros);
          break;
        }
      }
    }
    if (k > 0) dds_return_loan(s.readers[i], buffers, k);
  }
  return got;
}

// ---- CommandWriter ------------------------------------------------------------------------

struct CommandWriter::Impl {
  Participant dds;
  dds_entity_t writer = 0;
  nasion_msg_Command sample{};
};

CommandWriter::CommandWriter(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
CommandWriter::~CommandWriter() = default;

core::Expected<std::unique_ptr<CommandWriter>> CommandWriter::create(const DdsConfig& config) {
  auto impl = std::make_unique<Impl>();
  if (Status s = impl->dds.open(config); !s.ok()) return s.error();
  auto topic = impl->dds.topic(Topic::Command, config.fps);
  if (!topic.ok()) return topic.error();
  dds_qos_t* q = topicQos(Topic::Command, config.fps);
  impl->writer = dds_create_writer(impl->dds.participant, *topic, q, nullptr);
  dds_delete_qos(q);
  if (impl->writer < 0) {
    return makeError(ddsError(impl->writer == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY
                                  ? "create writer nasion/command (this identity's permissions do "
                                    "not allow publishing it)"
                                  : "create writer nasion/command",
                              impl->writer));
  }
  return std::unique_ptr<CommandWriter>(new CommandWriter(std::move(impl)));
}

Status CommandWriter::send(CommandMsg& m) noexcept {
  nasion_msg_Command& s = m_impl->sample;
  m.publishMonotonicNs = nowNs(CLOCK_MONOTONIC);
  s.seq = m.seq;
  s.publish_monotonic_ns = m.publishMonotonicNs;
  s.kind = m.kind == CommandKind::Release ? nasion_msg_COMMAND_RELEASE : nasion_msg_COMMAND_CONFIRM;
  s.has_target = m.hasTarget;
  for (int i = 0; i < 3; ++i) s.target_in_head_mm[i] = m.targetInHeadMm(i);
  s.has_limits = m.hasLimits;
  s.max_motion_mm = m.maxMotionMm;
  s.max_motion_deg = m.maxMotionDeg;
  copyText(s.operator_name, m.operatorName);
  const dds_return_t rc = dds_write(m_impl->writer, &s);
  if (rc != DDS_RETCODE_OK) return makeError(ddsError("write nasion/command", rc));
  return Ok{};
}

int CommandWriter::matchedReaders() const noexcept {
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(m_impl->writer, &st) != DDS_RETCODE_OK) return 0;
  return static_cast<int>(st.current_count);
}

Status CommandWriter::waitForAcks(std::int64_t timeoutNs) noexcept {
  const dds_return_t rc = dds_wait_for_acks(m_impl->writer, timeoutNs);
  if (rc != DDS_RETCODE_OK) return makeError(ddsError("wait for acknowledgements", rc));
  return Ok{};
}

}  // namespace nasion::comms
