// Binary glTF 2.0 (Khronos glTF 2.0 specification, section 4.4 "GLB File Format Specification"):
// 12-byte header (magic "glTF", version 2, length), a JSON chunk, then a BIN chunk.
#include "nasion/tracking/phm/Gltf.hpp"

#include <cmath>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>
#include "ReadFile.hpp"

namespace nasion::phm {

using core::makeError;
using nlohmann::json;

namespace {

constexpr std::uint32_t kMagic = 0x46546C67;  // "glTF"
constexpr std::uint32_t kJsonChunk = 0x4E4F534A;
constexpr std::uint32_t kBinChunk = 0x004E4942;
constexpr std::uint32_t kFloat = 5126, kUnsignedShort = 5123, kUnsignedInt = 5125,
                        kUnsignedByte = 5121;

std::uint32_t u32(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint32_t>(b[at]) | static_cast<std::uint32_t>(b[at + 1]) << 8 |
         static_cast<std::uint32_t>(b[at + 2]) << 16 | static_cast<std::uint32_t>(b[at + 3]) << 24;
}

constexpr std::uint64_t kBadField = ~std::uint64_t{0};

// An unsigned integer field, `def` when absent, kBadField when present with another type (never
// converts: nlohmann's value() would convert -51.6 to unsigned, which is undefined behaviour).
std::uint64_t uintField(const json& o, const char* key, std::uint64_t def) {
  const auto it = o.find(key);
  if (it == o.end()) return def;
  return it->is_number_unsigned() ? it->get<std::uint64_t>() : kBadField;
}

std::string stringField(const json& o, const char* key) {
  const auto it = o.find(key);
  return it != o.end() && it->is_string() ? it->get<std::string>() : std::string();
}

struct Context {
  std::string where;
  const json& doc;
  std::span<const std::uint8_t> bin;

  core::Error fail(const std::string& field, const std::string& what) const {
    return makeError(where + ": " + field + ": " + what);
  }

  // The bytes of accessor `index` of the expected type: element size, stride and count checked.
  core::Expected<std::vector<double>> read(std::int64_t index, const char* type,
                                           std::size_t components, bool integer) const {
    const std::string f = "accessors[" + std::to_string(index) + "]";
    if (!doc.contains("accessors") || !doc["accessors"].is_array() || index < 0 ||
        static_cast<std::size_t>(index) >= doc["accessors"].size()) {
      return fail(f, "no such accessor");
    }
    const json& a = doc["accessors"][static_cast<std::size_t>(index)];
    if (!a.is_object() || stringField(a, "type") != type)
      return fail(f + ".type", std::string("expected ") + type);
    if (!a.contains("count") || !a["count"].is_number_unsigned())
      return fail(f + ".count", "missing");
    const std::uint64_t count = a["count"];
    if (count > 50'000'000) return fail(f + ".count", "too large");
    const std::uint64_t ct = uintField(a, "componentType", 0);
    std::size_t size = 0;
    if (ct == kFloat && !integer) size = 4;
    if (integer && ct == kUnsignedInt) size = 4;
    if (integer && ct == kUnsignedShort) size = 2;
    if (integer && ct == kUnsignedByte) size = 1;
    if (size == 0) return fail(f + ".componentType", "unsupported (" + std::to_string(ct) + ")");
    if (!a.contains("bufferView") || !a["bufferView"].is_number_unsigned())
      return fail(f + ".bufferView", "missing");
    const std::uint64_t bvi = a["bufferView"];
    if (!doc.contains("bufferViews") || bvi >= doc["bufferViews"].size())
      return fail(f + ".bufferView", "no such bufferView");
    const json& bv = doc["bufferViews"][bvi];
    const std::string bf = "bufferViews[" + std::to_string(bvi) + "]";
    if (!bv.is_object() || uintField(bv, "buffer", 1) != 0)
      return fail(bf + ".buffer", "only the GLB's own buffer 0 is read");
    const std::uint64_t bvOffset = uintField(bv, "byteOffset", 0);
    const std::uint64_t bvLength = uintField(bv, "byteLength", 0);
    const std::uint64_t element = size * components;
    const std::uint64_t stride = uintField(bv, "byteStride", element);
    const std::uint64_t offset = uintField(a, "byteOffset", 0);
    if (offset == kBadField) return fail(f + ".byteOffset", "not an unsigned integer");
    if (stride < element || stride > 252) {  // glTF 2.0: byteStride in [4, 252]
      return fail(bf + ".byteStride", "out of range (" + std::to_string(stride) + ")");
    }
    if (bvOffset > bin.size() || bvLength > bin.size() - bvOffset)
      return fail(bf, "runs past the BIN chunk");
    if (count > 0 && (offset > bvLength || (count - 1) * stride + element > bvLength - offset)) {
      return fail(f, "runs past its bufferView");
    }
    std::vector<double> out(count * components);
    for (std::uint64_t i = 0; i < count; ++i) {
      const std::size_t at = static_cast<std::size_t>(bvOffset + offset + i * stride);
      for (std::size_t c = 0; c < components; ++c) {
        const std::size_t p = at + c * size;
        double v;
        if (size == 4 && !integer) {
          float x;
          std::memcpy(&x, &bin[p], 4);
          v = x;
        } else if (size == 4) {
          v = u32(bin, p);
        } else if (size == 2) {
          v = static_cast<double>(bin[p] | bin[p + 1] << 8);
        } else {
          v = bin[p];
        }
        if (!std::isfinite(v)) return fail(f, "element " + std::to_string(i) + " is not finite");
        out[i * components + c] = v;
      }
    }
    return out;
  }
};

}  // namespace

namespace {
core::Expected<TriangleMesh> parseDocument(std::span<const std::uint8_t> b,
                                           const std::string& where);
}  // namespace

core::Expected<TriangleMesh> parseGlb(std::span<const std::uint8_t> b, std::string_view source) {
  const std::string where(source);
  try {
    return parseDocument(b, where);
  } catch (const json::exception& e) {
    // A field of the wrong JSON type (nlohmann throws type_error from value()): found by the
    // fuzzer.
    return makeError(where + ": JSON chunk: a field has the wrong type: " + e.what());
  }
}

namespace {
core::Expected<TriangleMesh> parseDocument(std::span<const std::uint8_t> b,
                                           const std::string& where) {
  if (b.size() < 20 || u32(b, 0) != kMagic)
    return makeError(where + ": not a binary glTF file (magic)");
  if (u32(b, 4) != 2)
    return makeError(where + ": glTF version " + std::to_string(u32(b, 4)) + ", expected 2");
  if (u32(b, 8) != b.size())
    return makeError(where + ": header length " + std::to_string(u32(b, 8)) + " != file size " +
                     std::to_string(b.size()));
  const std::uint32_t jsonLen = u32(b, 12);
  if (u32(b, 16) != kJsonChunk || jsonLen > b.size() - 20)
    return makeError(where + ": first chunk is not a valid JSON chunk");
  std::span<const std::uint8_t> bin;
  const std::size_t binAt = 20 + static_cast<std::size_t>(jsonLen);
  if (binAt + 8 <= b.size()) {
    const std::uint32_t binLen = u32(b, binAt);
    if (u32(b, binAt + 4) != kBinChunk || binLen > b.size() - binAt - 8) {
      return makeError(where + ": offset " + std::to_string(binAt) + ": bad BIN chunk");
    }
    bin = b.subspan(binAt + 8, binLen);
  }
  json doc;
  try {
    doc = json::parse(b.begin() + 20, b.begin() + 20 + jsonLen);
  } catch (const json::exception& e) {
    return makeError(where + ": JSON chunk: " + e.what());
  }
  if (!doc.is_object() || !doc.contains("meshes") || !doc["meshes"].is_array() ||
      doc["meshes"].empty() || !doc["meshes"][0].is_object() ||
      !doc["meshes"][0].contains("primitives") || !doc["meshes"][0]["primitives"].is_array() ||
      doc["meshes"][0]["primitives"].empty()) {
    return makeError(where + ": meshes[0].primitives[0]: missing");
  }
  const json& prim = doc["meshes"][0]["primitives"][0];
  if (!prim.is_object() || uintField(prim, "mode", 4) != 4)
    return makeError(where + ": meshes[0].primitives[0].mode: only triangles are read");
  const Context ctx{where, doc, bin};
  const json attrs = prim.contains("attributes") ? prim["attributes"] : json::object();
  auto index = [&](const json& o, const char* key) -> std::int64_t {
    return o.is_object() && o.contains(key) && o[key].is_number_integer()
               ? o[key].get<std::int64_t>()
               : -1;
  };
  if (index(attrs, "POSITION") < 0)
    return makeError(where + ": meshes[0].primitives[0].attributes.POSITION: missing");
  auto pos = ctx.read(index(attrs, "POSITION"), "VEC3", 3, false);
  if (!pos.ok()) return pos.error();
  TriangleMesh m;
  const std::size_t n = pos->size() / 3;
  m.positions.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.positions[i] =
        Eigen::Vector3d((*pos)[3 * i], (*pos)[3 * i + 1], (*pos)[3 * i + 2]).cast<float>();
  }
  if (index(attrs, "NORMAL") >= 0) {
    auto nrm = ctx.read(index(attrs, "NORMAL"), "VEC3", 3, false);
    if (!nrm.ok()) return nrm.error();
    if (nrm->size() != pos->size())
      return makeError(where + ": NORMAL count differs from POSITION count");
    m.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      m.normals[i] =
          Eigen::Vector3d((*nrm)[3 * i], (*nrm)[3 * i + 1], (*nrm)[3 * i + 2]).cast<float>();
    }
  }
  if (index(attrs, "TEXCOORD_0") >= 0) {
    auto uv = ctx.read(index(attrs, "TEXCOORD_0"), "VEC2", 2, false);
    if (!uv.ok()) return uv.error();
    if (uv->size() / 2 != n)
      return makeError(where + ": TEXCOORD_0 count differs from POSITION count");
    m.uvs.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      m.uvs[i] = Eigen::Vector2d((*uv)[2 * i], (*uv)[2 * i + 1]).cast<float>();
  }
  if (index(prim, "indices") < 0)
    return makeError(where + ": meshes[0].primitives[0].indices: missing");
  auto idx = ctx.read(index(prim, "indices"), "SCALAR", 1, true);
  if (!idx.ok()) return idx.error();
  if (idx->size() % 3 != 0) return makeError(where + ": indices: count is not a multiple of 3");
  m.triangles.resize(idx->size() / 3);
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const double v = (*idx)[3 * t + static_cast<std::size_t>(k)];
      if (v >= static_cast<double>(n)) {
        return makeError(where + ": indices: triangle " + std::to_string(t) +
                         " references vertex " + std::to_string(static_cast<std::uint64_t>(v)) +
                         " of " + std::to_string(n));
      }
      m.triangles[t][static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(v);
    }
  }
  return m;
}
}  // namespace

core::Expected<TriangleMesh> loadGlb(const std::string& path) {
  auto bytes = detail::readFile(path);
  if (!bytes.ok()) return bytes.error();
  return parseGlb(*bytes, path);
}

}  // namespace nasion::phm
