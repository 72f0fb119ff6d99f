// A synthetic session opened for the heavy benchmarks (firmware::Session): PHM, truth by master
// timestamp, the two recordings and the tracker's view of the rig. Errors name the file.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/session/Session.hpp"

namespace nasion::bench {

struct BenchSession {
  phm::HeadModel phm;
  std::map<std::int64_t, core::Se3> truthAt;  // ref_T_head by master device time (us)
  std::unique_ptr<hal::RecordedSource> source[2];
  track::RigViews views;

  static core::Expected<BenchSession> open(const std::string& dir, std::size_t poolDepth) {
    firmware::SessionOptions so;
    so.poolDepth = poolDepth;
    so.truth = firmware::Load::Required;
    auto s = firmware::Session::open(dir, so);
    if (!s.ok()) return s.error();
    BenchSession b;
    auto views = firmware::rigViews(*s);
    if (!views.ok()) return views.error();
    b.views = *views;
    b.phm = std::move(*s->phm);
    for (const eval::Sample& t : *s->truth) b.truthAt[t.tUs] = t.pose;
    for (int d = 0; d < 2; ++d) b.source[d] = std::move(s->recording[d]);
    return b;
  }
};

}  // namespace nasion::bench
