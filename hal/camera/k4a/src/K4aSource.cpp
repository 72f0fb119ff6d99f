// Live Azure Kinect capture through libk4a, resolved at run time (K4aApi.hpp).
#include "nasion/hal/camera/k4a/K4aSource.hpp"

#include <time.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "K4aApi.hpp"

namespace nasion::hal {

using core::makeError;

struct K4aSource::Device {
  const k4a::Api* api = nullptr;
  k4a_device_t handle = nullptr;
  bool started = false;
  ~Device() {
    if (handle != nullptr) {
      if (started) api->device_stop_cameras(handle);
      api->device_close(handle);
    }
  }
};

namespace {

k4a_image_format_t toK4a(ColorFormat f) {
  switch (f) {
    case ColorFormat::Mjpg:
      return K4A_IMAGE_FORMAT_COLOR_MJPG;
    case ColorFormat::Nv12:
      return K4A_IMAGE_FORMAT_COLOR_NV12;
    case ColorFormat::Yuy2:
      return K4A_IMAGE_FORMAT_COLOR_YUY2;
    case ColorFormat::Bgra:
      return K4A_IMAGE_FORMAT_COLOR_BGRA32;
  }
  return K4A_IMAGE_FORMAT_COLOR_MJPG;
}

// core's enums follow the SDK's order, skipping OFF (0).
k4a_color_resolution_t toK4a(ColorResolution r) {
  return static_cast<k4a_color_resolution_t>(static_cast<int>(r) + 1);
}
k4a_depth_mode_t toK4a(DepthMode m) {
  return static_cast<k4a_depth_mode_t>(static_cast<int>(m) + 1);
}

k4a_fps_t toK4aFps(int fps) {
  return fps == 5    ? K4A_FRAMES_PER_SECOND_5
         : fps == 15 ? K4A_FRAMES_PER_SECOND_15
                     : K4A_FRAMES_PER_SECOND_30;
}

k4a_wired_sync_mode_t toK4a(WiredSyncMode m) {
  switch (m) {
    case WiredSyncMode::Standalone:
      return K4A_WIRED_SYNC_MODE_STANDALONE;
    case WiredSyncMode::Master:
      return K4A_WIRED_SYNC_MODE_MASTER;
    case WiredSyncMode::Subordinate:
      return K4A_WIRED_SYNC_MODE_SUBORDINATE;
  }
  return K4A_WIRED_SYNC_MODE_STANDALONE;
}

std::string serialOf(const k4a::Api& api, k4a_device_t d) {
  size_t size = 0;
  if (api.device_get_serialnum(d, nullptr, &size) != K4A_BUFFER_RESULT_TOO_SMALL || size == 0)
    return {};
  std::string s(size, '\0');
  if (api.device_get_serialnum(d, s.data(), &size) != K4A_BUFFER_RESULT_SUCCEEDED) return {};
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

std::string version(const k4a_version_t& v) {
  return std::to_string(v.major) + "." + std::to_string(v.minor) + "." +
         std::to_string(v.iteration);
}

std::int64_t monotonicNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Opens the device with `serial` (empty: the first that opens); the serials of the others seen
// go to `seen`. nullptr when none matches.
k4a_device_t openBySerial(const k4a::Api& api, const std::string& serial, uint32_t& count,
                          std::string& seen) {
  count = api.device_get_installed_count();
  for (uint32_t i = 0; i < count; ++i) {
    k4a_device_t d = nullptr;
    if (api.device_open(i, &d) != K4A_RESULT_SUCCEEDED) continue;  // e.g. open in another process
    const std::string s = serialOf(api, d);
    if (serial.empty() || s == serial) return d;
    seen += (seen.empty() ? "" : ", ") + s;
    api.device_close(d);
  }
  return nullptr;
}

// Serial, firmware versions and sync jacks of an open device.
void readFacts(const k4a::Api& api, k4a_device_t d, DeviceInfo& info, SyncJacks& jacks) {
  info.serial = serialOf(api, d);
  k4a_hardware_version_t v{};
  if (api.device_get_version(d, &v) == K4A_RESULT_SUCCEEDED) {
    info.colorFirmware = version(v.rgb);
    info.depthFirmware = version(v.depth);
  }
  jacks.known = api.device_get_sync_jack(d, &jacks.in, &jacks.out) == K4A_RESULT_SUCCEEDED;
}

k4a_device_configuration_t sdkConfiguration(const DeviceConfig& c) {
  k4a_device_configuration_t cfg = K4A_DEVICE_CONFIG_INIT_DISABLE_ALL;
  if (c.colorEnabled) {
    cfg.color_format = toK4a(c.colorFormat);
    cfg.color_resolution = toK4a(c.colorResolution);
  }
  if (c.depthEnabled || c.irEnabled) cfg.depth_mode = toK4a(c.depthMode);
  cfg.camera_fps = toK4aFps(c.fps);
  cfg.synchronized_images_only = c.colorEnabled && c.depthEnabled;
  cfg.depth_delay_off_color_usec = static_cast<int32_t>(c.depthDelayOffColorUs);
  cfg.wired_sync_mode = toK4a(c.syncMode);
  cfg.subordinate_delay_off_master_usec = c.syncMode == WiredSyncMode::Subordinate
                                              ? static_cast<uint32_t>(c.subordinateDelayOffMasterUs)
                                              : 0;
  return cfg;
}

}  // namespace

core::Expected<std::vector<AttachedDevice>> listK4aDevices() {
  auto loaded = k4a::api();
  if (!loaded.ok()) return loaded.error();
  const k4a::Api& api = **loaded;
  std::vector<AttachedDevice> out;
  const uint32_t count = api.device_get_installed_count();
  for (uint32_t i = 0; i < count; ++i) {
    AttachedDevice s;
    s.index = i;
    k4a_device_t d = nullptr;
    s.openable = api.device_open(i, &d) == K4A_RESULT_SUCCEEDED;
    if (s.openable) {
      readFacts(api, d, s.device, s.syncJacks);
      api.device_close(d);
    }
    out.push_back(s);
  }
  return out;
}

core::Status K4aSource::probeLibrary(const std::string& path) {
  auto a = k4a::load(path);
  if (!a.ok()) return a.error();
  return core::Ok{};
}

core::Status K4aSource::libraryStatus() {
  auto a = k4a::api();
  if (!a.ok()) return a.error();
  return core::Ok{};
}

core::Expected<std::unique_ptr<K4aSource>> K4aSource::open(const K4aSourceOptions& o) {
  auto loaded = k4a::api();
  if (!loaded.ok()) return loaded.error();
  const k4a::Api& api = **loaded;
  std::unique_ptr<K4aSource> s(new K4aSource());
  s->m_options = o;
  s->m_device = std::make_unique<Device>();
  s->m_device->api = &api;
  uint32_t count = 0;
  std::string seen;
  s->m_device->handle = openBySerial(api, o.serial, count, seen);
  if (s->m_device->handle == nullptr) {
    return makeError("k4a: no Azure Kinect" +
                     (o.serial.empty() ? std::string() : " with serial " + o.serial) + " (" +
                     std::to_string(count) + " attached" +
                     (seen.empty() ? std::string() : ": " + seen) + ")");
  }
  k4a_device_t d = s->m_device->handle;
  s->m_info.config = o.config;
  readFacts(api, d, s->m_info.device, s->m_info.syncJacks);
  const std::string& name = s->m_info.device.serial;
  size_t calSize = 0;
  std::vector<uint8_t> cal;
  if (api.device_get_raw_calibration(d, nullptr, &calSize) == K4A_BUFFER_RESULT_TOO_SMALL) {
    cal.resize(calSize);
  }
  if (cal.empty() ||
      api.device_get_raw_calibration(d, cal.data(), &calSize) != K4A_BUFFER_RESULT_SUCCEEDED) {
    return makeError("k4a: " + name + ": cannot read the factory calibration");
  }
  s->m_info.calibrationJson.assign(reinterpret_cast<const char*>(cal.data()), calSize);
  while (!s->m_info.calibrationJson.empty() && s->m_info.calibrationJson.back() == '\0') {
    s->m_info.calibrationJson.pop_back();
  }
  const DeviceConfig& c = o.config;
  if (!s->m_info.syncJacks.known) return makeError("k4a: " + name + ": cannot read the sync jacks");
  // The SDK refuses these too, without saying why to the caller; say it.
  if (c.syncMode == WiredSyncMode::Master && !s->m_info.syncJacks.out)
    return makeError("k4a: " + name + ": the master needs a cable in its Sync Out jack");
  if (c.syncMode == WiredSyncMode::Subordinate && !s->m_info.syncJacks.in)
    return makeError("k4a: " + name + ": the subordinate needs a cable in its Sync In jack");
  const k4a_device_configuration_t cfg = sdkConfiguration(c);
  if (api.device_start_cameras(d, &cfg) != K4A_RESULT_SUCCEEDED) {
    return makeError("k4a: " + name + ": the SDK refused to start the cameras as " +
                     toString(c.syncMode) + " in " + toString(c.colorFormat) + " " +
                     core::toString(c.colorResolution) + ", depth " + core::toString(c.depthMode) +
                     ", " + std::to_string(c.fps) + " fps");
  }
  s->m_device->started = true;
  s->m_syncIn.store(s->m_info.syncJacks.in);
  s->m_syncOut.store(s->m_info.syncJacks.out);
  FrameSizes sizes;
  if (c.colorEnabled) sizes.colorBytes = maxColorBytes(c);
  if (c.depthEnabled) sizes.depthBytes = depthBytes(c);
  if (c.irEnabled) sizes.irBytes = depthBytes(c);
  s->m_pool = std::make_unique<FramePool>(sizes, o.poolDepth);
  return s;
}

K4aSource::~K4aSource() = default;

SourceHealth K4aSource::health() const noexcept {
  SourceHealth h;
  h.connected = m_connected.load();
  h.losses = m_losses.load();
  h.reopens = m_reopens.load();
  h.timeouts = m_timeouts.load();
  h.lostAtNs = m_lostAtNs.load();
  h.reopenedAtNs = m_reopenedAtNs.load();
  h.temperatureC = m_temperatureC.load();
  h.syncJacks = {true, m_syncIn.load(), m_syncOut.load()};
  return h;
}

// The device failed a read: closed (its handle is dead; the SDK's handle of an unplugged device
// never works again), to be looked for again from the next read on.
ReadStatus K4aSource::lost(const char* why) noexcept {
  Device& dev = *m_device;
  if (dev.started) dev.api->device_stop_cameras(dev.handle);
  dev.api->device_close(dev.handle);
  dev.handle = nullptr;
  dev.started = false;
  m_error = why;
  m_lostAtNs.store(monotonicNs());
  m_losses.fetch_add(1);
  m_connected.store(false);
  m_nextReopenNs = 0;
  return ReadStatus::NotReady;
}

// A lost device: at most every reopenIntervalMs, look for its serial and restart it in the same
// modes. Sleeps out the interval otherwise, so that the capture thread does not spin.
ReadStatus K4aSource::reopen() noexcept {
  const std::int64_t now = monotonicNs();
  if (now < m_nextReopenNs) {
    const std::int64_t waitNs = m_nextReopenNs - now;
    const timespec ts{0, static_cast<long>(std::min<std::int64_t>(waitNs, 999'999'999))};
    nanosleep(&ts, nullptr);
    return ReadStatus::NotReady;
  }
  m_nextReopenNs = now + static_cast<std::int64_t>(m_options.reopenIntervalMs) * 1'000'000;
  Device& dev = *m_device;
  try {  // a reopen allocates (serials); it is not the steady state
    uint32_t count = 0;
    std::string seen;
    k4a_device_t d = openBySerial(*dev.api, m_info.device.serial, count, seen);
    if (d == nullptr) return ReadStatus::NotReady;
    const k4a_device_configuration_t cfg = sdkConfiguration(m_info.config);
    if (dev.api->device_start_cameras(d, &cfg) != K4A_RESULT_SUCCEEDED) {
      dev.api->device_close(d);
      m_error = "k4a: " + m_info.device.serial + ": found again, but the SDK refused to restart it";
      return ReadStatus::NotReady;
    }
    dev.handle = d;
    dev.started = true;
    // The cables may have moved while it was away (DeviceStatus's sync state reads these).
    bool in = false, out = false;
    if (dev.api->device_get_sync_jack(d, &in, &out) == K4A_RESULT_SUCCEEDED) {
      m_syncIn.store(in);
      m_syncOut.store(out);
    }
  } catch (...) {
    return ReadStatus::NotReady;
  }
  m_reopenedAtNs.store(monotonicNs());
  m_reopens.fetch_add(1);
  m_connected.store(true);
  return ReadStatus::NotReady;  // the next read waits for its first capture
}

ReadStatus K4aSource::next(PooledCapture& out) noexcept {
  const k4a::Api& api = *m_device->api;
  if (m_device->handle == nullptr) return reopen();
  k4a_capture_t cap = nullptr;
  switch (api.device_get_capture(m_device->handle, &cap, m_options.captureTimeoutMs)) {
    case K4A_WAIT_RESULT_SUCCEEDED:
      break;
    case K4A_WAIT_RESULT_TIMEOUT:
      m_error = "k4a: no capture within the timeout";
      m_timeouts.fetch_add(1);
      return ReadStatus::NotReady;
    case K4A_WAIT_RESULT_FAILED:
      return lost("k4a: device lost (K4A_WAIT_RESULT_FAILED)");
  }
  FrameHandle frame = m_pool->acquire();
  if (!frame) {
    api.capture_release(cap);
    ++m_counters.dropped;
    return ReadStatus::PoolExhausted;
  }
  Capture c;
  std::int64_t hostNs = 0;
  bool incomplete = false;
  auto copy = [&](k4a_image_t img, std::span<std::uint8_t> dst, ImageView& v) {
    if (img == nullptr) {
      incomplete = incomplete || !dst.empty();
      return;
    }
    if (dst.empty()) {  // not wanted (the SDK gives IR with every depth mode)
      api.image_release(img);
      return;
    }
    const size_t n = api.image_get_size(img);
    if (n <= dst.size()) {
      std::memcpy(dst.data(), api.image_get_buffer(img), n);
      v = {dst.data(),
           n,
           api.image_get_width_pixels(img),
           api.image_get_height_pixels(img),
           api.image_get_stride_bytes(img),
           static_cast<std::int64_t>(api.image_get_device_timestamp_usec(img))};
      hostNs = static_cast<std::int64_t>(api.image_get_system_timestamp_nsec(img));
    } else {
      ++m_counters.corruptBlocks;
    }
    api.image_release(img);
  };
  // The SDK's device temperature at the capture (k4a_capture_get_temperature_c; NAN if unknown).
  m_temperatureC.store(api.capture_get_temperature_c(cap));
  FrameBuffer& fb = frame.buffer();
  copy(api.capture_get_color_image(cap), fb.color, c.color);
  copy(api.capture_get_depth_image(cap), fb.depth, c.depth);
  copy(api.capture_get_ir_image(cap), fb.ir, c.ir);
  api.capture_release(cap);
  if (incomplete) ++m_counters.incompleteCaptures;
  c.deviceTimestampUs = c.color.present() ? c.color.deviceTimestampUs : c.depth.deviceTimestampUs;
  c.hostTimestampNs = hostNs;
  const std::int64_t period = framePeriodUs(m_info.config.fps);
  if (m_haveLast && c.deviceTimestampUs <= m_lastUs) ++m_counters.timestampBackwards;
  if (m_haveLast && c.deviceTimestampUs - m_lastUs > period + period / 2) {
    c.droppedBefore =
        static_cast<std::uint32_t>((c.deviceTimestampUs - m_lastUs + period / 2) / period - 1);
    m_counters.timestampGaps += c.droppedBefore;
    m_counters.dropped += c.droppedBefore;
  }
  m_haveLast = true;
  m_lastUs = c.deviceTimestampUs;
  c.sequence = m_sequence++;
  ++m_counters.captures;
  out.capture = c;
  out.frame = std::move(frame);
  return ReadStatus::Ok;
}

std::size_t K4aSource::drainEvents(std::span<DataEvent>) noexcept {
  return 0;  // IMU: not started
}

}  // namespace nasion::hal
