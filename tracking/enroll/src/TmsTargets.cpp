#include "nasion/tracking/enroll/TmsTargets.hpp"

#include "nasion/tracking/enroll/TenTwenty.hpp"

namespace nasion::enroll {

core::Expected<std::vector<eval::Target>> tmsTargets(const phm::HeadModel& head) {
  std::vector<eval::Target> out;
  for (const char* name : {"C3", "C4", "F3", "Fz", "Cz"}) {
    const phm::NamedPoint* p = head.find(name);
    if (!p)
      return core::makeError(std::string("TMS targets: the model has no point '") + name + "'");
    out.push_back({name, p->pMm});
  }
  Fiducials f;
  const std::pair<const char*, core::Vec3*> fids[] = {
      {"nasion", &f.nasion}, {"inion", &f.inion}, {"lpa", &f.lpa}, {"rpa", &f.rpa}};
  for (const auto& [name, where] : fids) {
    const phm::NamedPoint* p = head.find(name);
    if (!p)
      return core::makeError(std::string("TMS targets: the model has no point '") + name + "'");
    *where = p->pMm;
  }
  const core::Vec3 c3 = out[0].pHeadMm;
  out.push_back({"C3-20mm", c3 + kCorticalDepthMm * (tenTwentyCentre(f) - c3).normalized()});
  return out;
}

}  // namespace nasion::enroll
