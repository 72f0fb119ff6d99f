#include "nasion/hal/camera/OpenSource.hpp"

#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#if NASION_HAVE_K4A
#include "nasion/hal/camera/k4a/K4aSource.hpp"
#endif

namespace nasion::hal {

namespace {

core::Expected<std::unique_ptr<CaptureSource>> openLive(const SourceSpec& spec) {
#if NASION_HAVE_K4A
  if (core::Status lib = K4aSource::libraryStatus(); !lib.ok()) {
    return core::makeError("camera " +
                           (spec.serial.empty() ? std::string("(first)") : spec.serial) +
                           ": live devices need libk4a: " + lib.error().message);
  }
  K4aSourceOptions o;
  o.serial = spec.serial;
  o.config = spec.config;
  o.poolDepth = spec.poolDepth;
  auto s = K4aSource::open(o);
  if (!s.ok()) return s.error();
  return std::unique_ptr<CaptureSource>(std::move(s.value()));
#else
  return core::makeError("camera " + (spec.serial.empty() ? std::string("(first)") : spec.serial) +
                         ": live devices need the Azure Kinect SDK (libk4a), which this build "
                         "does not have; replay a recording instead");
#endif
}

}  // namespace

core::Status liveCapturesStatus() {
#if NASION_HAVE_K4A
  return K4aSource::libraryStatus();
#else
  return core::makeError(
      "this build has no live camera backend (built without the Azure Kinect SDK's headers)");
#endif
}

core::Expected<std::vector<AttachedDevice>> listLiveDevices() {
#if NASION_HAVE_K4A
  return listK4aDevices();
#else
  return liveCapturesStatus().error();
#endif
}

bool liveCapturesAvailable() noexcept {
  try {
    return liveCapturesStatus().ok();
  } catch (...) {  // a message that could not be allocated: not available either way
    return false;
  }
}

core::Expected<std::unique_ptr<CaptureSource>> openCaptureSource(const SourceSpec& spec) {
  if (spec.kind == SourceKind::Live) return openLive(spec);
  RecordedSourceOptions o;
  o.poolDepth = spec.poolDepth;
  auto s = RecordedSource::open(spec.path, o);
  if (!s.ok()) return s.error();
  return std::unique_ptr<CaptureSource>(std::move(s.value()));
}

}  // namespace nasion::hal
