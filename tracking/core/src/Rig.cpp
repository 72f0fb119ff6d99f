#include "nasion/tracking/core/Rig.hpp"

#include <fstream>
#include <sstream>

#include "JsonFields.hpp"

namespace nasion::core {

using nlohmann::json;
using namespace json_fields;  // NOLINT(google-build-using-namespace)

namespace {

constexpr const char* kFormat = "nasion.rig";

json poseJson(const Se3& T) {
  const Quat& q = T.rotation();
  const Vec3& t = T.translation();
  return {{"q_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"t_mm", {t.x(), t.y(), t.z()}}};
}

Se3 parsePose(const json& v, const std::string& path) {
  const auto q = numbers<4>(member(v, path, "q_wxyz"), path + ".q_wxyz");
  const auto t = numbers<3>(member(v, path, "t_mm"), path + ".t_mm");
  const Quat quat(q[0], q[1], q[2], q[3]);
  if (std::abs(quat.norm() - 1.0) > kMaxQuatNormError)
    fail(path + ".q_wxyz", "not a unit quaternion");
  return {quat, Vec3(t[0], t[1], t[2])};
}

RigDevice parseDevice(const json& v, const std::string& path) {
  RigDevice d;
  const json& serial = member(v, path, "serial");
  if (!serial.is_string()) fail(path + ".serial", "expected a string");
  d.serial = serial.get<std::string>();
  d.color_T_depth = parsePose(member(v, path, "color_T_depth"), path + ".color_T_depth");
  return d;
}

}  // namespace

Expected<RigCalibration> parseRig(std::string_view text, std::string_view source) {
  const std::string where = std::string(source) + ": ";
  auto parsed = parseDocument(text, where);
  if (!parsed.ok()) return parsed.error();
  const json& doc = *parsed;
  try {
    const json& format = member(doc, "", "format");
    if (!format.is_string() || format.get_ref<const std::string&>() != kFormat) {
      fail("format", std::string("expected \"") + kFormat + "\"");
    }
    const int version = integer(member(doc, "", "version"), "version", 1, 1 << 20);
    if (version != kRigFormatVersion) {
      fail("version", "unsupported version " + std::to_string(version) + " (this build reads " +
                          std::to_string(kRigFormatVersion) + ")");
    }
    RigCalibration rig;
    rig.ref_T_sub = parsePose(member(doc, "", "ref_T_sub"), "ref_T_sub");
    rig.master = parseDevice(member(doc, "", "master"), "master");
    rig.subordinate = parseDevice(member(doc, "", "subordinate"), "subordinate");
    const double baselineMm = rig.ref_T_sub.translation().norm();
    if (!(baselineMm >= kMinBaselineMm && baselineMm <= kMaxBaselineMm)) {
      fail("ref_T_sub.t_mm", "baseline " + std::to_string(baselineMm) + " mm is outside " +
                                 std::to_string(static_cast<int>(kMinBaselineMm)) + ".." +
                                 std::to_string(static_cast<int>(kMaxBaselineMm)) + " mm");
    }
    if (!rig.master.serial.empty() && rig.master.serial == rig.subordinate.serial)
      fail("subordinate.serial", "the same as master.serial (" + rig.master.serial + ")");
    return rig;
  } catch (const FieldError& e) {
    return makeError(where + e.what());
  }
}

Status checkRigSerials(const RigCalibration& rig, std::string_view rigSource,
                       const std::string serials[2], const std::string where[2]) {
  const std::string* inRig[2] = {&rig.master.serial, &rig.subordinate.serial};
  const char* field[2] = {"master.serial", "subordinate.serial"};
  const std::string src(rigSource);
  if (!serials[0].empty() && !serials[1].empty() && *inRig[0] == serials[1] &&
      *inRig[1] == serials[0]) {
    return makeError(src + ": master.serial and subordinate.serial are swapped: " + where[0] +
                     " is device " + serials[0] + ", rig.json's subordinate (and " + where[1] +
                     " is " + serials[1] + ", rig.json's master)");
  }
  for (int d = 0; d < 2; ++d) {
    if (serials[d].empty() || *inRig[d] == serials[d]) continue;
    return makeError(src + ": " + field[d] + " is " + *inRig[d] + ", but " + where[d] +
                     " is device " + serials[d] + " (a rig.json of another rig?)");
  }
  return Ok{};
}

std::string serializeRig(const RigCalibration& rig) {
  const json doc = {
      {"format", kFormat},
      {"version", kRigFormatVersion},
      {"ref_T_sub", poseJson(rig.ref_T_sub)},
      {"master",
       {{"serial", rig.master.serial}, {"color_T_depth", poseJson(rig.master.color_T_depth)}}},
      {"subordinate",
       {{"serial", rig.subordinate.serial},
        {"color_T_depth", poseJson(rig.subordinate.color_T_depth)}}}};
  return doc.dump(2) + "\n";
}

Expected<RigCalibration> loadRig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseRig(ss.str(), path);
}

Status saveRig(const RigCalibration& rig, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return makeError(path + ": cannot open for writing");
  out << serializeRig(rig);
  out.flush();
  if (!out) return makeError(path + ": write failed");
  return Ok{};
}

}  // namespace nasion::core
