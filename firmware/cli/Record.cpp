// nasion record --config FILE --out SESSION_DIR [--duration-s T]: both live devices of the
// configuration into a session directory, in the Azure Kinect recording format (hal/camera/mkv:
// k4arecorder's Matroska layout, which the replay reads), with the configuration's rig.json and
// head model copied in, so that the session replays through `nasion run --replay` and `nasion
// track`. The devices are opened and started as `nasion run` does (the subordinate first); each
// is read and written on its capture thread of the thread table. SIGINT/SIGTERM end it cleanly.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "Commands.hpp"
#include "nasion/board/Board.hpp"
#include "nasion/firmware/Appliance.hpp"
#include "nasion/firmware/RecordStage.hpp"
#include "nasion/firmware/Threads.hpp"
#include "nasion/hal/camera/OpenSource.hpp"
#include "nasion/hal/camera/mkv/MkvWriter.hpp"

namespace nasion::cli {

namespace {

std::atomic<bool> g_stop{false};

extern "C" void onStopSignal(int) {
  g_stop.store(true);
}

struct RecordArgs {
  std::string configPath, outDir;
  double durationS = 0;
};

struct DeviceRecording {
  std::unique_ptr<hal::CaptureSource> source;
  std::unique_ptr<hal::mkv::MkvWriter> writer;
  std::string path, error;
  std::uint64_t written = 0, notReady = 0;
  std::int64_t firstUs = -1, lastUs = 0;
};

// The capture thread's body: reads until the duration (device time since the first capture),
// a stop, or a failure; each capture written at its device timestamps.
void recordDevice(DeviceRecording& d, double durationS) {
  hal::PooledCapture pc;
  while (!g_stop.load()) {
    const hal::ReadStatus st = d.source->next(pc);
    if (st == hal::ReadStatus::NotReady || st == hal::ReadStatus::Corrupt ||
        st == hal::ReadStatus::PoolExhausted) {
      ++d.notReady;  // a timeout or a device away (it is reopened): recording goes on
      continue;
    }
    if (st != hal::ReadStatus::Ok) {
      d.error = d.source->lastError();
      return;
    }
    const std::int64_t t = pc.capture.deviceTimestampUs;
    if (d.firstUs < 0) d.firstUs = t;
    if (durationS > 0 && static_cast<double>(t - d.firstUs) * 1e-6 > durationS) return;
    if (core::Status s = d.writer->writeCapture(pc.capture); !s.ok()) {
      d.error = d.path + ": " + s.error().message;
      return;
    }
    d.lastUs = t;
    ++d.written;
    pc.frame.reset();
  }
}

bool copyInto(const std::string& from, const std::string& to, const char* key) {
  std::error_code ec;
  std::filesystem::copy_file(from, to, std::filesystem::copy_options::overwrite_existing, ec);
  if (ec) {
    std::fprintf(stderr, "nasion record: %s '%s': cannot copy to %s: %s\n", key, from.c_str(),
                 to.c_str(), ec.message().c_str());
    return false;
  }
  return true;
}

// Opens the two devices (the subordinate first: the SDK's rule for wired sync) and a writer each.
int openDevices(const firmware::ApplianceConfig& cfg, const std::string& out,
                DeviceRecording (&dev)[2]) {
  const char* names[2] = {"master.mkv", "subordinate.mkv"};
  for (const int d : {1, 0}) {
    hal::SourceSpec spec;
    spec.kind = hal::SourceKind::Live;
    spec.serial = d == 0 ? cfg.input.masterSerial : cfg.input.subordinateSerial;
    spec.config = firmware::liveDeviceConfig(cfg.input, d);
    spec.poolDepth = 8;
    auto s = hal::openCaptureSource(spec);
    if (!s.ok()) {
      std::fprintf(stderr, "nasion record: %s: %s\n", cfg.source.c_str(),
                   s.error().message.c_str());
      return 1;
    }
    dev[d].source = std::move(s.value());
    const hal::SourceInfo& info = dev[d].source->info();
    // The master's trigger track stays empty: the edges come from the appliance's trigger line
    // (`nasion run --record`); a recording alone has none.
    dev[d].path = out + "/" + names[d];
    auto w = hal::mkv::MkvWriter::create(dev[d].path, firmware::recordingSpecOf(info, d == 0));
    if (!w.ok()) {
      std::fprintf(stderr, "nasion record: %s\n", w.error().message.c_str());
      return 1;
    }
    dev[d].writer = std::move(w.value());
  }
  return 0;
}

int record(const RecordArgs& a) {
  auto c = firmware::loadConfig(a.configPath);
  if (!c.ok()) {
    std::fprintf(stderr, "nasion record: %s\n", c.error().message.c_str());
    return 1;
  }
  const firmware::ApplianceConfig& cfg = *c;
  if (cfg.input.masterSerial.empty() || cfg.input.subordinateSerial.empty()) {
    return usageError("nasion record",
                      a.configPath +
                          ": needs source.master_serial and "
                          "source.subordinate_serial (`nasion devices` lists them)");
  }
  if (core::Status lib = hal::liveCapturesStatus(); !lib.ok()) {
    std::fprintf(stderr, "nasion record: live cameras are not available: %s\n",
                 lib.error().message.c_str());
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(a.outDir, ec);
  if (ec) {
    std::fprintf(stderr, "nasion record: %s: cannot create: %s\n", a.outDir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  if (!cfg.rigPath.empty() && !copyInto(cfg.rigPath, a.outDir + "/rig.json", "calibration.rig"))
    return 1;
  if (!cfg.phmPath.empty() && !copyInto(cfg.phmPath, a.outDir + "/subject.phm", "phm")) return 1;
  DeviceRecording dev[2];
  if (int rc = openDevices(cfg, a.outDir, dev); rc != 0) return rc;
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  const board::BoardSpec* b = board::findBoard(cfg.board);  // loadConfig checked it exists
  if (b == nullptr) return 1;
  const double durationS = a.durationS > 0 ? a.durationS : cfg.input.durationS;
  std::thread threads[2];
  threads[1] = firmware::startThread(firmware::ThreadId::CaptureSubordinate, *b,
                                     [&] { recordDevice(dev[1], durationS); });
  threads[0] = firmware::startThread(firmware::ThreadId::CaptureMaster, *b,
                                     [&] { recordDevice(dev[0], durationS); });
  threads[0].join();
  g_stop.store(true);  // the master's end ends the session
  threads[1].join();
  int rc = 0;
  for (int d = 0; d < 2; ++d) {
    if (core::Status s = dev[d].writer->close(); !s.ok() && dev[d].error.empty())
      dev[d].error = dev[d].path + ": " + s.error().message;
    const hal::SourceHealth h = dev[d].source->health();
    std::printf(
        "nasion record: %s: %s, %llu captures over %.2f s; %llu reads without a capture, "
        "%llu losses, %llu reopens%s%s\n",
        dev[d].path.c_str(), dev[d].source->info().device.serial.c_str(),
        static_cast<unsigned long long>(dev[d].written),
        dev[d].firstUs < 0 ? 0.0 : static_cast<double>(dev[d].lastUs - dev[d].firstUs) * 1e-6,
        static_cast<unsigned long long>(dev[d].notReady), static_cast<unsigned long long>(h.losses),
        static_cast<unsigned long long>(h.reopens), dev[d].error.empty() ? "" : ": ",
        dev[d].error.c_str());
    if (!dev[d].error.empty()) rc = 1;
  }
  return rc;
}

}  // namespace

Run addRecord(CLI::App& cmd) {
  auto a = std::make_shared<RecordArgs>();
  cmd.footer(
      "Records both live devices of a configuration (source.master_serial/subordinate_serial,\n"
      "the modes of source.*) into SESSION_DIR: master.mkv and subordinate.mkv in the Azure\n"
      "Kinect recording format (k4arecorder's Matroska layout; the master's with the TMS_TRIGGER\n"
      "track), plus the configuration's calibration.rig (rig.json) and phm (subject.phm), so\n"
      "that `nasion run --replay SESSION_DIR` replays it. Ends after --duration-s of device\n"
      "time (else source.duration_s, else at SIGINT/SIGTERM). A device lost meanwhile is\n"
      "reopened; what was written stays readable.\n"
      "Exit: 0 recorded, 1 bad input or a write failure, 2 bad usage or no libk4a.");
  cmd.add_option("--config", a->configPath, "the YAML configuration")
      ->type_name("FILE")
      ->required();
  cmd.add_option("--out", a->outDir, "the session directory to write")
      ->type_name("SESSION_DIR")
      ->required();
  cmd.add_option("--duration-s", a->durationS, "stop after this much device time, s")
      ->type_name("T")
      ->check(within(0, 1e9));
  return [a] { return record(*a); };
}

}  // namespace nasion::cli
