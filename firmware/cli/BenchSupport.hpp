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
// securityDir: empty, or DDS Security's directory (the box publishes, the consumer receives).
int benchDds(long samples, const std::string& configPath, const std::string& securityDir = "");
int benchIgtl(long poses);
int benchSynth(long pairs, const std::string& dir);
struct AccuracyOptions {
  int subjects = 10;
  double durationS = 61;
  std::string dir = "/tmp/nasion-bench";
  bool reuse = false;  // evaluate the poses already tracked
  int from = 0;        // only subjects from..subjects-1
  bool discardRecordings = false;
  bool fusedOnly = false;  // the fused method only (not the study's methods)
  // Also track the fused rows with a rig.json calibrated (`nasion calibrate`) from a synthetic
  // calibration session of the same rig, instead of the true one.
  bool calibratedRig = false;
};
int benchAccuracy(const AccuracyOptions& o);
int benchPipeline(double durationS, const std::string& dir, bool live);
int benchEnrollFit(const std::vector<std::string>& phms, const std::string& outDir,
                   double priorWeight);
int benchSpeed(double durationS, const std::string& dir);
int benchBudget(double durationS, const std::string& dir);
int benchBudgetParts(const std::string& session);
int benchRobustness(double durationS, const std::string& dir, bool quick, int subjectId,
                    const std::string& csvPath, const std::string& only);
int benchEnroll(int subjects, int from, double durationS, const std::string& dir);

// The 1080p protocol session of subject `id` (seed 100 + id, a TMS pulse every 2 s), generated
// into DIR/protocol-sNN-Ts once and reused: the benchmarks share it.
core::Expected<std::string> protocolSession(const std::string& dir, int id, double durationS,
                                            landmarks::Detector& det);

}  // namespace nasion::cli
