// nasion bench synth: how fast the synthetic generator writes sessions (issue 4 target: at least
// 10 capture pairs/s at 1080p on one core). The process is single-threaded.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "BenchSupport.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"

namespace nasion::cli {

int benchSynth(long pairs, const std::string& dir) {
  auto det = landmarks::Detector::create();
  if (!det.ok()) {
    std::fprintf(stderr, "nasion bench synth: %s\n", det.error().message.c_str());
    return 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto subject = sim::makeSubject(sim::defaultAssets(), 0, *det.value());
  if (!subject.ok()) {
    std::fprintf(stderr, "nasion bench synth: %s\n", subject.error().message.c_str());
    return 1;
  }
  const double buildS =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("subject build (scan annotation with dlib, warp, 10-20): %.2f s\n", buildS);
  std::printf("%-8s %8s %10s %12s %14s\n", "color", "pairs", "pairs/s", "ms/pair", "MB/s written");
  for (const auto res : {core::ColorResolution::R720p, core::ColorResolution::R1080p,
                         core::ColorResolution::R2160p}) {
    sim::SessionOptions o;
    o.outDir = dir + "/nasion-bench-synth";
    o.preset = sim::Preset::Protocol;
    o.color = res;
    o.durationS = static_cast<double>(pairs) / 30.0;
    const auto t1 = std::chrono::steady_clock::now();
    if (auto s = sim::writeSession(o, *subject); !s.ok()) {
      std::fprintf(stderr, "nasion bench synth: %s\n", s.error().message.c_str());
      return 1;
    }
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    const double bytes =
        static_cast<double>(std::filesystem::file_size(o.outDir + "/master.mkv") +
                            std::filesystem::file_size(o.outDir + "/subordinate.mkv"));
    std::printf("%-8s %8ld %10.1f %12.1f %14.1f\n", core::toString(res), pairs,
                static_cast<double>(pairs) / sec, 1e3 * sec / static_cast<double>(pairs),
                bytes / sec / 1e6);
    std::filesystem::remove_all(o.outDir);
  }
  return 0;
}

}  // namespace nasion::cli
