// libk4a_double.so: a test double of libk4a (the Azure Kinect Sensor SDK 1.4's C API) that stands
// in for the two absent devices of a rig, over a recorded session. Only the functions the live
// backend (hal/camera/k4a) calls are implemented, with the SDK's semantics and result codes
// (src/sdk/k4a.c: validate_configuration, k4a_device_get_capture). See README.md.
//
//   K4A_DOUBLE_DEVICES=SESSION_DIR   master.mkv and subordinate.mkv are the devices (index 0, 1)
//   K4A_DOUBLE_FAULTS=F[,F...]       unplug:DEV:START_S:DURATION_S  stall:DEV:START_S:DURATION_S
//                                    jump:DEV:START_S:OFFSET_US     drop:DEV:PROBABILITY
//                                    jacks:DEV:START_S:none|in|out|both (the sync cables from
//                                    then on, as k4a_device_get_sync_jack reads them)
//                                    (DEV: master, subordinate or a serial; times from time 0, the
//                                    first read once a master runs: the recordings' device time
//                                    since their first capture)
//   K4A_DOUBLE_LOG=FILE              appends one line per open/start/stop/close/unplug, for tests
//                                    (an unplug's with its CLOCK_MONOTONIC start, from_ns=)
#include <k4a/k4a.h>
#include <time.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "nasion/hal/camera/recorded/RecordedSource.hpp"

namespace {

using nasion::hal::PooledCapture;
using nasion::hal::RecordedSource;
using nasion::hal::WiredSyncMode;

std::int64_t nowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleepUntilNs(std::int64_t t) {
  const timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

void logLine(const std::string& line) {
  const char* path = std::getenv("K4A_DOUBLE_LOG");
  if (path == nullptr || *path == '\0') return;
  if (std::FILE* f = std::fopen(path, "a")) {
    std::fprintf(f, "%s\n", line.c_str());
    std::fclose(f);
  }
}

void complain(const std::string& what) {
  std::fprintf(stderr, "libk4a_double: %s\n", what.c_str());
}

enum class FaultKind : std::uint8_t { Unplug, Stall, Jump, Drop, Jacks };
struct Fault {
  FaultKind kind;
  std::string device;
  double startS = 0, durationS = 0;  // unplug, stall
  std::int64_t offsetUs = 0;         // jump
  double probability = 0;            // drop
  bool in = false, out = false;      // jacks: the cables from startS on
};

struct SyncCables {
  bool in = false, out = false;
};

struct Image;
struct Slot;

struct Image {
  Slot* slot = nullptr;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  int width = 0, height = 0, stride = 0;
  std::uint64_t deviceUs = 0, systemNs = 0;
};

// One capture the application holds: a buffer of the recording's pool and its three images. The
// slot is free again when the capture and every image taken from it are released.
struct Device;

struct Slot {
  const Device* owner = nullptr;
  PooledCapture pc;
  Image color, depth, ir;
  std::atomic<int> refs{0};
  void unref() {
    if (refs.fetch_sub(1) == 1) pc.frame.reset();
  }
};

constexpr std::size_t kSlots = 8;

struct Device {
  std::string path, role;  // role: "master", "subordinate"
  std::unique_ptr<RecordedSource> src;
  std::string serial, colorFw, depthFw, calibration;
  nasion::hal::DeviceConfig recorded;
  bool syncIn = false, syncOut = false;
  bool open = false, started = false, lost = false;
  k4a_device_configuration_t config{};
  std::int64_t subShiftUs = 0, depthShiftUs = 0;
  PooledCapture pending;  // the next capture of the recording, read ahead
  bool havePending = false, ended = false;
  Slot slots[kSlots];
  std::uint64_t rng = 0x9E3779B97F4A7C15ull;
};

struct Double {
  std::mutex mutex;
  std::vector<std::unique_ptr<Device>> devices;
  std::vector<Fault> faults;
  std::int64_t sessionStartNs = 0;  // the first start_cameras
  // Time 0 of every capture: the first k4a_device_get_capture once a master runs. (A device
  // streams from its start; an application that boots for seconds after starting the cameras
  // would find a short recording over. The double keeps the whole recording for it.)
  std::int64_t masterStartNs = 0;
  bool pulses = false;       // a master (or standalone device) is running
  std::int64_t firstUs = 0;  // the master recording's first capture: its time 0
  bool haveFirst = false;
  std::string error;
};

bool parseFaults(const char* spec, std::vector<Fault>& out, std::string& error) {
  std::string s = spec ? spec : "";
  std::size_t pos = 0;
  while (pos < s.size()) {
    std::size_t end = s.find(',', pos);
    if (end == std::string::npos) end = s.size();
    const std::string item = s.substr(pos, end - pos);
    pos = end + 1;
    std::vector<std::string> f;
    for (std::size_t a = 0, b = 0; a <= item.size(); a = b + 1) {
      b = item.find(':', a);
      if (b == std::string::npos) b = item.size();
      f.push_back(item.substr(a, b - a));
    }
    Fault x{};
    char* endp = nullptr;
    auto num = [&](const std::string& v) {
      const double d = std::strtod(v.c_str(), &endp);
      return (endp == v.c_str() || *endp != '\0') ? NAN : d;
    };
    if ((f[0] == "unplug" || f[0] == "stall" || f[0] == "jump") && f.size() == 4) {
      x.kind = f[0] == "unplug"  ? FaultKind::Unplug
               : f[0] == "stall" ? FaultKind::Stall
                                 : FaultKind::Jump;
      x.device = f[1];
      x.startS = num(f[2]);
      const double v = num(f[3]);
      if (x.kind == FaultKind::Jump) {
        x.offsetUs = static_cast<std::int64_t>(v);
      } else {
        x.durationS = v;
      }
      if (std::isnan(x.startS) || std::isnan(v)) {
        error = "K4A_DOUBLE_FAULTS: '" + item + "': not a number";
        return false;
      }
    } else if (f[0] == "jacks" && f.size() == 4 &&
               (f[3] == "none" || f[3] == "in" || f[3] == "out" || f[3] == "both")) {
      x.kind = FaultKind::Jacks;
      x.device = f[1];
      x.startS = num(f[2]);
      x.in = f[3] == "in" || f[3] == "both";
      x.out = f[3] == "out" || f[3] == "both";
      if (std::isnan(x.startS)) {
        error = "K4A_DOUBLE_FAULTS: '" + item + "': not a number";
        return false;
      }
    } else if (f[0] == "drop" && f.size() == 3) {
      x.kind = FaultKind::Drop;
      x.device = f[1];
      x.probability = num(f[2]);
      if (!(x.probability >= 0 && x.probability <= 1)) {
        error = "K4A_DOUBLE_FAULTS: '" + item + "': a probability is 0 .. 1";
        return false;
      }
    } else {
      error = "K4A_DOUBLE_FAULTS: '" + item +
              "': expected unplug|stall:DEV:START_S:DURATION_S, jump:DEV:START_S:OFFSET_US, "
              "jacks:DEV:START_S:none|in|out|both or drop:DEV:PROBABILITY";
      return false;
    }
    out.push_back(x);
  }
  return true;
}

void load(Double& x) {
  const char* dir = std::getenv("K4A_DOUBLE_DEVICES");
  if (dir == nullptr || *dir == '\0') {
    x.error = "K4A_DOUBLE_DEVICES is not set (a session directory: master.mkv, subordinate.mkv)";
    complain(x.error);
    return;
  }
  if (!parseFaults(std::getenv("K4A_DOUBLE_FAULTS"), x.faults, x.error)) {
    complain(x.error);
    return;
  }
  for (const char* role : {"master", "subordinate"}) {
    auto d = std::make_unique<Device>();
    d->role = role;
    d->path = std::string(dir) + "/" + d->role + ".mkv";
    nasion::hal::RecordedSourceOptions o;
    o.poolDepth = kSlots + 1;  // the slots and the capture read ahead
    auto s = RecordedSource::open(d->path, o);
    if (!s.ok()) {
      x.error = s.error().message;
      complain(x.error);
      x.devices.clear();
      return;
    }
    const nasion::hal::SourceInfo& info = (*s)->info();
    d->serial = info.device.serial;
    d->colorFw = info.device.colorFirmware;
    d->depthFw = info.device.depthFirmware;
    d->calibration = info.calibrationJson;
    d->recorded = info.config;
    // The jacks are cabled as the recording's roles were.
    d->syncIn = info.config.syncMode == WiredSyncMode::Subordinate;
    d->syncOut = info.config.syncMode == WiredSyncMode::Master;
    d->src = std::move(s.value());
    x.devices.push_back(std::move(d));
  }
}

Double& state() {
  static Double d;
  static std::once_flag once;
  std::call_once(once, [] {
    try {
      load(d);
    } catch (const std::exception& e) {
      complain(e.what());
      d.devices.clear();
    }
  });
  return d;
}

// Seconds since time 0, the first read once a master runs (negative before): the faults' clock,
// which is also the recordings' device time since their first capture.
double sessionS(const Double& d) {
  return d.masterStartNs == 0 ? -1.0 : static_cast<double>(nowNs() - d.masterStartNs) * 1e-9;
}

bool names(const Fault& f, const Device& d) {
  return f.device == d.role || f.device == d.serial;
}

bool unplugged(const Double& s, const Device& d) {
  const double t = sessionS(s);
  for (const Fault& f : s.faults) {
    if (f.kind == FaultKind::Unplug && names(f, d) && t >= f.startS && t < f.startS + f.durationS)
      return true;
  }
  return false;
}

Device* device(k4a_device_t h) {
  return reinterpret_cast<Device*>(h);
}

std::int64_t framePeriodUs(k4a_fps_t f) {
  return f == K4A_FRAMES_PER_SECOND_5 ? 200'000 : f == K4A_FRAMES_PER_SECOND_15 ? 66'666 : 33'333;
}

// The device's sync cables now: the recording's role's, or as a jacks fault moved them (the last
// one begun wins). The caller holds the mutex.
SyncCables cablesOf(const Double& s, const Device& d) {
  SyncCables c{d.syncIn, d.syncOut};
  const double t = sessionS(s);
  for (const Fault& f : s.faults) {
    if (f.kind == FaultKind::Jacks && names(f, d) && t >= f.startS) c = {f.in, f.out};
  }
  return c;
}

// The SDK's validate_configuration (src/sdk/k4a.c), with its messages.
bool validSdkConfiguration(const Device& d, const k4a_device_configuration_t& c,
                           const SyncCables& cables) {
  const auto fail = [&](const std::string& m) {
    complain(d.serial + ": " + m);
    return false;
  };
  if (c.color_format != K4A_IMAGE_FORMAT_COLOR_MJPG &&
      c.color_format != K4A_IMAGE_FORMAT_COLOR_YUY2 &&
      c.color_format != K4A_IMAGE_FORMAT_COLOR_NV12 &&
      c.color_format != K4A_IMAGE_FORMAT_COLOR_BGRA32)
    return fail("The configured color_format is not a valid k4a_color_format_t value.");
  if (c.color_resolution < K4A_COLOR_RESOLUTION_OFF ||
      c.color_resolution > K4A_COLOR_RESOLUTION_3072P)
    return fail("The configured color_resolution is not a valid k4a_color_resolution_t value.");
  if (c.depth_mode < K4A_DEPTH_MODE_OFF || c.depth_mode > K4A_DEPTH_MODE_PASSIVE_IR)
    return fail("The configured depth_mode is not a valid k4a_depth_mode_t value.");
  if (c.camera_fps != K4A_FRAMES_PER_SECOND_5 && c.camera_fps != K4A_FRAMES_PER_SECOND_15 &&
      c.camera_fps != K4A_FRAMES_PER_SECOND_30)
    return fail("The configured camera_fps is not a valid k4a_fps_t value.");
  if (c.wired_sync_mode < K4A_WIRED_SYNC_MODE_STANDALONE ||
      c.wired_sync_mode > K4A_WIRED_SYNC_MODE_SUBORDINATE)
    return fail("The configured wired_sync_mode is not a valid k4a_wired_sync_mode_t value.");
  if (c.wired_sync_mode == K4A_WIRED_SYNC_MODE_SUBORDINATE && !cables.in)
    return fail(
        "Failure to detect presence of sync in cable with wired sync mode "
        "K4A_WIRED_SYNC_MODE_SUBORDINATE.");
  if (c.wired_sync_mode == K4A_WIRED_SYNC_MODE_MASTER) {
    if (!cables.out)
      return fail(
          "Failure to detect presence of sync out cable with wired sync mode "
          "K4A_WIRED_SYNC_MODE_MASTER.");
    if (c.color_resolution == K4A_COLOR_RESOLUTION_OFF)
      return fail(
          "Device wired_sync_mode is set to K4A_WIRED_SYNC_MODE_MASTER, so color camera "
          "must be used on master device.");
  }
  const std::int64_t period = framePeriodUs(c.camera_fps);
  if (c.wired_sync_mode == K4A_WIRED_SYNC_MODE_SUBORDINATE &&
      c.subordinate_delay_off_master_usec > period)
    return fail(
        "The configured subordinate device delay from the master device cannot exceed one "
        "frame interval.");
  if (c.wired_sync_mode != K4A_WIRED_SYNC_MODE_SUBORDINATE &&
      c.subordinate_delay_off_master_usec != 0)
    return fail(
        "When wired_sync_mode is K4A_WIRED_SYNC_MODE_STANDALONE or "
        "K4A_WIRED_SYNC_MODE_MASTER, the subordinate_delay_off_master_usec must be 0.");
  const bool depth = c.depth_mode != K4A_DEPTH_MODE_OFF;
  const bool color = c.color_resolution != K4A_COLOR_RESOLUTION_OFF;
  if (depth && color) {
    if (c.depth_delay_off_color_usec < -period || c.depth_delay_off_color_usec > period)
      return fail(
          "The configured depth_delay_off_color_usec must be within +/- one frame interval.");
  } else if (!depth && !color) {
    return fail(
        "Neither depth camera nor color camera are enabled in the configuration, at least "
        "one needs to be enabled.");
  } else {
    if (c.depth_delay_off_color_usec != 0)
      return fail(
          "If depth_delay_off_color_usec is not 0, both depth camera and color camera must "
          "be enabled.");
    if (c.synchronized_images_only)
      return fail(
          "To enable synchronized_images_only, both depth camera and color camera must "
          "also be enabled.");
  }
  if (depth && c.depth_mode == K4A_DEPTH_MODE_WFOV_UNBINNED &&
      c.camera_fps == K4A_FRAMES_PER_SECOND_30)
    return fail(
        "The configured depth_mode K4A_DEPTH_MODE_WFOV_UNBINNED does not support the "
        "configured camera_fps K4A_FRAMES_PER_SECOND_30.");
  if (color) {
    const bool mjpg = c.color_format == K4A_IMAGE_FORMAT_COLOR_MJPG;
    const bool bgra = c.color_format == K4A_IMAGE_FORMAT_COLOR_BGRA32;
    const bool r720 = c.color_resolution == K4A_COLOR_RESOLUTION_720P;
    const bool r3072 = c.color_resolution == K4A_COLOR_RESOLUTION_3072P;
    const bool ok = (mjpg || bgra || r720) && !(r3072 && c.camera_fps == K4A_FRAMES_PER_SECOND_30);
    if (!ok)
      return fail(
          "The combination of color_resolution, color_format and camera_fps is not "
          "supported.");
  }
  return true;
}

// The double can serve only the modes its recording has; a real device could serve any valid
// one. A mismatch is refused, as K4A_RESULT_FAILED, and said on stderr.
bool matchesRecording(const Device& d, const k4a_device_configuration_t& c) {
  const nasion::hal::DeviceConfig& r = d.recorded;
  const auto fail = [&](const std::string& m) {
    complain(d.serial + ": " + d.path + " was recorded with " + m +
             ": the double serves only that");
    return false;
  };
  const k4a_color_resolution_t res =
      r.colorEnabled ? static_cast<k4a_color_resolution_t>(static_cast<int>(r.colorResolution) + 1)
                     : K4A_COLOR_RESOLUTION_OFF;
  if (c.color_resolution != res)
    return fail(std::string("color ") +
                (r.colorEnabled ? nasion::core::toString(r.colorResolution) : "OFF"));
  const k4a_image_format_t fmts[] = {K4A_IMAGE_FORMAT_COLOR_MJPG, K4A_IMAGE_FORMAT_COLOR_NV12,
                                     K4A_IMAGE_FORMAT_COLOR_YUY2, K4A_IMAGE_FORMAT_COLOR_BGRA32};
  if (r.colorEnabled && c.color_format != fmts[static_cast<int>(r.colorFormat)])
    return fail(std::string("color format ") + nasion::hal::toString(r.colorFormat));
  const bool recDepth = r.depthEnabled || r.irEnabled;
  const k4a_depth_mode_t mode =
      recDepth ? static_cast<k4a_depth_mode_t>(static_cast<int>(r.depthMode) + 1)
               : K4A_DEPTH_MODE_OFF;
  if (c.depth_mode != mode)
    return fail(std::string("depth ") + (recDepth ? nasion::core::toString(r.depthMode) : "OFF"));
  const int fps = c.camera_fps == K4A_FRAMES_PER_SECOND_5    ? 5
                  : c.camera_fps == K4A_FRAMES_PER_SECOND_15 ? 15
                                                             : 30;
  if (fps != r.fps) return fail(std::to_string(r.fps) + " fps");
  return true;
}

const char* syncName(k4a_wired_sync_mode_t m) {
  return m == K4A_WIRED_SYNC_MODE_MASTER        ? "MASTER"
         : m == K4A_WIRED_SYNC_MODE_SUBORDINATE ? "SUBORDINATE"
                                                : "STANDALONE";
}

// Reads the recording's next capture into d.pending (dropping the ones a drop fault takes).
void readAhead(Double& s, Device& d) {
  while (!d.havePending && !d.ended) {
    const nasion::hal::ReadStatus st = d.src->next(d.pending);
    if (st == nasion::hal::ReadStatus::Corrupt) continue;
    if (st != nasion::hal::ReadStatus::Ok) {
      d.ended = true;  // the recording is over: the device goes quiet
      return;
    }
    if (!s.haveFirst && d.role == "master") {
      s.firstUs = d.pending.capture.deviceTimestampUs;
      s.haveFirst = true;
    }
    bool dropped = false;
    for (const Fault& f : s.faults) {
      if (f.kind != FaultKind::Drop || !names(f, d)) continue;
      d.rng = d.rng * 6364136223846793005ull + 1442695040888963407ull;
      dropped = dropped || static_cast<double>(d.rng >> 11) * 0x1.0p-53 < f.probability;
    }
    if (dropped) {
      d.pending.frame.reset();
      continue;
    }
    d.havePending = true;
  }
}

void fillImage(Image& img, Slot* slot, const nasion::hal::ImageView& v, std::int64_t deviceUs,
               std::int64_t systemNs) {
  img = {};
  if (!v.present()) return;
  img.slot = slot;
  img.data = v.data;
  img.size = v.size;
  img.width = v.width;
  img.height = v.height;
  img.stride = v.strideBytes;
  img.deviceUs = static_cast<std::uint64_t>(std::max<std::int64_t>(0, deviceUs));
  img.systemNs = static_cast<std::uint64_t>(systemNs);
}

}  // namespace

extern "C" {

K4A_EXPORT uint32_t k4a_device_get_installed_count(void) {
  Double& s = state();
  std::lock_guard lock(s.mutex);
  uint32_t n = 0;
  for (const auto& d : s.devices) n += unplugged(s, *d) ? 0 : 1;
  return n;
}

K4A_EXPORT k4a_result_t k4a_device_open(uint32_t index, k4a_device_t* device_handle) {
  Double& s = state();
  std::lock_guard lock(s.mutex);
  if (device_handle == nullptr) return K4A_RESULT_FAILED;
  uint32_t i = 0;
  for (auto& dp : s.devices) {
    Device& d = *dp;
    if (unplugged(s, d)) continue;
    if (i++ != index) continue;
    if (d.open) return K4A_RESULT_FAILED;  // the SDK: a device opens once
    d.open = true;
    d.lost = false;
    *device_handle = reinterpret_cast<k4a_device_t>(&d);
    logLine("open " + d.serial);
    return K4A_RESULT_SUCCEEDED;
  }
  return K4A_RESULT_FAILED;
}

K4A_EXPORT void k4a_device_stop_cameras(k4a_device_t h);

K4A_EXPORT void k4a_device_close(k4a_device_t h) {
  if (h == nullptr) return;
  k4a_device_stop_cameras(h);
  Double& s = state();
  std::lock_guard lock(s.mutex);
  Device& d = *device(h);
  d.open = false;
  logLine("close " + d.serial);
}

K4A_EXPORT k4a_buffer_result_t k4a_device_get_serialnum(k4a_device_t h, char* serial,
                                                        size_t* size) {
  if (h == nullptr || size == nullptr) return K4A_BUFFER_RESULT_FAILED;
  const std::string& v = device(h)->serial;
  if (serial == nullptr || *size < v.size() + 1) {
    *size = v.size() + 1;
    return K4A_BUFFER_RESULT_TOO_SMALL;
  }
  std::memcpy(serial, v.c_str(), v.size() + 1);
  *size = v.size() + 1;
  return K4A_BUFFER_RESULT_SUCCEEDED;
}

K4A_EXPORT k4a_result_t k4a_device_get_version(k4a_device_t h, k4a_hardware_version_t* v) {
  if (h == nullptr || v == nullptr) return K4A_RESULT_FAILED;
  const auto parse = [](const std::string& s, k4a_version_t& out) {
    unsigned a = 0, b = 0, c = 0;
    if (std::sscanf(s.c_str(), "%u.%u.%u", &a, &b, &c) == 3) out = {a, b, c};
  };
  *v = {};
  parse(device(h)->colorFw, v->rgb);
  parse(device(h)->depthFw, v->depth);
  v->firmware_build = K4A_FIRMWARE_BUILD_RELEASE;
  v->firmware_signature = K4A_FIRMWARE_SIGNATURE_MSFT;
  return K4A_RESULT_SUCCEEDED;
}

K4A_EXPORT k4a_buffer_result_t k4a_device_get_raw_calibration(k4a_device_t h, uint8_t* data,
                                                              size_t* size) {
  if (h == nullptr || size == nullptr) return K4A_BUFFER_RESULT_FAILED;
  const std::string& v = device(h)->calibration;
  if (v.empty()) return K4A_BUFFER_RESULT_FAILED;
  if (data == nullptr || *size < v.size() + 1) {
    *size = v.size() + 1;
    return K4A_BUFFER_RESULT_TOO_SMALL;
  }
  std::memcpy(data, v.c_str(), v.size() + 1);
  *size = v.size() + 1;
  return K4A_BUFFER_RESULT_SUCCEEDED;
}

K4A_EXPORT k4a_result_t k4a_device_get_sync_jack(k4a_device_t h, bool* in, bool* out) {
  if (h == nullptr) return K4A_RESULT_FAILED;
  Double& s = state();
  std::lock_guard lock(s.mutex);
  const SyncCables c = cablesOf(s, *device(h));
  if (in) *in = c.in;
  if (out) *out = c.out;
  return K4A_RESULT_SUCCEEDED;
}

K4A_EXPORT k4a_result_t k4a_device_start_cameras(k4a_device_t h,
                                                 const k4a_device_configuration_t* c) {
  if (h == nullptr || c == nullptr) return K4A_RESULT_FAILED;
  Double& s = state();
  std::lock_guard lock(s.mutex);
  Device& d = *device(h);
  if (d.started) {
    complain(d.serial + ": k4a_device_start_cameras called while one of the sensors are running");
    return K4A_RESULT_FAILED;
  }
  if (d.lost || !validSdkConfiguration(d, *c, cablesOf(s, d)) || !matchesRecording(d, *c))
    return K4A_RESULT_FAILED;
  d.config = *c;
  d.subShiftUs = c->wired_sync_mode == K4A_WIRED_SYNC_MODE_SUBORDINATE
                     ? static_cast<std::int64_t>(c->subordinate_delay_off_master_usec) -
                           d.recorded.subordinateDelayOffMasterUs
                     : 0;
  d.depthShiftUs = c->depth_delay_off_color_usec - d.recorded.depthDelayOffColorUs;
  d.started = true;
  const std::int64_t now = nowNs();
  if (s.sessionStartNs == 0) s.sessionStartNs = now;
  // A subordinate delivers nothing until a master runs: it has no sync pulses.
  if (c->wired_sync_mode != K4A_WIRED_SYNC_MODE_SUBORDINATE) {
    s.pulses = true;
  }
  logLine("start " + d.serial + " " + syncName(c->wired_sync_mode));
  return K4A_RESULT_SUCCEEDED;
}

K4A_EXPORT void k4a_device_stop_cameras(k4a_device_t h) {
  if (h == nullptr) return;
  Double& s = state();
  std::lock_guard lock(s.mutex);
  Device& d = *device(h);
  if (!d.started) return;
  d.started = false;
  if (d.config.wired_sync_mode != K4A_WIRED_SYNC_MODE_SUBORDINATE) {
    bool masterLeft = false;
    for (const auto& o : s.devices)
      masterLeft = masterLeft ||
                   (o->started && o->config.wired_sync_mode != K4A_WIRED_SYNC_MODE_SUBORDINATE);
    if (!masterLeft) s.pulses = false;
  }
  logLine("stop " + d.serial);
}

K4A_EXPORT k4a_wait_result_t k4a_device_get_capture(k4a_device_t h, k4a_capture_t* capture,
                                                    int32_t timeout_in_ms) {
  if (h == nullptr || capture == nullptr) return K4A_WAIT_RESULT_FAILED;
  Double& s = state();
  Device& d = *device(h);
  const std::int64_t deadline =
      timeout_in_ms < 0 ? INT64_MAX
                        : nowNs() + static_cast<std::int64_t>(timeout_in_ms) * 1'000'000;
  std::unique_lock lock(s.mutex);
  for (;;) {
    if (!d.started) return K4A_WAIT_RESULT_FAILED;
    if (d.lost || unplugged(s, d)) {
      if (!d.lost) {
        // When the fault began (CLOCK_MONOTONIC), and when this read noticed it: a test times
        // the box's reaction from the first.
        std::int64_t fromNs = nowNs();
        for (const Fault& f : s.faults) {
          if (f.kind == FaultKind::Unplug && names(f, d))
            fromNs = s.masterStartNs + static_cast<std::int64_t>(f.startS * 1e9);
        }
        logLine("unplug " + d.serial + " from_ns=" + std::to_string(fromNs) +
                " seen_ns=" + std::to_string(nowNs()));
      }
      d.lost = true;  // the handle is dead until closed and the device opened again
      return K4A_WAIT_RESULT_FAILED;
    }
    std::int64_t due = INT64_MAX;
    if (s.pulses) {
      if (s.masterStartNs == 0) s.masterStartNs = nowNs();
      if (!s.haveFirst) readAhead(s, *s.devices[0]);  // the master's first capture is time 0
      readAhead(s, d);
      if (d.havePending)
        due = s.masterStartNs + (d.pending.capture.deviceTimestampUs - s.firstUs) * 1000;
      // Captures nobody read in time (the application was slow, or the device was away) are
      // gone, as the device's queue would have dropped them.
      if (due != INT64_MAX && due < nowNs() - 2 * framePeriodUs(d.config.camera_fps) * 1000) {
        d.pending.frame.reset();
        d.havePending = false;
        continue;
      }
    }
    // A stall: the device delivers nothing while it lasts; what it would have delivered is lost.
    const double t = static_cast<double>(std::min(due, deadline) - s.masterStartNs) * 1e-9;
    bool stalled = false;
    for (const Fault& f : s.faults)
      stalled = stalled || (f.kind == FaultKind::Stall && names(f, d) && t >= f.startS &&
                            t < f.startS + f.durationS);
    if (stalled && due != INT64_MAX && due <= deadline) {
      d.pending.frame.reset();
      d.havePending = false;
      continue;
    }
    const std::int64_t wake = std::min(due, deadline);
    if (wake == INT64_MAX) {
      lock.unlock();
      sleepUntilNs(nowNs() + 5'000'000);
      lock.lock();
      continue;
    }
    lock.unlock();
    sleepUntilNs(std::min(wake, nowNs() + 20'000'000));  // wake to notice an unplug or a stop
    lock.lock();
    if (nowNs() < wake) continue;
    if (due > deadline || !d.havePending) return K4A_WAIT_RESULT_TIMEOUT;
    break;
  }
  Slot* slot = nullptr;
  for (Slot& sl : d.slots) {
    if (sl.refs.load() == 0) {
      slot = &sl;
      break;
    }
  }
  if (slot == nullptr) {  // the application holds every capture: the device drops this one
    d.pending.frame.reset();
    d.havePending = false;
    return K4A_WAIT_RESULT_TIMEOUT;
  }
  slot->owner = &d;
  slot->pc = std::move(d.pending);
  d.havePending = false;
  const nasion::hal::Capture& c = slot->pc.capture;
  std::int64_t jumpUs = 0;
  const double t = sessionS(s);
  for (const Fault& f : s.faults)
    if (f.kind == FaultKind::Jump && names(f, d) && t >= f.startS) jumpUs += f.offsetUs;
  const std::int64_t sys = nowNs();
  const std::int64_t shift = d.subShiftUs + jumpUs;
  fillImage(slot->color, slot, c.color, c.color.deviceTimestampUs + shift, sys);
  fillImage(slot->depth, slot, c.depth, c.depth.deviceTimestampUs + shift + d.depthShiftUs, sys);
  fillImage(slot->ir, slot, c.ir, c.ir.deviceTimestampUs + shift + d.depthShiftUs, sys);
  slot->refs.store(1);
  *capture = reinterpret_cast<k4a_capture_t>(slot);
  return K4A_WAIT_RESULT_SUCCEEDED;
}

K4A_EXPORT void k4a_capture_release(k4a_capture_t c) {
  if (c != nullptr) reinterpret_cast<Slot*>(c)->unref();
}

// Recordings carry no temperature: K4A_DOUBLE_TEMPERATURE_C gives one (the master's; the
// subordinate reads 1 degree warmer, so that tests tell them apart), else NAN as the SDK returns
// when the temperature is unavailable.
K4A_EXPORT float k4a_capture_get_temperature_c(k4a_capture_t c) {
  const char* t = std::getenv("K4A_DOUBLE_TEMPERATURE_C");
  if (c == nullptr || t == nullptr || *t == '\0') return NAN;
  const Device* d = reinterpret_cast<Slot*>(c)->owner;
  return std::strtof(t, nullptr) + (d != nullptr && d->role == "subordinate" ? 1.0f : 0.0f);
}

static k4a_image_t takeImage(Image& img) {
  if (img.slot == nullptr) return nullptr;
  img.slot->refs.fetch_add(1);
  return reinterpret_cast<k4a_image_t>(&img);
}

K4A_EXPORT k4a_image_t k4a_capture_get_color_image(k4a_capture_t c) {
  return c ? takeImage(reinterpret_cast<Slot*>(c)->color) : nullptr;
}
K4A_EXPORT k4a_image_t k4a_capture_get_depth_image(k4a_capture_t c) {
  return c ? takeImage(reinterpret_cast<Slot*>(c)->depth) : nullptr;
}
K4A_EXPORT k4a_image_t k4a_capture_get_ir_image(k4a_capture_t c) {
  return c ? takeImage(reinterpret_cast<Slot*>(c)->ir) : nullptr;
}

static const Image* image(k4a_image_t i) {
  return reinterpret_cast<const Image*>(i);
}
K4A_EXPORT uint8_t* k4a_image_get_buffer(k4a_image_t i) {
  return i ? const_cast<uint8_t*>(image(i)->data) : nullptr;
}
K4A_EXPORT size_t k4a_image_get_size(k4a_image_t i) {
  return i ? image(i)->size : 0;
}
K4A_EXPORT int k4a_image_get_width_pixels(k4a_image_t i) {
  return i ? image(i)->width : 0;
}
K4A_EXPORT int k4a_image_get_height_pixels(k4a_image_t i) {
  return i ? image(i)->height : 0;
}
K4A_EXPORT int k4a_image_get_stride_bytes(k4a_image_t i) {
  return i ? image(i)->stride : 0;
}
K4A_EXPORT uint64_t k4a_image_get_device_timestamp_usec(k4a_image_t i) {
  return i ? image(i)->deviceUs : 0;
}
K4A_EXPORT uint64_t k4a_image_get_system_timestamp_nsec(k4a_image_t i) {
  return i ? image(i)->systemNs : 0;
}
K4A_EXPORT void k4a_image_release(k4a_image_t i) {
  if (i != nullptr) image(i)->slot->unref();
}

}  // extern "C"
