#include "nasion/firmware/UsbMonitorStage.hpp"

namespace nasion::firmware {

int UsbMonitorStage::roleOf(const std::string& serial) {
  for (int r = 0; r < 2; ++r) {
    if (!m_serials[r].empty() && m_serials[r] == serial) return r;
  }
  // Roles not named by serial go to the first units seen, in order.
  for (int r = 0; r < 2; ++r) {
    if (m_serials[r].empty()) {
      m_serials[r] = serial;
      return r;
    }
  }
  return -1;  // a third Kinect: not ours
}

void UsbMonitorStage::apply(const std::vector<hal::usb::KinectUnit>& scan) {
  for (const hal::usb::KinectUnit& u : scan) apply({{hal::usb::UnitChange::Kind::Added, u}});
}

void UsbMonitorStage::apply(const std::vector<hal::usb::UnitChange>& changes) {
  for (const hal::usb::UnitChange& c : changes) {
    const int r = roleOf(c.unit.serial);
    if (r < 0) continue;
    const bool added = c.kind == hal::usb::UnitChange::Kind::Added;
    m_connected[r].store(added);
    m_superSpeed[r].store(added && c.unit.superSpeed());
    m_changes.fetch_add(1);
  }
}

UsbLink UsbMonitorStage::link(int role) const noexcept {
  return {m_connected[role].load(), m_superSpeed[role].load()};
}

void UsbMonitorStage::run(hal::usb::KinectMonitor& monitor, const std::atomic<bool>& stop,
                          int pollMs) {
  apply(monitor.scan());
  while (!stop.load()) {
    m_heartbeat.beat();
    const std::vector<hal::usb::UnitChange> changes = monitor.poll(pollMs);
    if (!changes.empty()) apply(changes);
  }
  m_heartbeat.finish();
}

}  // namespace nasion::firmware
