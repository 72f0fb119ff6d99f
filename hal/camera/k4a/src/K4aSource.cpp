// Live Azure Kinect capture through libk4a, resolved at run time (K4aApi.hpp).
#include "nasion/hal/camera/k4a/K4aSource.hpp"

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

}  // namespace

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
  const uint32_t count = api.device_get_installed_count();
  std::string seen;
  for (uint32_t i = 0; i < count && s->m_device->handle == nullptr; ++i) {
    k4a_device_t d = nullptr;
    if (api.device_open(i, &d) != K4A_RESULT_SUCCEEDED) continue;  // e.g. open in another process
    const std::string serial = serialOf(api, d);
    if (o.serial.empty() || serial == o.serial) {
      s->m_device->handle = d;
    } else {
      seen += (seen.empty() ? "" : ", ") + serial;
      api.device_close(d);
    }
  }
  if (s->m_device->handle == nullptr) {
    return makeError("k4a: no Azure Kinect" +
                     (o.serial.empty() ? std::string() : " with serial " + o.serial) + " (" +
                     std::to_string(count) + " attached" +
                     (seen.empty() ? std::string() : ": " + seen) + ")");
  }
  k4a_device_t d = s->m_device->handle;
  s->m_info.config = o.config;
  s->m_info.device.serial = serialOf(api, d);
  const std::string& name = s->m_info.device.serial;
  k4a_hardware_version_t v{};
  if (api.device_get_version(d, &v) == K4A_RESULT_SUCCEEDED) {
    s->m_info.device.colorFirmware = version(v.rgb);
    s->m_info.device.depthFirmware = version(v.depth);
  }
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
  if (api.device_get_sync_jack(d, &s->m_syncIn, &s->m_syncOut) != K4A_RESULT_SUCCEEDED)
    return makeError("k4a: " + name + ": cannot read the sync jacks");
  // The SDK refuses these too, without saying why to the caller; say it.
  if (c.syncMode == WiredSyncMode::Master && !s->m_syncOut)
    return makeError("k4a: " + name + ": the master needs a cable in its Sync Out jack");
  if (c.syncMode == WiredSyncMode::Subordinate && !s->m_syncIn)
    return makeError("k4a: " + name + ": the subordinate needs a cable in its Sync In jack");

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
  if (api.device_start_cameras(d, &cfg) != K4A_RESULT_SUCCEEDED) {
    return makeError("k4a: " + name + ": the SDK refused to start the cameras as " +
                     toString(c.syncMode) + " in " + toString(c.colorFormat) + " " +
                     core::toString(c.colorResolution) + ", depth " + core::toString(c.depthMode) +
                     ", " + std::to_string(c.fps) + " fps");
  }
  s->m_device->started = true;
  FrameSizes sizes;
  if (c.colorEnabled) sizes.colorBytes = maxColorBytes(c);
  if (c.depthEnabled) sizes.depthBytes = depthBytes(c);
  if (c.irEnabled) sizes.irBytes = depthBytes(c);
  s->m_pool = std::make_unique<FramePool>(sizes, o.poolDepth);
  return s;
}

K4aSource::~K4aSource() = default;

ReadStatus K4aSource::next(PooledCapture& out) noexcept {
  const k4a::Api& api = *m_device->api;
  k4a_capture_t cap = nullptr;
  switch (api.device_get_capture(m_device->handle, &cap, m_options.captureTimeoutMs)) {
    case K4A_WAIT_RESULT_SUCCEEDED:
      break;
    case K4A_WAIT_RESULT_TIMEOUT:
      m_error = "k4a: no capture within the timeout";
      return ReadStatus::Failed;
    case K4A_WAIT_RESULT_FAILED:
      m_error = "k4a: device lost";
      return ReadStatus::Failed;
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
