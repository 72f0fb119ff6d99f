#include "nasion/tracking/core/PoseHistory.hpp"

#include <algorithm>

namespace nasion::core {

PoseHistory::PoseHistory(std::size_t capacity)
    : m_capacity(std::max<std::size_t>(capacity, 2)), m_items(new Entry[m_capacity]) {}

void PoseHistory::add(std::int64_t tUs, const Se3& pose, bool valid) noexcept {
  if (m_count > 0 && tUs <= get(m_count - 1).p.tUs) return;
  Entry& e = m_items[(m_head + m_count) % m_capacity];
  if (m_count < m_capacity) {
    ++m_count;
  } else {
    m_head = (m_head + 1) % m_capacity;
  }
  e = {{tUs, pose}, valid};
}

PoseQuery PoseHistory::extrapolate(std::size_t i, std::int64_t tUs,
                                   std::int64_t maxExtrapolationUs) const noexcept {
  PoseQuery q;
  const Entry& n = get(i);
  q.ageUs = tUs - n.p.tUs;
  q.pose = n.p.pose;
  // Constant velocity from the previous valid pose, if it is the neighbour.
  if (i > 0 && get(i - 1).valid) {
    if (auto e = interpolatePose(get(i - 1).p, n.p, tUs,
                                 std::max<std::int64_t>(maxExtrapolationUs, 0))) {
      q.pose = *e;
    }
  }
  q.kind = q.ageUs <= maxExtrapolationUs ? PoseQuery::Kind::Extrapolated : PoseQuery::Kind::Stale;
  if (q.ageUs == 0) q.kind = PoseQuery::Kind::Interpolated;
  return q;
}

PoseQuery PoseHistory::at(std::int64_t tUs, std::int64_t maxExtrapolationUs,
                          std::int64_t maxGapUs) const noexcept {
  if (maxGapUs <= 0) maxGapUs = 2 * maxExtrapolationUs;
  PoseQuery q;
  // Newest valid pose.
  std::size_t newest = m_count;
  for (std::size_t i = m_count; i-- > 0;) {
    if (get(i).valid) {
      newest = i;
      break;
    }
  }
  if (newest == m_count) return q;  // NoPose
  if (tUs >= get(newest).p.tUs) return extrapolate(newest, tUs, maxExtrapolationUs);
  // Bracketing pair a <= t < b.
  for (std::size_t i = newest; i-- > 0;) {
    const Entry& a = get(i);
    const Entry& b = get(i + 1);
    if (a.p.tUs <= tUs && tUs < b.p.tUs) {
      if (!a.valid || !b.valid) {
        q.kind = PoseQuery::Kind::NoPose;  // t falls into a gap of invalid poses
        return q;
      }
      // Frames were lost between a and b: what the head did there is unknown.
      if (b.p.tUs - a.p.tUs > maxGapUs) return extrapolate(i, tUs, maxExtrapolationUs);
      q.pose = *interpolatePose(a.p, b.p, tUs);
      q.kind = PoseQuery::Kind::Interpolated;
      q.ageUs = tUs - b.p.tUs;
      return q;
    }
  }
  q.kind = PoseQuery::Kind::TooOld;
  return q;
}

}  // namespace nasion::core
