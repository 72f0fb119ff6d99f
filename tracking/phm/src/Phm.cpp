// PHM reader and writer. Layout (little-endian), tracking/phm/README.md:
//   0  char[8]  magic "NASNPHM\0"
//   8  u32      version
//   12 u32      section count
//   16 u64      file size
//   24 u32      CRC-32 of bytes [28, file size)
//   28 sections: char tag[4], u32 reserved (0), u64 length, payload, zero padding to 4 bytes
#include "nasion/tracking/phm/Phm.hpp"

#include <cmath>
#include <cstring>
#include <fstream>

#include "ReadFile.hpp"

namespace nasion::phm {

using core::makeError;

namespace {

constexpr char kMagic[8] = {'N', 'A', 'S', 'N', 'P', 'H', 'M', '\0'};
constexpr std::size_t kHeaderSize = 28;
constexpr std::size_t kSectionHeader = 16;
constexpr std::uint64_t kMaxElements = 50'000'000;

struct Writer {
  std::vector<std::uint8_t> out;
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void f32(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    u32(u);
  }
  void f64(double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, 8);
    u64(u);
  }
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    out.insert(out.end(), b, b + n);
  }
  std::size_t begin(const char (&tag)[5]) {
    bytes(tag, 4);
    u32(0);
    u64(0);  // length, patched by end()
    return out.size();
  }
  void end(std::size_t start) {
    const std::uint64_t len = out.size() - start;
    for (int i = 0; i < 8; ++i)
      out[start - 8 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(len >> (8 * i));
    while (out.size() % 4 != 0) out.push_back(0);
  }
};

struct Reader {
  std::span<const std::uint8_t> b;
  std::string where;
  std::uint32_t u32(std::size_t at) const {
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | b[at + static_cast<std::size_t>(i)];
    return v;
  }
  std::uint64_t u64(std::size_t at) const {
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | b[at + static_cast<std::size_t>(i)];
    return v;
  }
  float f32(std::size_t at) const {
    const std::uint32_t u = u32(at);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  double f64(std::size_t at) const {
    const std::uint64_t u = u64(at);
    double d;
    std::memcpy(&d, &u, 8);
    return d;
  }
  core::Error fail(std::size_t offset, const std::string& what) const {
    return makeError(where + ": offset " + std::to_string(offset) + ": " + what);
  }
};

}  // namespace

std::uint32_t crc32(std::span<const std::uint8_t> bytes) noexcept {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::uint8_t v : bytes) c = table[(c ^ v) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

const NamedPoint* HeadModel::find(std::string_view name) const noexcept {
  for (const NamedPoint& p : points) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

core::Expected<std::vector<std::uint8_t>> serializePhm(const HeadModel& m) {
  if (m.normals.size() != m.vertices.size() || m.faceMask.size() != m.vertices.size()) {
    return makeError("phm: normals and face mask need one entry per vertex");
  }
  if (m.vertices.size() > kMaxElements || m.triangles.size() > kMaxElements)
    return makeError("phm: mesh too large");
  Writer w;
  w.bytes(kMagic, 8);
  w.u32(kFormatVersion);
  w.u32(m.provenance.empty() ? 7 : 8);
  w.u64(0);  // file size, patched below
  w.u32(0);  // CRC, patched below
  std::size_t s = w.begin("META");
  w.bytes(m.subjectId.data(), m.subjectId.size());
  w.end(s);
  s = w.begin("VERT");
  for (const auto& v : m.vertices) w.f32(v.x()), w.f32(v.y()), w.f32(v.z());
  w.end(s);
  s = w.begin("NORM");
  for (const auto& v : m.normals) w.f32(v.x()), w.f32(v.y()), w.f32(v.z());
  w.end(s);
  s = w.begin("TRIS");
  for (const auto& t : m.triangles) w.u32(t[0]), w.u32(t[1]), w.u32(t[2]);
  w.end(s);
  s = w.begin("FACE");
  w.bytes(m.faceMask.data(), m.faceMask.size());
  w.end(s);
  s = w.begin("LM68");
  for (const auto& p : m.landmarks) w.f64(p.x()), w.f64(p.y()), w.f64(p.z());
  w.end(s);
  s = w.begin("NPTS");
  w.u32(static_cast<std::uint32_t>(m.points.size()));
  for (const NamedPoint& p : m.points) {
    if (p.name.empty() || p.name.size() > kMaxNameLength) {
      return makeError("phm: named point '" + p.name + "': names are 1 to 15 bytes");
    }
    char name[16] = {};  // zero-filled: the copy below leaves it NUL-terminated
    std::copy(p.name.begin(), p.name.end(), name);
    w.bytes(name, 16);
    w.f64(p.pMm.x()), w.f64(p.pMm.y()), w.f64(p.pMm.z());
  }
  w.end(s);
  if (!m.provenance.empty()) {
    s = w.begin("PROV");
    w.bytes(m.provenance.data(), m.provenance.size());
    w.end(s);
  }
  const std::uint64_t size = w.out.size();
  for (int i = 0; i < 8; ++i)
    w.out[16 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(size >> (8 * i));
  const std::uint32_t crc = crc32(std::span<const std::uint8_t>(w.out).subspan(kHeaderSize));
  for (int i = 0; i < 4; ++i)
    w.out[24 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (8 * i));
  return std::move(w.out);
}

core::Expected<HeadModel> parsePhm(std::span<const std::uint8_t> b, std::string_view source) {
  Reader r{b, std::string(source)};
  if (b.size() < kHeaderSize || std::memcmp(b.data(), kMagic, 8) != 0) {
    return r.fail(0, "not a PHM file (magic \"NASNPHM\" missing)");
  }
  const std::uint32_t version = r.u32(8);
  if (version != kFormatVersion) {
    return r.fail(8, "version " + std::to_string(version) + " (this build reads version " +
                         std::to_string(kFormatVersion) + ")");
  }
  const std::uint32_t sections = r.u32(12);
  const std::uint64_t size = r.u64(16);
  if (size != b.size()) {
    return r.fail(16, "file size field says " + std::to_string(size) + " bytes, the file has " +
                          std::to_string(b.size()) + " (truncated or padded)");
  }
  const std::uint32_t crc = crc32(b.subspan(kHeaderSize));
  if (crc != r.u32(24)) return r.fail(24, "checksum mismatch: the file is damaged");

  HeadModel m;
  bool seen[7] = {};
  const char* const required[7] = {"META", "VERT", "NORM", "TRIS", "FACE", "LM68", "NPTS"};
  std::size_t at = kHeaderSize;
  std::size_t vertexCount = 0;
  bool haveVertices = false;
  std::size_t trisAt = 0;  // TRIS is checked against the vertex count once all is read
  for (std::uint32_t k = 0; k < sections; ++k) {
    if (at + kSectionHeader > b.size())
      return r.fail(at, "section " + std::to_string(k) + " header runs past the end");
    const std::string tag(reinterpret_cast<const char*>(&b[at]), 4);
    const std::uint64_t len = r.u64(at + 8);
    const std::size_t data = at + kSectionHeader;
    if (len > b.size() - data)
      return r.fail(at,
                    "section " + tag + ": length " + std::to_string(len) + " runs past the end");
    const std::string sec = "section " + tag;
    for (int i = 0; i < 7; ++i) {
      if (tag == required[i]) {
        if (seen[i]) return r.fail(at, sec + ": appears twice");
        seen[i] = true;
      }
    }
    if (tag == "META") {
      m.subjectId.assign(reinterpret_cast<const char*>(&b[data]), len);
    } else if (tag == "PROV") {
      m.provenance.assign(reinterpret_cast<const char*>(&b[data]), len);
    } else if (tag == "VERT" || tag == "NORM") {
      if (len % 12 != 0)
        return r.fail(at, sec + ": length " + std::to_string(len) + " is not a multiple of 12");
      auto& v = tag == "VERT" ? m.vertices : m.normals;
      v.resize(len / 12);
      for (std::size_t i = 0; i < v.size(); ++i) {
        v[i] = {r.f32(data + 12 * i), r.f32(data + 12 * i + 4), r.f32(data + 12 * i + 8)};
        if (!v[i].allFinite())
          return r.fail(data + 12 * i, sec + ": entry " + std::to_string(i) + " is not finite");
      }
      if (tag == "VERT") {
        vertexCount = v.size();
        haveVertices = true;
      }
    } else if (tag == "TRIS") {
      if (len % 12 != 0) return r.fail(at, sec + ": length is not a multiple of 12");
      m.triangles.resize(len / 12);
      for (std::size_t i = 0; i < m.triangles.size(); ++i) {
        m.triangles[i] = {r.u32(data + 12 * i), r.u32(data + 12 * i + 4), r.u32(data + 12 * i + 8)};
      }
      trisAt = at;
    } else if (tag == "FACE") {
      m.faceMask.assign(&b[data], &b[data] + len);
    } else if (tag == "LM68") {
      if (len != kLandmarkCount * 24) {
        return r.fail(at, sec + ": " + std::to_string(len) +
                              " bytes, expected 68 landmarks x 3 doubles (1632)");
      }
      for (std::size_t i = 0; i < kLandmarkCount; ++i) {
        m.landmarks[i] = {r.f64(data + 24 * i), r.f64(data + 24 * i + 8),
                          r.f64(data + 24 * i + 16)};
        if (!m.landmarks[i].allFinite())
          return r.fail(data + 24 * i, sec + ": landmark " + std::to_string(i) + " is not finite");
      }
    } else if (tag == "NPTS") {
      if (len < 4) return r.fail(at, sec + ": too short");
      const std::uint32_t n = r.u32(data);
      if (len != 4 + static_cast<std::uint64_t>(n) * 40) {
        return r.fail(at, sec + ": " + std::to_string(n) + " points need " +
                              std::to_string(4 + std::uint64_t{n} * 40) +
                              " bytes, the section has " + std::to_string(len));
      }
      for (std::uint32_t i = 0; i < n; ++i) {
        const std::size_t p = data + 4 + 40 * static_cast<std::size_t>(i);
        const char* name = reinterpret_cast<const char*>(&b[p]);
        const std::size_t nameLen = strnlen(name, 16);
        if (nameLen == 0 || nameLen == 16)
          return r.fail(p, sec + ": point " + std::to_string(i) + ": name empty or not terminated");
        NamedPoint np{std::string(name, nameLen), {r.f64(p + 16), r.f64(p + 24), r.f64(p + 32)}};
        if (!np.pMm.allFinite()) return r.fail(p, sec + ": point '" + np.name + "' is not finite");
        m.points.push_back(std::move(np));
      }
    }  // unknown sections: skipped, for readers of later minor additions
    at = data + static_cast<std::size_t>(len);
    while (at % 4 != 0) ++at;
  }
  for (int i = 0; i < 7; ++i) {
    if (!seen[i]) return r.fail(at, std::string("section ") + required[i] + " is missing");
  }
  if (!haveVertices || m.normals.size() != vertexCount) {
    return r.fail(at, "section NORM: " + std::to_string(m.normals.size()) + " normals for " +
                          std::to_string(vertexCount) + " vertices");
  }
  if (m.faceMask.size() != vertexCount) {
    return r.fail(at, "section FACE: " + std::to_string(m.faceMask.size()) + " entries for " +
                          std::to_string(vertexCount) + " vertices");
  }
  for (std::size_t i = 0; i < m.triangles.size(); ++i) {
    for (std::uint32_t v : m.triangles[i]) {
      if (v >= vertexCount) {
        return r.fail(trisAt, "section TRIS: triangle " + std::to_string(i) +
                                  " references vertex " + std::to_string(v) + " of " +
                                  std::to_string(vertexCount));
      }
    }
  }
  return m;
}

core::Status validatePhm(const HeadModel& m, std::string_view source) {
  const auto fail = [&](const std::string& why) -> core::Status {
    return makeError(std::string(source) + ": unusable head model: " + why);
  };
  const std::size_t n = m.vertices.size();
  if (n < kMinVertices)
    return fail(std::to_string(n) + " vertices, at least " + std::to_string(kMinVertices) +
                " needed");
  if (m.triangles.size() < kMinTriangles) {
    return fail(std::to_string(m.triangles.size()) + " triangles, at least " +
                std::to_string(kMinTriangles) + " needed");
  }
  if (m.normals.size() != n || m.faceMask.size() != n)
    return fail("normals and face mask need one entry per vertex");
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.vertices[i].allFinite() || m.vertices[i].cast<double>().norm() > kMaxExtentMm) {
      return fail("vertex " + std::to_string(i) + " is not finite or farther than " +
                  std::to_string(static_cast<int>(kMaxExtentMm)) + " mm from the origin");
    }
    const double len = m.normals[i].cast<double>().norm();
    if (!std::isfinite(len) || std::abs(len - 1.0) > kMaxNormalLengthError) {
      return fail("normal " + std::to_string(i) + " has length " + std::to_string(len) +
                  " (expected 1)");
    }
  }
  std::size_t degenerate = 0, faceVertices = 0;
  double faceAreaMm2 = 0;
  for (std::uint8_t f : m.faceMask) faceVertices += f != 0 ? 1 : 0;
  for (std::size_t i = 0; i < m.triangles.size(); ++i) {
    const auto& t = m.triangles[i];
    if (t[0] >= n || t[1] >= n || t[2] >= n)
      return fail("triangle " + std::to_string(i) + " references a vertex out of range");
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
      return fail("triangle " + std::to_string(i) + " repeats a vertex");
    const Eigen::Vector3d a = m.vertices[t[0]].cast<double>();
    const double area =
        0.5 *
        (m.vertices[t[1]].cast<double>() - a).cross(m.vertices[t[2]].cast<double>() - a).norm();
    if (area < kDegenerateAreaMm2) ++degenerate;
    if (m.faceMask[t[0]] != 0 && m.faceMask[t[1]] != 0 && m.faceMask[t[2]] != 0)
      faceAreaMm2 += area;
  }
  if (static_cast<double>(degenerate) >
      kMaxDegenerateFraction * static_cast<double>(m.triangles.size())) {
    return fail(std::to_string(degenerate) + " of " + std::to_string(m.triangles.size()) +
                " triangles have no area (degenerate)");
  }
  if (faceVertices == 0) return fail("the face mask is empty");
  if (faceAreaMm2 < kMinFaceAreaMm2) {
    return fail("the face region's triangles cover " + std::to_string(faceAreaMm2) +
                " mm^2, at least " + std::to_string(static_cast<int>(kMinFaceAreaMm2)) + " needed");
  }
  core::Vec3 centroid = core::Vec3::Zero();
  for (const core::Vec3& p : m.landmarks) {
    if (!p.allFinite() || p.norm() > kMaxExtentMm)
      return fail("a landmark is not finite or too far");
    centroid += p;
  }
  centroid /= static_cast<double>(kLandmarkCount);
  double spread2 = 0;
  for (const core::Vec3& p : m.landmarks) spread2 += (p - centroid).squaredNorm();
  const double spreadMm = std::sqrt(spread2 / static_cast<double>(kLandmarkCount));
  if (spreadMm < kMinLandmarkSpreadMm) {
    return fail("the 68 landmarks lie within " + std::to_string(spreadMm) +
                " mm (RMS) of their centroid, at least " +
                std::to_string(static_cast<int>(kMinLandmarkSpreadMm)) + " needed");
  }
  return core::Ok{};
}

core::Expected<HeadModel> loadPhm(const std::string& path) {
  auto bytes = detail::readFile(path);
  if (!bytes.ok()) return bytes.error();
  auto m = parsePhm(*bytes, path);
  if (!m.ok()) return m;
  if (core::Status s = validatePhm(*m, path); !s.ok()) return s.error();
  return m;
}

core::Status savePhm(const HeadModel& model, const std::string& path) {
  auto bytes = serializePhm(model);
  if (!bytes.ok()) return bytes.error();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return makeError(path + ": cannot open for writing");
  out.write(reinterpret_cast<const char*>(bytes->data()),
            static_cast<std::streamsize>(bytes->size()));
  if (!out) return makeError(path + ": write failed");
  return core::Ok{};
}

}  // namespace nasion::phm
