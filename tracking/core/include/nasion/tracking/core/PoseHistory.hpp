// The recent poses of a stream, for asking "where was the head at time t" (a TMS pulse, a
// slower consumer). Fixed capacity ring; no heap allocation after construction.
#pragma once

#include <cstdint>
#include <memory>

#include "nasion/tracking/core/Interpolation.hpp"

namespace nasion::core {

struct PoseQuery {
  enum class Kind : std::uint8_t {
    Interpolated,  // between two valid poses that bracket t, at most maxGapUs apart
    Extrapolated,  // beyond a valid pose (the newest, or the one before a long gap), by at
                   // most maxExtrapolationUs
    Stale,         // newer than the newest valid pose by more than the limit: not usable
    TooOld,        // older than the history holds
    NoPose,        // no valid pose at all
  };
  Kind kind = Kind::NoPose;
  Se3 pose;                // the best estimate (meaningful for Interpolated/Extrapolated/Stale)
  std::int64_t ageUs = 0;  // t minus the newest valid pose used (<= 0 when interpolated)
  bool usable() const noexcept { return kind == Kind::Interpolated || kind == Kind::Extrapolated; }
};

class PoseHistory {
 public:
  explicit PoseHistory(std::size_t capacity = 64);

  // Poses must come in time order; older or equal times are ignored. Invalid poses break
  // interpolation across them (a gap is never bridged through an invalid pose).
  void add(std::int64_t tUs, const Se3& pose, bool valid) noexcept;
  // The pose at tUs: slerp between the bracketing valid poses, or extrapolation from the two
  // newest valid poses by at most maxExtrapolationUs (constant velocity). Two valid poses more
  // than maxGapUs apart (dropped frames between them) are never bridged: t is then
  // extrapolated from the earlier one if it is within maxExtrapolationUs of it, else Stale.
  // maxGapUs <= 0: twice maxExtrapolationUs.
  PoseQuery at(std::int64_t tUs, std::int64_t maxExtrapolationUs,
               std::int64_t maxGapUs = 0) const noexcept;
  std::size_t size() const noexcept { return m_count; }
  // Time of the newest entry, valid or not (meaningless when size() == 0).
  std::int64_t newestUs() const noexcept { return m_count ? get(m_count - 1).p.tUs : 0; }
  void clear() noexcept { m_head = m_count = 0; }

 private:
  struct Entry {
    TimedPose p;
    bool valid = false;
  };
  const Entry& get(std::size_t i) const noexcept { return m_items[(m_head + i) % m_capacity]; }
  // From entry i (valid) forward to tUs, by at most maxExtrapolationUs.
  PoseQuery extrapolate(std::size_t i, std::int64_t tUs,
                        std::int64_t maxExtrapolationUs) const noexcept;
  std::size_t m_capacity;
  std::unique_ptr<Entry[]> m_items;
  std::size_t m_head = 0, m_count = 0;
};

}  // namespace nasion::core
