#include "nasion/tracking/core/Rig.hpp"

#include <fstream>
#include <sstream>

#include "JsonFields.hpp"

namespace nasion::core {

using nlohmann::json;
using namespace json_fields;  // NOLINT(google-build-using-namespace)

namespace {

constexpr const char* kFormat = "nasion.rig";
constexpr double kMaxQuatNormError = 1e-6;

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
    return rig;
  } catch (const FieldError& e) {
    return makeError(where + e.what());
  }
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
