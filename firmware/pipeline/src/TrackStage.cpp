#include "nasion/firmware/TrackStage.hpp"

#include <algorithm>
#include <chrono>

namespace nasion::firmware {

core::Expected<track::RigViews> rigViews(const core::DeviceCalibration cal[2],
                                         const core::RigCalibration& rig,
                                         core::ColorResolution color, core::DepthMode depth,
                                         const std::string sources[2]) {
  track::RigViews v;
  const core::Se3 colorTref[2] = {core::Se3(), rig.ref_T_sub.inverse()};
  for (int d = 0; d < 2; ++d) {
    auto Kc = core::colorModeIntrinsics(cal[d].color, color);
    if (!Kc.ok()) return core::makeError(sources[d] + ": calibration: " + Kc.error().message);
    auto Kd = core::depthModeIntrinsics(cal[d].depth, depth);
    if (!Kd.ok()) return core::makeError(sources[d] + ": calibration: " + Kd.error().message);
    v.color[d].K = *Kc;
    v.color[d].cam_T_ref = colorTref[d];
    v.depth[d].K = *Kd;
    v.depth[d].cam_T_ref = cal[d].color_T_depth().inverse() * colorTref[d];
  }
  return v;
}

core::Expected<track::RigViews> rigViews(const Session& s) {
  const std::string sources[2] = {s.paths.master, s.paths.subordinate};
  return rigViews(s.calibration, s.rig, s.masterConfig().colorResolution,
                  s.masterConfig().depthMode, sources);
}

TrackStage::TrackStage(const track::TrackerConfig& config, const track::RigViews& views,
                       const phm::HeadModel& phm, landmarks::Detector& detector)
    : m_views(views),
      m_tracker(config, views, phm, detector),
      m_decoder(std::max(views.color[0].K.width, views.color[1].K.width)) {
  std::size_t pixels = 0;
  for (int c = 0; c < 2; ++c) {
    m_gray[c].resize(static_cast<std::size_t>(views.color[c].K.width) * views.color[c].K.height);
    pixels = std::max(pixels, m_gray[c].size());
  }
  // An MJPEG frame of the mode is well under a byte per pixel (1080p: about 0.2).
  m_decoder.reserve(pixels);
}

track::TrackResult TrackStage::process(const hal::Capture* master, const hal::Capture* subordinate,
                                       StageTimes* times) noexcept {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const hal::Capture* cap[2] = {master, subordinate};
  const std::int64_t tUs = master != nullptr
                               ? master->deviceTimestampUs
                               : (subordinate != nullptr ? subordinate->deviceTimestampUs : 0);
  track::CameraInput in[2];
  for (int c = 0; c < 2; ++c) {
    if (cap[c] != nullptr && cap[c]->depth.present()) in[c].depth = cap[c]->depth.u16();
  }
  // Without a prediction, the depth may find the head where it was last seen: then the regions
  // come from that pose and the detector does not run (Tracker::reacquireFromDepth).
  m_tracker.reacquireFromDepth(tUs, in);
  track::Roi rois[2];
  m_tracker.planRois(tUs, rois);
  for (int c = 0; c < 2; ++c) {
    if (cap[c] == nullptr) continue;
    const hal::Capture& k = *cap[c];
    if (!k.color.present() || !rois[c].wanted) continue;
    const std::span<const std::uint8_t> jpeg(k.color.data, k.color.size);
    hal::jpeg::DecodeResult r;
    if (rois[c].scale == 2) {
      const int w = (m_views.color[c].K.width + 1) / 2;
      r = m_decoder.decodeScaled(jpeg, 2, hal::jpeg::PixelFormat::Gray8, m_gray[c].data(),
                                 m_gray[c].size(), w);
      if (r.status == hal::jpeg::DecodeStatus::Ok) {
        in[c].gray = {m_gray[c].data(), r.width, r.height, w};
        in[c].scale = 2;
      }
    } else {
      const hal::jpeg::Rect roi{rois[c].x, rois[c].y, rois[c].width, rois[c].height};
      // Stride: the widest region the decoder may return (widened to the iMCU boundary).
      const int stride = rois[c].width + 32;
      r = m_decoder.decodeRegion(jpeg, roi, hal::jpeg::PixelFormat::Gray8, m_gray[c].data(),
                                 m_gray[c].size(), stride);
      if (r.status == hal::jpeg::DecodeStatus::Ok) {
        in[c].gray = {m_gray[c].data(), r.width, r.height, stride};
        in[c].offsetX = r.region.x;
        in[c].offsetY = r.region.y;
      }
    }
    if (r.status == hal::jpeg::DecodeStatus::Ok)
      in[c].color = true;
    else
      ++m_decodeErrors;
  }
  const auto t1 = Clock::now();
  const track::TrackResult res = m_tracker.track(tUs, in);
  if (times) {
    times->decodeMs = std::chrono::duration<double, std::milli>(t1 - t0).count();
    times->trackMs = std::chrono::duration<double, std::milli>(Clock::now() - t1).count();
  }
  return res;
}

}  // namespace nasion::firmware
