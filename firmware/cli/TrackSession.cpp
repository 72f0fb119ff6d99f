#include "TrackSession.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "nasion/firmware/InstallPaths.hpp"
#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"

namespace nasion::cli {

core::Status trackSession(const TrackSessionOptions& o, std::string& csv, TrackSummary* summary) {
  firmware::SessionOptions so;
  so.phmPath = o.phmPath;
  so.rigPath = o.rigPath;
  so.poolDepth = 8;
  so.truth = firmware::Load::Skip;
  auto opened = firmware::Session::open(o.sessionDir, so);
  if (!opened.ok()) return opened.error();
  firmware::Session& session = *opened;
  const hal::DeviceConfig& mc = session.masterConfig();
  auto views = firmware::rigViews(session);
  if (!views.ok()) return views.error();
  auto det = landmarks::Detector::create(landmarks::kDefaultModel,
                                         o.blazeFace ? firmware::blazeFaceModel() : "");
  if (!det.ok()) return det.error();
  firmware::TrackStage stage(o.config, *views, *session.phm, *det.value());

  // The one pairing of every path (hal::SourcePairer): each master with its subordinate, a
  // master whose subordinate was dropped tracked alone (degraded), as the appliance does.
  hal::PairingConfig pc;
  pc.fps = mc.fps;
  pc.subordinateDelayUs = session.subordinateConfig().subordinateDelayOffMasterUs;
  pc.queueDepth = 4;
  pc.masterAlone = true;
  hal::SourcePairer pairer(*session.recording[0], *session.recording[1], pc);
  csv = std::string(core::kPoseCsvHeader) +
        ",outcome,reason,reproj_px,icp_mm,inliers,sigma_mm,degraded,decode_ms,track_ms,depth_bias_"
        "mm,rig_mm,rig_deg,rig_suspect\n";
  std::vector<double> trackMs, decodeMs, totalMs;
  std::uint64_t seq = 0, valid = 0;
  char row[512];
  hal::CapturePair pair;
  const auto emit = [&](const hal::Capture* m, const hal::Capture* s) {
    firmware::StageTimes t;
    const track::TrackResult r = stage.process(m, s, &t);
    if (o.onFrame) o.onFrame(r, t.decodeMs);
    trackMs.push_back(t.trackMs);
    decodeMs.push_back(t.decodeMs);
    totalMs.push_back(t.trackMs + t.decodeMs);
    core::PoseRow pr;
    pr.tUs = m->deviceTimestampUs;
    pr.seq = seq++;
    pr.valid = r.valid;
    std::snprintf(pr.status, sizeof pr.status, "%s", r.valid ? "TRACKING" : "LOST");
    pr.ref_T_head = r.valid ? r.ref_T_head : core::Se3();
    std::size_t n = core::formatPoseRow(pr, row, sizeof row);
    const double sigma = track::positionSigmaMm(r.covariance, r.ref_T_head);
    n += static_cast<std::size_t>(std::snprintf(
        row + n, sizeof row - n, ",%s,%s,%.3f,%.3f,%.3f,%.3f,%u,%.3f,%.3f,%.3f,%.3f,%.4f,%d\n",
        track::toString(r.outcome), r.reason[0] ? r.reason : "-", r.quality.reprojRmsPx,
        r.quality.icpRmsMm, r.quality.inlierRatio, sigma, static_cast<unsigned>(r.degraded),
        t.decodeMs, t.trackMs, r.depthBiasMm, r.rig.displacementMm, r.rig.rotationDeg,
        r.rig.suspect ? 1 : 0));
    csv.append(row, n);
    if (r.valid) ++valid;
  };
  while (pairer.next(pair))
    emit(&pair.master.capture, pair.alone() ? nullptr : &pair.subordinate.capture);
  if (pairer.failedDevice() >= 0) return core::makeError(o.sessionDir + ": " + pairer.lastError());
  if (summary) {
    const auto pct = [](std::vector<double> v, double p) {
      if (v.empty()) return 0.0;
      std::sort(v.begin(), v.end());
      return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
    };
    summary->pairs = seq;
    summary->valid = valid;
    summary->unpaired = pairer.counters().unmatchedMaster + pairer.counters().unmatchedSubordinate;
    summary->pairing = pairer.counters();
    summary->corrupt = pairer.corrupt();
    summary->trackMsP50 = pct(trackMs, 0.5);
    summary->trackMsP99 = pct(trackMs, 0.99);
    summary->decodeMsP50 = pct(decodeMs, 0.5);
    summary->decodeMsP99 = pct(decodeMs, 0.99);
    summary->totalMsP50 = pct(totalMs, 0.5);
    summary->totalMsP99 = pct(totalMs, 0.99);
  }
  return core::Ok{};
}

}  // namespace nasion::cli
