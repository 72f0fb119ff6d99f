// One synthetic Azure Kinect: the scene (the subject on its motion, the occluders, the wall)
// rasterised through the device's own lens models (its factory calibration, sim/scene/Rig.hpp),
// shaded, and turned into color, depth and IR images by the sensor model (sim/sensor).
#pragma once

#include <cstdint>
#include <functional>

#include "nasion/sim/raster/Raster.hpp"
#include "nasion/sim/scene/Rig.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/CameraModel.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::sim {

// The renderer of one device (0 master, 1 subordinate), used by writeSession, the tests and the
// benchmark. Allocates at construction only.
class DeviceRenderer {
 public:
  DeviceRenderer(const Rig& rig, int device, const SessionOptions& o, const Subject& subject);
  ~DeviceRenderer();
  DeviceRenderer(const DeviceRenderer&) = delete;
  DeviceRenderer& operator=(const DeviceRenderer&) = delete;

  // The head's and the torso's pose (ref_T_head, ref_T_torso) at session time t (s).
  using PoseAt = std::function<void(double t, core::Se3& ref_T_head, core::Se3& ref_T_torso)>;
  // Renders the frame at session time tS (s); noise is seeded by (seed, device, frame); motion
  // blur samples poseAt around tS. Results stay valid until the next call.
  void render(double tS, std::int64_t frame, const PoseAt& poseAt);
  const std::uint8_t* colorRgb() const noexcept;  // width x height x 3
  const std::uint16_t* depthMm() const noexcept;  // 640 x 576
  const std::uint16_t* ir() const noexcept;
  const core::Intrinsics& colorIntrinsics() const noexcept;
  const core::Intrinsics& depthIntrinsics() const noexcept;
  // The color camera's G-buffer of the last render (before noise), for tests.
  const Rasterizer& colorRaster() const noexcept;
  const Rasterizer& depthRaster() const noexcept;
  // Moves the device: its color camera to ref_T_color (its depth camera with it, by its factory
  // color_T_depth). Rebuilds the wall's tables (a few hundred ms); the next render sees it.
  void moveTo(const core::Se3& ref_T_color);
  // S_ref -> this device's color camera.
  const core::Se3& color_T_ref() const noexcept;
  const core::Se3& depth_T_ref() const noexcept;

  struct Impl;

 private:
  Impl* m_impl;
};

}  // namespace nasion::sim
