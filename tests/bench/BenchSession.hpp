// A synthetic session opened for the heavy benchmarks: rig, PHM, truth by master timestamp, the two
// recordings and the tracker's view of the rig. Errors name the file.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "nasion/firmware/TrackStage.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion::bench {

struct BenchSession {
  phm::HeadModel phm;
  std::map<std::int64_t, core::Se3> truthAt;  // ref_T_head by master device time (us)
  std::unique_ptr<hal::RecordedSource> source[2];
  track::RigViews views;

  static core::Expected<BenchSession> open(const std::string& dir, std::size_t poolDepth) {
    BenchSession b;
    auto rig = core::loadRig(dir + "/rig.json");
    if (!rig.ok()) return rig.error();
    auto phm = phm::loadPhm(dir + "/subject.phm");
    if (!phm.ok()) return phm.error();
    b.phm = std::move(phm.value());
    auto truth = eval::loadSamples(dir + "/truth.csv");
    if (!truth.ok()) return truth.error();
    for (const eval::Sample& s : *truth) b.truthAt[s.tUs] = s.pose;
    hal::RecordedSourceOptions so;
    so.poolDepth = poolDepth;
    core::DeviceCalibration cal[2];
    for (int d = 0; d < 2; ++d) {
      const std::string path = dir + (d == 0 ? "/master.mkv" : "/subordinate.mkv");
      auto src = hal::RecordedSource::open(path, so);
      if (!src.ok()) return src.error();
      b.source[d] = std::move(src.value());
      auto c = core::parseK4aCalibration(b.source[d]->info().calibrationJson, path);
      if (!c.ok()) return c.error();
      cal[d] = *c;
    }
    const hal::DeviceConfig& mc = b.source[0]->info().config;
    b.views = firmware::rigViews(cal, *rig, mc.colorResolution, mc.depthMode);
    return b;
  }
};

}  // namespace nasion::bench
