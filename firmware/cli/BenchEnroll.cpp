// nasion bench enroll [--subjects N] [--from K] [--duration-s T] [--dir DIR]: per subject, a
// 1080p face scan (the facescan preset, seed 200 + id) enrolled by `nasion enroll` in a child
// process (its wall time and peak memory), the enrolled PHM against the true one (face RMS, 68
// landmarks, 10-20, F3, F4), and the subject's protocol session (seed 100 + id, shared with
// `bench accuracy`) tracked (fused) with the enrolled PHM and with the true one: the TMS target
// error of each.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "TargetFigures.hpp"
#include "TrackSession.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/enroll/ModelError.hpp"

namespace nasion::cli {

namespace {

// The face-scan session of subject id, generated into DIR/facescan-sNN once.
core::Expected<std::string> facescanSession(const std::string& dir, int id,
                                            landmarks::Detector& det) {
  char name[64];
  std::snprintf(name, sizeof name, "/facescan-s%02d", id);
  const std::string session = dir + name;
  if (std::filesystem::exists(session + "/subject.phm")) return session;
  std::fprintf(stderr, "nasion bench enroll: generating %s\n", session.c_str());
  auto subject = sim::makeSubject(sim::defaultAssets(), id, det);
  if (!subject.ok()) return subject.error();
  sim::SessionOptions o;
  o.outDir = session;
  o.preset = sim::Preset::Facescan;
  o.subject = id;
  o.seed = 200 + static_cast<std::uint64_t>(id);
  if (auto s = sim::writeSession(o, *subject); !s.ok()) return s.error();
  if (auto s = phm::savePhm(subject->model, session + "/subject.phm"); !s.ok()) return s.error();
  return session;
}

struct ChildRun {
  int status = -1;
  double seconds = 0, peakMb = 0;
};

// Runs this program with args; its wall time and peak resident memory (wait4's rusage).
ChildRun runSelf(const std::vector<std::string>& args) {
  ChildRun r;
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::string self = "/proc/self/exe";
    argv.push_back(self.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  if (pid < 0) return r;
  int st = 0;
  rusage ru{};
  if (wait4(pid, &st, 0, &ru) < 0) return r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.peakMb = static_cast<double>(ru.ru_maxrss) / 1024.0;
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// The protocol session tracked (fused) with phmPath: the target error against the true model.
core::Expected<TargetFigures> trackedTargetError(
    const std::string& session, const std::string& phmPath, const std::string& csvPath,
    const phm::HeadModel& model, const phm::HeadModel& truthModel,
    const std::vector<eval::Sample>& truth, double& failurePct) {
  TrackSessionOptions to;
  to.sessionDir = session;
  to.phmPath = phmPath;
  std::string csv;
  TrackSummary sum;
  if (auto s = trackSession(to, csv, &sum); !s.ok()) return s.error();
  std::ofstream(csvPath) << csv;
  failurePct = sum.pairs ? 100.0 * static_cast<double>(sum.pairs - sum.valid) /
                               static_cast<double>(sum.pairs)
                         : 100.0;
  auto est = eval::loadSamples(csvPath);
  if (!est.ok()) return est.error();
  return targetFigures(&model, truthModel, *est, truth);
}

}  // namespace

int benchEnroll(int subjects, int from, double durationS, const std::string& dir) {
  const auto fail = [](const std::string& m) {
    std::fprintf(stderr, "nasion bench enroll: %s\n", m.c_str());
    return 1;
  };
  std::filesystem::create_directories(dir);
  auto det = landmarks::Detector::create();
  if (!det.ok()) return fail(det.error().message);
  std::printf("%-14s %6s %7s %8s %7s %7s %7s %6s %6s | %-23s | %-23s %6s\n", "subject", "time_s",
              "peak_MB", "face_rms", "lm_med", "1020med", "1020max", "F3", "F4",
              "target enrolled med/p95/max", "target true med/p95/max", "fail%");
  for (int id = from; id < from + subjects; ++id) {
    auto scan = facescanSession(dir, id, **det);
    if (!scan.ok()) return fail(scan.error().message);
    auto protocol = protocolSession(dir, id, durationS, **det);
    if (!protocol.ok()) return fail(protocol.error().message);
    const std::string enrolled = *scan + "/enrolled.phm";
    const ChildRun run = runSelf({"enroll", *scan, "--out", enrolled, "--quiet"});
    if (run.status != 0)
      return fail(*scan + ": nasion enroll exited with " + std::to_string(run.status));
    auto model = phm::loadPhm(enrolled);
    if (!model.ok()) return fail(model.error().message);
    firmware::SessionOptions so;
    so.recordings = false;
    so.truth = firmware::Load::Required;
    auto opened = firmware::Session::open(*protocol, so);
    if (!opened.ok()) return fail(opened.error().message);
    const phm::HeadModel& truthModel = *opened->phm;
    auto err = enroll::modelError(*model, truthModel);
    if (!err.ok()) return fail(err.error().message);
    double failEnrolled = 0, failTrue = 0;
    auto te = trackedTargetError(*protocol, enrolled, *protocol + "/poses-enrolled.csv", *model,
                                 truthModel, *opened->truth, failEnrolled);
    if (!te.ok()) return fail(te.error().message);
    auto tt = trackedTargetError(*protocol, std::string(), *protocol + "/poses-true.csv",
                                 truthModel, truthModel, *opened->truth, failTrue);
    if (!tt.ok()) return fail(tt.error().message);
    const auto& a = te->report.all;
    const auto& b = tt->report.all;
    char ta[64], tb[64];
    std::snprintf(ta, sizeof ta, "%.2f / %.2f / %.2f", a.medianMm, a.p95Mm, a.maxMm);
    std::snprintf(tb, sizeof tb, "%.2f / %.2f / %.2f", b.medianMm, b.p95Mm, b.maxMm);
    std::printf("%-14s %6.1f %7.0f %8.3f %7.2f %7.2f %7.2f %6.2f %6.2f | %-23s | %-23s %6.2f\n",
                truthModel.subjectId.c_str(), run.seconds, run.peakMb, err->faceRmsMm,
                err->landmarks.medianMm, err->tenTwenty.medianMm, err->tenTwenty.maxMm, err->f3Mm,
                err->f4Mm, ta, tb, failEnrolled);
    std::printf("  enrolled: %zu frames > 5 mm of %zu; true: %.2f %% failures\n",
                te->report.framesOver5Mm, te->report.frames, failTrue);
    std::fflush(stdout);
  }
  std::printf(
      "(mm; enrollment wall time and peak RSS of `nasion enroll` on a 19 s 1080p face scan; "
      "targets: face RMS <= 0.8, landmarks median <= 2, 10-20 median <= 6 and max <= 12; target "
      "error with the enrolled PHM median <= 1.5, p95 <= 3.0)\n");
  return 0;
}

}  // namespace nasion::cli
