// nasion bench playback | jpeg: speed of recording playback and MJPEG decode. Prints figures;
// never asserts on time (ARCHITECTURE.md, section 8).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/hal/camera/mkv/MkvWriter.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"

namespace nasion::cli {

namespace {

using namespace nasion::hal;  // NOLINT(google-build-using-namespace)
using Clock = std::chrono::steady_clock;

// A camera-like RGB frame: smooth shading, edges and sensor noise, so that JPEG sizes and decode
// times are those of real content rather than of a flat test pattern.
std::vector<std::uint8_t> cameraLikeImage(int w, int h) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 6.0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double u = static_cast<double>(x) / w, v = static_cast<double>(y) / h;
      const double face =
          std::exp(-((u - 0.5) * (u - 0.5) / 0.02 + (v - 0.45) * (v - 0.45) / 0.04));
      const double base =
          60 + 120 * face + 30 * std::sin(40 * u) * std::cos(25 * v) + ((x / 97 + y / 61) % 2) * 25;
      for (int c = 0; c < 3; ++c) {
        const double val = base * (0.8 + 0.15 * c) + noise(rng);
        rgb[(static_cast<std::size_t>(y) * w + x) * 3 + c] =
            static_cast<std::uint8_t>(std::clamp(val, 0.0, 255.0));
      }
    }
  }
  return rgb;
}

}  // namespace

int benchJpeg(long repetitions) {
  std::printf(
      "nasion bench jpeg: libjpeg-turbo %s decode, one thread, %ld repetitions per figure\n",
      "(libjpeg API)", repetitions);
  std::printf("%-10s %-34s %10s %10s\n", "frame", "decode", "ms", "x full");
  for (const auto& dims : {std::pair{3840, 2160}, std::pair{1280, 720}}) {
    const int w = dims.first;
    const int h = dims.second;
    const auto rgb = cameraLikeImage(w, h);
    const auto jpg = jpeg::encode(rgb.data(), w, h, w * 3, jpeg::PixelFormat::Rgb24, 90);
    std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 3);
    jpeg::Decoder d;
    const std::string frame = std::to_string(w) + "x" + std::to_string(h);
    std::printf("%-10s %-34s %10.0f KiB\n", frame.c_str(), "(compressed size, quality 90)",
                static_cast<double>(jpg.size()) / 1024.0);
    auto time = [&](auto&& f) {
      f();  // warm-up
      return msPerCall(repetitions, f);
    };
    const double full =
        time([&] { d.decode(jpg, jpeg::PixelFormat::Rgb24, out.data(), out.size(), w * 3); });
    auto row = [&](const char* name, double ms) {
      std::printf("%-10s %-34s %10.2f %10.2f\n", frame.c_str(), name, ms, full / ms);
    };
    row("full, RGB", full);
    row("full, gray",
        time([&] { d.decode(jpg, jpeg::PixelFormat::Gray8, out.data(), out.size(), w); }));
    for (int den : {2, 4, 8}) {
      const std::string name = "scaled 1/" + std::to_string(den) + ", RGB";
      row(name.c_str(), time([&] {
            d.decodeScaled(jpg, den, jpeg::PixelFormat::Rgb24, out.data(), out.size(), w * 3);
          }));
    }
    const jpeg::Rect face{w / 2 - 256, h / 2 - 256, 512, 512};
    row("ROI 512x512 around the face, RGB", time([&] {
          d.decodeRegion(jpg, face, jpeg::PixelFormat::Rgb24, out.data(), out.size(), w * 3);
        }));
    row("ROI 512x512 around the face, gray", time([&] {
          d.decodeRegion(jpg, face, jpeg::PixelFormat::Gray8, out.data(), out.size(), w);
        }));
    // The same frame with a restart marker at every MCU row: the ROI decode cuts the
    // entropy-coded data and decodes only the rows it needs.
    const auto rst = jpeg::encode(rgb.data(), w, h, w * 3, jpeg::PixelFormat::Rgb24, 90, 1);
    const double fullRst =
        time([&] { d.decode(rst, jpeg::PixelFormat::Rgb24, out.data(), out.size(), w * 3); });
    std::printf("%-10s %-34s %10.2f %10.2f  (%.0f KiB)\n", frame.c_str(),
                "restart markers: full, RGB", fullRst, full / fullRst,
                static_cast<double>(rst.size()) / 1024.0);
    const double roiRst = time([&] {
      d.decodeRegion(rst, face, jpeg::PixelFormat::Rgb24, out.data(), out.size(), w * 3);
    });
    std::printf("%-10s %-34s %10.2f %10.2f  (x full of the same frame: %.2f)\n", frame.c_str(),
                "restart markers: ROI 512x512, RGB", roiRst, full / roiRst, fullRst / roiRst);
  }
  return 0;
}

int benchPlayback(long captures, const std::string& dir) {
  DeviceConfig c;
  c.colorResolution = ColorResolution::R2160p;
  c.depthMode = DepthMode::NfovUnbinned;
  c.irEnabled = false;
  c.imuEnabled = true;
  const auto size = core::imageSize(c.colorResolution);
  const auto rgb = cameraLikeImage(size.width, size.height);
  const auto jpg = jpeg::encode(rgb.data(), size.width, size.height, size.width * 3,
                                jpeg::PixelFormat::Rgb24, 90);
  std::vector<std::uint16_t> depth(std::size_t{640} * 576);
  for (std::size_t i = 0; i < depth.size(); ++i)
    depth[i] = static_cast<std::uint16_t>(500 + i % 700);

  const std::string path = dir + "/nasion-bench-playback-" + std::to_string(::getpid()) + ".mkv";
  mkv::RecordingSpec spec;
  spec.config = c;
  auto w = mkv::MkvWriter::create(path, spec);
  if (!w.ok()) {
    std::fprintf(stderr, "nasion bench playback: %s\n", w.error().message.c_str());
    return 1;
  }
  const auto t0 = Clock::now();
  for (long k = 0; k < captures; ++k) {
    Capture cap;
    const std::int64_t t = 1'000'000 + k * framePeriodUs(c.fps);
    cap.color = {jpg.data(), jpg.size(), 0, 0, 0, t};
    cap.depth = {reinterpret_cast<const std::uint8_t*>(depth.data()), depth.size() * 2, 0, 0, 0, t};
    if (auto s = (*w)->writeCapture(cap); !s.ok()) {
      std::fprintf(stderr, "nasion bench playback: %s\n", s.error().message.c_str());
      return 1;
    }
    for (int i = 0; i < 53; ++i) {  // the IMU runs at 1.6 kHz
      mkv::ImuSample s;
      s.accTimestampNs = static_cast<std::uint64_t>(t + std::int64_t{i} * 625) * 1000;
      (void)(*w)->writeImu(s);
    }
  }
  (void)(*w)->close();
  const double writeS = std::chrono::duration<double>(Clock::now() - t0).count();

  auto src = RecordedSource::open(path, {.requireCalibration = false});
  if (!src.ok()) {
    std::fprintf(stderr, "nasion bench playback: %s\n", src.error().message.c_str());
    return 1;
  }
  PooledCapture pc;
  DataEvent events[512];
  auto pass = [&] {
    long n = 0;
    while ((*src)->next(pc) == ReadStatus::Ok) {
      ++n;
      (*src)->drainEvents(events);
      pc.frame.reset();
    }
    (*src)->rewind();
    return n;
  };
  pass();  // warm the page cache
  const auto t1 = Clock::now();
  long total = 0;
  const int passes = 3;
  for (int p = 0; p < passes; ++p) total += pass();
  const double readS = std::chrono::duration<double>(Clock::now() - t1).count();
  const double mb =
      static_cast<double>(jpg.size() + depth.size() * 2) * static_cast<double>(total) / 1e6;
  std::printf(
      "nasion bench playback: 2160p MJPEG (%.0f KiB/frame) + NFOV unbinned depth + IMU, 30 fps, "
      "%ld captures\n",
      static_cast<double>(jpg.size()) / 1024.0, captures);
  std::printf("  write (libmatroska):                 %8.1f captures/s\n",
              static_cast<double>(captures) / writeS);
  std::printf(
      "  playback, one thread, no JPEG decode: %8.1f captures/s  (%.0f MB/s, file in page cache)\n",
      static_cast<double>(total) / readS, mb / readS);
  std::printf("  per capture:                          %8.3f ms\n",
              readS * 1e3 / static_cast<double>(total));
  ::unlink(path.c_str());
  return 0;
}

}  // namespace nasion::cli
