#include "nasion/tracking/eval/Eval.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace nasion::eval {
namespace {

// A smooth head trajectory (S_ref): yaw and pitch sweeps with some translation.
core::Se3 truthAt(double t) {
  const core::Quat q = Eigen::AngleAxisd(0.5 * std::sin(1.3 * t), core::Vec3::UnitY()) *
                       Eigen::AngleAxisd(0.3 * std::sin(0.7 * t + 1), core::Vec3::UnitX()) *
                       core::Quat::Identity();
  return core::Se3(
      q, core::Vec3(40 * std::sin(0.5 * t), 10 * std::cos(0.9 * t), 700 + 30 * std::sin(0.3 * t)));
}

std::vector<Sample> series(double rateHz, double seconds, std::int64_t t0Us, const core::Se3& A,
                           const core::Se3& B, double offsetS, double noiseMm) {
  std::vector<Sample> s;
  for (int k = 0; k < static_cast<int>(seconds * rateHz); ++k) {
    const double t = k / rateHz;
    core::Se3 p = A * truthAt(t + offsetS) * B;
    // Deterministic "noise": a fixed pseudo-random pattern.
    const double n = noiseMm * std::sin(12.9898 * k) * std::sqrt(3.0);
    p = core::Se3(p.rotation(), p.translation() + core::Vec3(n, -n, 0.5 * n));
    s.push_back({t0Us + static_cast<std::int64_t>(std::llround(t * 1e6)), true, p,
                 t < seconds / 2 ? "yaw" : "sway"});
  }
  return s;
}

TEST(Eval, RmsdFailureRateAndPerDof) {
  auto est = series(30, 10, 0, core::Se3(), core::Se3(), 0, 0.0);
  const auto ref = series(30, 10, 0, core::Se3(), core::Se3(), 0, 0.0);
  // 3 mm along x on every frame, and 6 frames invalid.
  for (auto& e : est)
    e.pose = core::Se3(e.pose.rotation(), e.pose.translation() + core::Vec3(3, 0, 0));
  for (int k = 0; k < 6; ++k) est[static_cast<std::size_t>(k * 40)].valid = false;
  const Report r = compare(est, ref);
  EXPECT_EQ(r.overall.frames, 300u);
  EXPECT_EQ(r.overall.valid, 294u);
  EXPECT_NEAR(r.overall.translationRmsdMm, 3.0, 1e-6);
  EXPECT_NEAR(r.overall.rotationRmsdDeg, 0.0, 1e-6);
  EXPECT_NEAR(r.overall.failureRatePct, 2.0, 1e-9);
  ASSERT_EQ(r.perDof.size(), 2u);
  for (const auto& d : r.perDof) EXPECT_EQ(d.errors.frames, 150u) << d.segment;
}

TEST(Eval, AlignsAReferenceOnAnotherClockAndFrame) {
  // Estimate at 30 Hz on the device clock; reference at 20 Hz, 1.2345 s later clock, in its own
  // frame, tracking a marker 80 mm above the head's origin.
  const core::Se3 ref_T_est(
      core::Quat(Eigen::AngleAxisd(0.6, core::Vec3(0.2, 1, 0.1).normalized())),
      core::Vec3(-600, 350, 1400));
  const core::Se3 head_T_marker(core::Quat(Eigen::AngleAxisd(0.2, core::Vec3::UnitX())),
                                core::Vec3(0, 5, 80));
  const auto est = series(30, 20, 500'000, core::Se3(), core::Se3(), 0, 0.2);
  // ref(t_ref) = ref_T_est * truth(t_ref - 1.2345 + 0.5) * head_T_marker, with t_ref on its clock.
  std::vector<Sample> ref;
  for (int k = 0; k < 20 * 20; ++k) {
    const double tRef = 1.2345 + k / 20.0;
    const double tSession = tRef - 1.2345 + 0.5 - 0.5;  // the same instant as est time 0.5 + ...
    ref.push_back({static_cast<std::int64_t>(std::llround(tRef * 1e6)), true,
                   ref_T_est * truthAt(tSession) * head_T_marker, ""});
  }
  const auto aligned = compareAligned(est, ref);
  ASSERT_TRUE(aligned.ok()) << aligned.error().message;
  const Report& r = *aligned;
  ASSERT_TRUE(r.alignment.applied);
  // est time 500000 + t  <->  ref time 1234500 + t: offset 734.5 ms.
  EXPECT_NEAR(r.alignment.timeOffsetMs, 734.5, 1.0);
  EXPECT_LT(r.overall.translationRmsdMm, 0.5);
  EXPECT_LT(r.overall.rotationRmsdDeg, 0.05) << r.alignment.timeOffsetMs;
  EXPECT_GT(r.overall.valid, 500u);
}

TEST(Eval, AlignmentRemovesAConstantHeadFrameOffset) {
  // The same clock and reference frame, a model whose head frame is off by 1.5 deg and 0.8 mm (a
  // PHM with a shape error): the aligned figures are the noise's, not the offset's.
  const core::Se3 head_T_model(
      core::Quat(Eigen::AngleAxisd(1.5 * M_PI / 180, core::Vec3(0.3, 1, -0.2).normalized())),
      core::Vec3(0.5, -0.6, 0.2));
  const auto ref = series(30, 30, 500'000, core::Se3(), core::Se3(), 0, 0.0);
  const auto est = series(30, 30, 500'000, core::Se3(), head_T_model, 0, 0.2);
  const Report direct = compare(est, ref);
  EXPECT_GT(direct.overall.rotationRmsdDeg, 1.4);
  const auto aligned = compareAligned(est, ref, 100.0);
  ASSERT_TRUE(aligned.ok()) << aligned.error().message;
  const Report& r = *aligned;
  ASSERT_TRUE(r.alignment.applied);
  EXPECT_NEAR(r.alignment.timeOffsetMs, 0.0, 1.0);
  EXPECT_LT(r.overall.rotationRmsdDeg, 0.05);
  EXPECT_LT(r.overall.translationRmsdMm, 0.4);
}

TEST(Eval, LoadsTheSegmentColumn) {
  const std::string p = ::testing::TempDir() + "/truth-seg.csv";
  FILE* f = std::fopen(p.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs(
      "t_us,seq,valid,status,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz,segment\n"
      "10,0,1,TRUTH,1,2,3,1,0,0,0,yaw\n5,1,0,TRUTH,1,2,3,1,0,0,0,sway\n",
      f);
  std::fclose(f);
  auto s = loadSamples(p);
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->size(), 2u);
  EXPECT_EQ((*s)[0].tUs, 5);  // sorted by time
  EXPECT_EQ((*s)[0].segment, "sway");
  EXPECT_FALSE((*s)[0].valid);
  EXPECT_FALSE(loadSamples(::testing::TempDir() + "/missing.csv").ok());
}

// The alignment's grid is sized from the estimate's time span: two rows a year apart once asked
// for 16 GB. Refused, naming the span, before anything is allocated.
TEST(Eval, AlignmentRefusesATimeSpanItCannotGrid) {
  auto est = series(30, 2, 0, core::Se3(), core::Se3(), 0, 0.0);
  const auto ref = est;
  est.back().tUs = std::int64_t{365} * 24 * 3600 * 1'000'000;  // one row a year later
  const auto r = compareAligned(est, ref);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("span 31536000"), std::string::npos) << r.error().message;
  est.back().tUs = std::numeric_limits<std::int64_t>::max();  // the difference overflows int64
  est.front().tUs = std::numeric_limits<std::int64_t>::min();
  const auto o = compareAligned(est, ref);
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.error().message.find("out of range"), std::string::npos) << o.error().message;
}

// Fewer than ten matching rows once gave the 1e30 placeholder as the result.
TEST(Eval, AlignmentWithoutEnoughMatchingRowsIsAnErrorNotAFigure) {
  const auto est = series(30, 2, 0, core::Se3(), core::Se3(), 0, 0.0);
  const auto few = series(30, 0.2, 0, core::Se3(), core::Se3(), 0, 0.0);  // 6 rows
  const auto r = compareAligned(est, few);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("6 reference poses, at least 10"), std::string::npos)
      << r.error().message;
  // Enough rows, but none overlapping in time (the reference is 1000 s later, the search 3 s).
  const auto late = series(30, 2, 1'000'000'000, core::Se3(), core::Se3(), 0, 0.0);
  auto invalid = est;
  for (Sample& s : invalid) s.valid = false;
  const auto none = compareAligned(invalid, late);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("fewer than 10 valid poses have a reference pose"),
            std::string::npos)
      << none.error().message;
}

}  // namespace
}  // namespace nasion::eval
