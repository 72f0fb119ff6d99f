// The sensor model of the synthetic Azure Kinects: what a device makes of the noise-free render of
// the scene. Depth (time of flight): range noise growing with distance, a bias on skin and hair,
// flying pixels at depth edges, no return at grazing incidence or outside the operating range,
// 1 mm quantisation, and an active-IR amplitude image. Color: read and shot noise, exposure gain,
// motion blur. Frame drops. Defaults and their sources: sim/README.md.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "nasion/sim/raster/Raster.hpp"

namespace nasion::sim {

// Every realism parameter, with its default (sources in sim/README.md).
struct SensorOptions {
  // Depth (time of flight).
  double depthNoiseAMm = 0.5;  // sigma(z) = a + b (z / 1 m)^2
  double depthNoiseBMm = 0.5;
  double depthSkinBiasMm = 2.0;        // systematic offset on skin and hair (subsurface scattering)
  double depthMaxIncidenceDeg = 80.0;  // invalid beyond this angle between ray and surface normal
  double flyingJumpMm = 30.0;          // a depth edge: neighbours differing by more than this
  double flyingProbability = 0.5;      // chance an edge pixel is a mixed (flying) pixel
  double depthMinMm = 500.0;           // NFOV unbinned operating range
  double depthMaxMm = 3860.0;
  // Color.
  double colorReadNoise = 1.5;   // DN (8-bit), sigma of the signal-independent noise
  double colorShotNoise = 0.04;  // DN per DN of signal: sigma^2 = read^2 + shot * I
  double exposure = 1.0;         // gain on the rendered radiance
  int jpegQuality = 90;
  double motionBlurMs = 0.0;  // exposure time integrated over (0: off)
};

// ---- color ---------------------------------------------------------------------------------

// A still image through the color sensor: radiance (RGB, 0..255 at unit exposure) times the
// exposure, plus read and shot noise from stream `seed`, into 8-bit pixels (out is resized).
void exposeStatic(std::span<const float> radiance, const SensorOptions& s, std::uint64_t seed,
                  std::vector<std::uint8_t>& out);

// Read and shot noise from stream `seed` on every pixel of `rgb` (3 bytes per pixel, stride
// 3 * r.width()) that a surface of r covers, within r's dirty rectangle.
void addColorNoise(const Rasterizer& r, const SensorOptions& s, std::uint64_t seed,
                   std::uint8_t* rgb);

// Motion blur: the color exposure as kSamples renders over motionBlurMs, centred on the frame
// time, averaged. Sized once (bytes of one image); off when motionBlurMs is 0.
class MotionBlur {
 public:
  static constexpr int kSamples = 3;
  MotionBlur(const SensorOptions& s, std::size_t bytes);
  bool on() const noexcept { return m_exposureMs > 0; }
  // Offset of sample k (0..kSamples-1) from the frame time, s.
  double offsetS(int k) const noexcept {
    return (static_cast<double>(k) / (kSamples - 1) - 0.5) * m_exposureMs * 1e-3;
  }
  void clear() noexcept;
  void add(const std::uint8_t* rgb) noexcept;
  // Writes the average of the samples added since clear() (kSamples of them) into rgb.
  void average(std::uint8_t* rgb) const noexcept;

 private:
  double m_exposureMs;
  std::vector<float> m_sum;
};

// ---- depth and IR --------------------------------------------------------------------------

// What each depth pixel sees before the sensor model, row-major width x height.
struct DepthScene {
  int width = 0, height = 0;
  std::span<const float> zMm;             // noise-free camera z of the surface, mm; 0: none
  std::span<const float> cosIncidence;    // |cos| of the angle between the ray and the normal
  std::span<const std::uint8_t> skin;     // 1 on skin and hair (subsurface scattering)
  std::span<const Eigen::Vector3f> rays;  // unit viewing rays; zero outside the lens model
};

// The depth image (mm, 0: no return) and the active-IR amplitude image, noise from stream `seed`.
void senseDepth(const DepthScene& in, const SensorOptions& s, std::uint64_t seed,
                std::uint16_t* depthMm, std::uint16_t* ir);

// ---- frame drops ---------------------------------------------------------------------------

struct DropWindow {
  int device = 1;  // 0 master, 1 subordinate
  double startS = 0, durationS = 0;
};

// Whether `device` drops its capture of `frame` at session time tS (s): inside one of its windows,
// or, on the subordinate, at random with randomDropProbability (a function of seed and frame).
bool dropped(std::span<const DropWindow> drops, double randomDropProbability, std::uint64_t seed,
             int device, double tS, std::int64_t frame);

}  // namespace nasion::sim
