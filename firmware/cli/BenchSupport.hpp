// Timing helpers shared by the `nasion bench` subcommands.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"

namespace nasion::cli {

template <class F>
double msPerCall(long n, F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < n; ++i) f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() /
         static_cast<double>(n);
}

int benchCore(long iterations);
int benchJpeg(long repetitions);
int benchPlayback(long captures, const std::string& dir);
int benchDds(long samples, const std::string& configPath);
int benchIgtl(long poses);
int benchSynth(long pairs, const std::string& dir);
int benchAccuracy(int subjects, double durationS, const std::string& dir, bool reuse, int from = 0,
                  bool discardRecordings = false);
int benchPipeline(double durationS, const std::string& dir);
int benchEnrollFit(const std::vector<std::string>& phms, const std::string& outDir,
                   double priorWeight);
int benchSpeed(double durationS, const std::string& dir);
int benchEnroll(int subjects, int from, double durationS, const std::string& dir);

// The 1080p protocol session of subject `id` (seed 100 + id, a TMS pulse every 2 s), generated
// into DIR/protocol-sNN-Ts once and reused: the benchmarks share it.
core::Expected<std::string> protocolSession(const std::string& dir, int id, double durationS,
                                            landmarks::Detector& det);

}  // namespace nasion::cli
