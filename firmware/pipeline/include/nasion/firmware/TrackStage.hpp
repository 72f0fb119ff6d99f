// The tracking stage: a capture pair in, a pose out. Decodes only the image regions the tracker
// asks for (MJPEG ROI decode with restart markers; the whole frame at half resolution to acquire)
// and hands them with the depth images to tracking/track. Buffers are sized at construction.
// Used by `nasion track` (offline) and by the appliance.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nasion/firmware/session/Session.hpp"
#include "nasion/hal/camera/CapturePairer.hpp"
#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/tracking/core/Rig.hpp"
#include "nasion/tracking/track/Tracker.hpp"

namespace nasion::firmware {

// The tracker's view of a rig from the two devices' calibrations and rig.json. A calibration
// that has no intrinsics for the mode (a sensor size that is not the Kinect's) is an error naming
// `sources[d]` (the recording or device the calibration came from) and the field.
core::Expected<track::RigViews> rigViews(const core::DeviceCalibration cal[2],
                                         const core::RigCalibration& rig,
                                         core::ColorResolution color, core::DepthMode depth,
                                         const std::string sources[2]);
// The same for an opened session, in the master recording's modes.
core::Expected<track::RigViews> rigViews(const Session& s);

struct StageTimes {
  double decodeMs = 0, trackMs = 0;
};

class TrackStage {
 public:
  TrackStage(const track::TrackerConfig& config, const track::RigViews& views,
             const phm::HeadModel& phm, landmarks::Detector& detector);
  // Either capture may lack color or depth (a degraded pair); a missing subordinate is allowed.
  track::TrackResult process(const hal::Capture* master, const hal::Capture* subordinate,
                             StageTimes* times = nullptr) noexcept;
  track::Tracker& tracker() noexcept { return m_tracker; }
  std::uint64_t decodeErrors() const noexcept { return m_decodeErrors; }

 private:
  track::RigViews m_views;
  track::Tracker m_tracker;
  hal::jpeg::Decoder m_decoder;
  std::vector<std::uint8_t> m_gray[2];
  std::uint64_t m_decodeErrors = 0;
};

}  // namespace nasion::firmware
