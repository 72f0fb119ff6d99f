// calibration.json parsing and per-mode intrinsics; see Calibration.hpp.
#include "nasion/tracking/core/Calibration.hpp"

#include <cmath>

#include "JsonFields.hpp"

namespace nasion::core {

using nlohmann::json;
using namespace json_fields;  // NOLINT(google-build-using-namespace)

namespace {

constexpr const char* kDepthLocation = "CALIBRATION_CameraLocationD0";
constexpr const char* kColorLocation = "CALIBRATION_CameraLocationPV0";
constexpr const char* kBrownConrady = "CALIBRATION_LensDistortionModelBrownConrady";
constexpr const char* kRational6kt = "CALIBRATION_LensDistortionModelRational6KT";
constexpr double kMaxRotationError = 1e-3;  // float32 matrices from devices are within ~1e-6

Se3 parseRt(const json& rt, const std::string& path) {
  const auto r = numbers<9>(member(rt, path, "Rotation"), path + ".Rotation");
  const auto t = numbers<3>(member(rt, path, "Translation"), path + ".Translation");
  Mat3 R;
  R << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];  // row-major
  if (orthonormalityError(R) > kMaxRotationError) fail(path + ".Rotation", "not a rotation matrix");
  return {R, Vec3(t[0], t[1], t[2]) * 1000.0};  // metres -> mm
}

RawCamera parseCamera(const json& cam, const std::string& path) {
  RawCamera out;
  Intrinsics& K = out.normalized;
  const std::string ip = path + ".Intrinsics";
  const json& intr = member(cam, path, "Intrinsics");

  const json& type = member(intr, ip, "ModelType");
  if (!type.is_string()) fail(ip + ".ModelType", "expected a string");
  const auto& typeName = type.get_ref<const std::string&>();
  if (typeName == kBrownConrady) {
    K.model = LensModel::BrownConrady;
  } else if (typeName == kRational6kt) {
    K.model = LensModel::Rational6kt;
  } else {
    fail(ip + ".ModelType", "unsupported lens model '" + typeName + "' (need " + kBrownConrady +
                                " or " + kRational6kt + ")");
  }

  const int count =
      integer(member(intr, ip, "ModelParameterCount"), ip + ".ModelParameterCount", 14, 15);
  const json& params = member(intr, ip, "ModelParameters");
  const std::string pp = ip + ".ModelParameters";
  if (!params.is_array() || params.size() != static_cast<std::size_t>(count)) {
    fail(pp,
         "expected " + std::to_string(count) + " numbers (ModelParameterCount), found " +
             (params.is_array() ? std::to_string(params.size()) : std::string(params.type_name())));
  }
  double v[14];
  for (int i = 0; i < 14; ++i) v[i] = number(params[i], pp + "[" + std::to_string(i) + "]");
  // SDK order: cx cy fx fy k1 k2 k3 k4 k5 k6 codx cody p2 p1
  K.cx = v[0], K.cy = v[1], K.fx = v[2], K.fy = v[3];
  K.k1 = v[4], K.k2 = v[5], K.k3 = v[6], K.k4 = v[7], K.k5 = v[8], K.k6 = v[9];
  K.codx = v[10], K.cody = v[11], K.p2 = v[12], K.p1 = v[13];
  if (!(K.fx > 0.0) || !(K.fy > 0.0)) fail(pp, "fx and fy ([2], [3]) must be > 0");

  K.width = integer(member(cam, path, "SensorWidth"), path + ".SensorWidth", 1, 65536);
  K.height = integer(member(cam, path, "SensorHeight"), path + ".SensorHeight", 1, 65536);
  K.metricRadius = number(member(cam, path, "MetricRadius"), path + ".MetricRadius");
  if (K.metricRadius <= 1e-4)
    K.metricRadius = 1.7;  // "not estimated": the SDK's default (~120 deg)

  out.camera_T_depth = parseRt(member(cam, path, "Rt"), path + ".Rt");
  return out;
}

// The SDK's k4a_camera_calibration_mode_info_t.
struct ModeInfo {
  int binnedW, binnedH;  // calibration image size after binning/scaling
  int cropX, cropY;      // crop offset in the binned image
  int outW, outH;        // output image size
};

Intrinsics applyMode(const Intrinsics& raw, const ModeInfo& m, bool pixelized) {
  Intrinsics K = raw;
  double cx = raw.cx * m.binnedW - m.cropX;
  double cy = raw.cy * m.binnedH - m.cropY;
  const double fx = raw.fx * m.binnedW;
  const double fy = raw.fy * m.binnedH;
  if (pixelized) {  // pixel units, (0, 0) at the centre of the top-left pixel
    K.cx = cx - 0.5, K.cy = cy - 0.5, K.fx = fx, K.fy = fy;
  } else {  // still normalised to the output size, 0-cornered
    K.cx = cx / m.outW, K.cy = cy / m.outH, K.fx = fx / m.outW, K.fy = fy / m.outH;
  }
  K.width = m.outW;
  K.height = m.outH;
  return K;
}

}  // namespace

const char* toString(DepthMode m) noexcept {
  switch (m) {
    case DepthMode::Nfov2x2Binned:
      return "NFOV_2X2BINNED";
    case DepthMode::NfovUnbinned:
      return "NFOV_UNBINNED";
    case DepthMode::Wfov2x2Binned:
      return "WFOV_2X2BINNED";
    case DepthMode::WfovUnbinned:
      return "WFOV_UNBINNED";
    case DepthMode::PassiveIr:
      return "PASSIVE_IR";
  }
  return "?";
}

const char* toString(ColorResolution r) noexcept {
  switch (r) {
    case ColorResolution::R720p:
      return "720P";
    case ColorResolution::R1080p:
      return "1080P";
    case ColorResolution::R1440p:
      return "1440P";
    case ColorResolution::R1536p:
      return "1536P";
    case ColorResolution::R2160p:
      return "2160P";
    case ColorResolution::R3072p:
      return "3072P";
  }
  return "?";
}

namespace {
ModeInfo depthModeInfo(DepthMode m) {
  switch (m) {
    case DepthMode::Nfov2x2Binned:
      return {512, 512, 96, 90, 320, 288};
    case DepthMode::NfovUnbinned:
      return {1024, 1024, 192, 180, 640, 576};
    case DepthMode::Wfov2x2Binned:
      return {512, 512, 0, 0, 512, 512};
    case DepthMode::WfovUnbinned:
    case DepthMode::PassiveIr:
      return {1024, 1024, 0, 0, 1024, 1024};
  }
  return {};
}
ModeInfo colorModeInfo(ColorResolution r) {
  switch (r) {
    case ColorResolution::R720p:
      return {1280, 960, 0, 120, 1280, 720};
    case ColorResolution::R1080p:
      return {1920, 1440, 0, 180, 1920, 1080};
    case ColorResolution::R1440p:
      return {2560, 1920, 0, 240, 2560, 1440};
    case ColorResolution::R1536p:
      return {2048, 1536, 0, 0, 2048, 1536};
    case ColorResolution::R2160p:
      return {3840, 2880, 0, 360, 3840, 2160};
    case ColorResolution::R3072p:
      return {4096, 3072, 0, 0, 4096, 3072};
  }
  return {};
}
}  // namespace

ImageSize imageSize(DepthMode mode) noexcept {
  const ModeInfo m = depthModeInfo(mode);
  return {m.outW, m.outH};
}
ImageSize imageSize(ColorResolution resolution) noexcept {
  const ModeInfo m = colorModeInfo(resolution);
  return {m.outW, m.outH};
}

Expected<Intrinsics> depthModeIntrinsics(const RawCamera& depth, DepthMode mode) {
  const Intrinsics& raw = depth.normalized;
  if (raw.width != 1024 || raw.height != 1024) {
    return makeError("depth camera: SensorWidth x SensorHeight is " + std::to_string(raw.width) +
                     "x" + std::to_string(raw.height) + ", expected 1024x1024");
  }
  return applyMode(raw, depthModeInfo(mode), true);
}

Expected<Intrinsics> colorModeIntrinsics(const RawCamera& color, ColorResolution resolution) {
  Intrinsics raw = color.normalized;
  if (raw.width * 9 / 16 == raw.height) {
    // Legacy 16:9 calibration: re-express it on the 4:3 sensor, still normalised.
    raw = applyMode(raw, {4096, 2304, 0, -384, 4096, 3072}, false);
  } else if (raw.width * 3 / 4 != raw.height) {
    return makeError("color camera: SensorWidth x SensorHeight is " + std::to_string(raw.width) +
                     "x" + std::to_string(raw.height) + ", expected 4:3 (or legacy 16:9)");
  }
  return applyMode(raw, colorModeInfo(resolution), true);
}

Expected<DeviceCalibration> parseK4aCalibration(std::string_view text, std::string_view source) {
  const std::string where = std::string(source) + ": ";
  auto parsed = parseDocument(text, where);
  if (!parsed.ok()) return parsed.error();
  const json& doc = *parsed;
  try {
    DeviceCalibration out;
    const json& info = member(doc, "", "CalibrationInformation");
    const json& cams = member(info, "CalibrationInformation", "Cameras");
    const std::string cp = "CalibrationInformation.Cameras";
    if (!cams.is_array()) fail(cp, "expected an array");
    bool haveDepth = false;
    bool haveColor = false;
    for (std::size_t i = 0; i < cams.size(); ++i) {
      const std::string path = cp + "[" + std::to_string(i) + "]";
      const json& loc = member(cams[i], path, "Location");
      if (!loc.is_string()) fail(path + ".Location", "expected a string");
      const auto& name = loc.get_ref<const std::string&>();
      if (name == kDepthLocation && !haveDepth) {
        out.depth = parseCamera(cams[i], path);
        haveDepth = true;
      } else if (name == kColorLocation && !haveColor) {
        out.color = parseCamera(cams[i], path);
        haveColor = true;
      }
    }
    if (!haveDepth) fail(cp, std::string("no camera with Location ") + kDepthLocation);
    if (!haveColor) fail(cp, std::string("no camera with Location ") + kColorLocation);
    if (const auto meta = info.find("Metadata"); meta != info.end() && meta->is_object()) {
      if (const auto sid = meta->find("SerialId"); sid != meta->end() && sid->is_string()) {
        out.serial = sid->get<std::string>();
      }
    }
    return out;
  } catch (const FieldError& e) {
    return makeError(where + e.what());
  }
}

namespace {

json rtJson(const Se3& T) {
  const Mat3 R = T.rotationMatrix();
  const Vec3 t = T.translation() / 1000.0;  // mm -> metres
  return {{"Rotation",
           {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)}},
          {"Translation", {t.x(), t.y(), t.z()}}};
}

json cameraJson(const RawCamera& c, const char* location, const char* purpose) {
  const Intrinsics& K = c.normalized;
  json params = json::array();
  for (double v : K.sdkParameters()) params.push_back(v);
  return {{"Intrinsics",
           {{"ModelParameterCount", 14},
            {"ModelParameters", params},
            {"ModelType", K.model == LensModel::BrownConrady ? kBrownConrady : kRational6kt}}},
          {"Location", location},
          {"Purpose", purpose},
          {"MetricRadius", K.metricRadius},
          {"Rt", rtJson(c.camera_T_depth)},
          {"SensorHeight", K.height},
          {"SensorWidth", K.width},
          {"Shutter", "CALIBRATION_ShutterTypeUndefined"},
          {"ThermalAdjustmentParams", {{"Params", std::vector<double>(12, 0.0)}}}};
}

json imuJson(const char* type, const Vec3& tMetres, int modelTypeMask) {
  // Nominal IMU of a retail unit: axes rotated from the depth camera as on the device.
  Mat3 R;
  R << 0, 0.1, -0.995, -1, 0, 0, 0, 0.995, 0.1;
  const Se3 T(R, tMetres * 1000.0);
  std::vector<double> mixing(36, 0.0);
  mixing[0] = mixing[16] = mixing[32] = 1.0;
  return {{"BiasTemperatureModel", std::vector<double>(12, 0.0)},
          {"BiasUncertainty", {1e-4, 1e-4, 1e-4}},
          {"Id", "CALIBRATION_InertialSensorId_LSM6DSM"},
          {"MixingMatrixTemperatureModel", mixing},
          {"ModelTypeMask", modelTypeMask},
          {"Noise", {1e-3, 1e-3, 1e-3, 0, 0, 0}},
          {"Rt", rtJson(T)},
          {"SecondOrderScaling", std::vector<double>(9, 0.0)},
          {"SensorType", type},
          {"TemperatureBounds", {5, 60}},
          {"TemperatureC", 0}};
}

}  // namespace

std::string toK4aCalibrationJson(const DeviceCalibration& c) {
  const json doc = {
      {"CalibrationInformation",
       {{"Cameras",
         {cameraJson(c.depth, kDepthLocation, "CALIBRATION_CameraPurposeDepth"),
          cameraJson(c.color, kColorLocation, "CALIBRATION_CameraPurposePhotoVideo")}},
        {"InertialSensors",
         {imuJson("CALIBRATION_InertialSensorType_Gyro", Vec3::Zero(), 16),
          imuJson("CALIBRATION_InertialSensorType_Accelerometer", Vec3(-0.051, 0.0035, 0.0013),
                  56)}},
        {"Metadata",
         {{"SerialId", c.serial},
          {"Version", {{"Major", 1}, {"Minor", 2}}},
          {"DeviceName", "AzureKinect-PV"},
          {"Notes", "written by nasion"}}}}}};
  return doc.dump();
}

}  // namespace nasion::core
