#include "nasion/tracking/enroll/MakeHuman.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace nasion::enroll {

namespace {

// MakeHuman's decimetres, (x left, y up, z forward) -> S_head's mm, (x right, y anterior, z up).
Eigen::Vector3f toRas(double x, double y, double z) {
  return Eigen::Vector3f(static_cast<float>(-100.0 * x), static_cast<float>(100.0 * z),
                         static_cast<float>(100.0 * y));
}

core::Error lineError(const std::string& file, int line, const std::string& what) {
  return core::makeError(file + ":" + std::to_string(line) + ": " + what);
}

core::Status readObj(const std::string& path, LinearHead& h) {
  std::ifstream f(path);
  if (!f) return core::makeError(path + ": cannot open");
  std::string line;
  int n = 0;
  std::vector<std::vector<std::uint32_t>> faces;
  while (std::getline(f, line)) {
    ++n;
    std::istringstream in(line);
    std::string tag;
    in >> tag;
    if (tag == "v") {
      double x = 0, y = 0, z = 0;
      if (!(in >> x >> y >> z)) return lineError(path, n, "a vertex needs three numbers");
      h.base.push_back(toRas(x, y, z));
    } else if (tag == "f") {
      std::vector<std::uint32_t> face;
      std::string item;
      while (in >> item) {
        const long idx = std::strtol(item.c_str(), nullptr, 10);
        if (idx < 1) return lineError(path, n, "face index '" + item + "' is not 1-based");
        face.push_back(static_cast<std::uint32_t>(idx - 1));
      }
      if (face.size() < 3) return lineError(path, n, "a face needs 3 or more vertices");
      faces.push_back(std::move(face));
    }
  }
  // Faces (quads) become fans. MakeHuman's winding is counter-clockwise seen from outside, and
  // the axis change is a proper rotation (determinant +1), which keeps it.
  for (const auto& face : faces) {
    for (std::size_t k = 1; k + 1 < face.size(); ++k) {
      const Triangle t{face[0], face[k], face[k + 1]};
      for (std::uint32_t i : t) {
        if (i >= h.base.size())
          return core::makeError(path + ": a face references vertex " + std::to_string(i + 1) +
                                 " of " + std::to_string(h.base.size()));
      }
      h.triangles.push_back(t);
    }
  }
  if (h.base.empty() || h.triangles.empty()) return core::makeError(path + ": no mesh");
  // The origin at the centroid: MakeHuman's is at the pelvis, 0.7 m below, where a change of
  // scale and a translation are nearly the same motion.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : h.base) c += v.cast<double>();
  c /= static_cast<double>(h.base.size());
  for (auto& v : h.base) v -= c.cast<float>();
  h.joints.clear();
  const std::string jpath = path.substr(0, path.rfind('/')) + "/joints.txt";
  std::ifstream j(jpath);
  if (!j) return core::makeError(jpath + ": cannot open");
  n = 0;
  while (std::getline(j, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    std::string name;
    double x = 0, y = 0, z = 0;
    if (!(in >> name >> x >> y >> z)) return lineError(jpath, n, "expected 'NAME X Y Z'");
    h.joints.emplace_back(name, toRas(x, y, z) - c.cast<float>());
  }
  return core::Ok{};
}

core::Status readTarget(const std::filesystem::path& path, std::size_t vertices, TargetOffsets& t) {
  std::ifstream f(path);
  if (!f) return core::makeError(path.string() + ": cannot open");
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    long idx = -1;
    double x = 0, y = 0, z = 0;
    if (!(in >> idx >> x >> y >> z))
      return lineError(path.string(), n, "expected 'INDEX DX DY DZ'");
    if (idx < 0 || static_cast<std::size_t>(idx) >= vertices)
      return lineError(path.string(), n,
                       "vertex " + std::to_string(idx) + " of " + std::to_string(vertices));
    t.index.push_back(static_cast<std::uint32_t>(idx));
    t.offsetMm.push_back(toRas(x, y, z));
  }
  return core::Ok{};
}

}  // namespace

std::vector<Eigen::Vector3f> LinearHead::shape(std::span<const double> weights) const {
  std::vector<Eigen::Vector3f> v = base;
  for (std::size_t k = 0; k < targets.size() && k < weights.size(); ++k) {
    if (weights[k] == 0) continue;
    const auto w = static_cast<float>(weights[k]);
    for (std::size_t j = 0; j < targets[k].index.size(); ++j)
      v[targets[k].index[j]] += w * targets[k].offsetMm[j];
  }
  return v;
}

const Eigen::Vector3f* LinearHead::joint(const std::string& name) const {
  for (const auto& [n, p] : joints) {
    if (n == name) return &p;
  }
  return nullptr;
}

int LinearHead::find(const std::string& name) const {
  for (std::size_t k = 0; k < targets.size(); ++k) {
    if (targets[k].name == name) return static_cast<int>(k);
  }
  return -1;
}

core::Expected<LinearHead> loadMakeHuman(const std::string& dir) {
  LinearHead h;
  if (auto s = readObj(dir + "/head.obj", h); !s.ok()) return s.error();
  std::error_code ec;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir + "/targets", ec)) {
    if (e.is_regular_file() && e.path().extension() == ".target") files.push_back(e.path());
  }
  if (ec) return core::makeError(dir + "/targets: " + ec.message());
  std::sort(files.begin(), files.end());
  for (const auto& p : files) {
    TargetOffsets t;
    t.name = p.parent_path().filename().string() + "/" + p.stem().string();
    if (auto s = readTarget(p, h.base.size(), t); !s.ok()) return s.error();
    h.targets.push_back(std::move(t));
  }
  if (h.targets.empty()) return core::makeError(dir + "/targets: no .target files");
  return h;
}

namespace {

struct Correspondence {
  std::uint32_t vertex;
  core::Vec3 q, n;  // the data point and its normal
};

// Closest data points of the model's masked vertices (in the data frame) within maxD.
std::vector<Correspondence> correspond(const std::vector<Eigen::Vector3f>& v,
                                       std::span<const std::uint8_t> mask, double scale,
                                       const core::Se3& T, const Surface& data, double maxD) {
  std::vector<Correspondence> c;
  for (std::uint32_t i = 0; i < v.size(); ++i) {
    if (i >= mask.size() || !mask[i]) continue;
    core::Vec3 q, n;
    if (data.closest(T * (scale * v[i].cast<double>()), maxD, q, n)) c.push_back({i, q, n});
  }
  return c;
}

}  // namespace

core::Expected<SimilarityFit> fitLinearHead(const LinearHead& head,
                                            std::span<const std::uint8_t> modelMask,
                                            const Surface& data, const core::Se3& start,
                                            const FitOptions& o) {
  SimilarityFit fit;
  fit.data_T_model = start;
  fit.scale = o.startScale;
  fit.weights.assign(head.targets.size(), 0.0);
  std::vector<int> active = o.activeTargets;
  if (active.empty()) {
    for (std::size_t k = 0; k < head.targets.size(); ++k) active.push_back(static_cast<int>(k));
  }
  const auto K = static_cast<Eigen::Index>(active.size());
  // Dense per-vertex columns of the active targets: D[k] holds target k's offset at every vertex.
  std::vector<std::vector<Eigen::Vector3f>> D(
      active.size(), std::vector<Eigen::Vector3f>(head.base.size(), Eigen::Vector3f::Zero()));
  for (std::size_t a = 0; a < active.size(); ++a) {
    const TargetOffsets& t = head.targets[static_cast<std::size_t>(active[a])];
    for (std::size_t j = 0; j < t.index.size(); ++j) D[a][t.index[j]] = t.offsetMm[j];
  }
  for (int it = 0; it < o.iterations; ++it) {
    const double f = o.iterations > 1 ? std::min(1.0, 2.0 * it / (o.iterations - 1)) : 1.0;
    const double maxD = o.maxDistanceMm + (o.finalDistanceMm - o.maxDistanceMm) * f;
    const std::vector<Eigen::Vector3f> v = head.shape(fit.weights);
    const std::vector<Correspondence> c =
        correspond(v, modelMask, fit.scale, fit.data_T_model, data, maxD);
    fit.iterations = it + 1;
    if (c.size() < 20)
      return core::makeError("MakeHuman fit: only " + std::to_string(c.size()) +
                             " model points found the data");
    // 1. The similarity: parameters (t, w, log s), left perturbation of p = s T v.
    {
      Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
      Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
      for (const Correspondence& k : c) {
        const core::Vec3 p = fit.data_T_model * (fit.scale * v[k.vertex].cast<double>());
        const double r = k.n.dot(p - k.q);
        Eigen::Matrix<double, 7, 1> J;
        // d p / d log s = the scaled model point rotated: p - t.
        J << k.n, p.cross(k.n), k.n.dot(p - fit.data_T_model.translation());
        A += J * J.transpose();
        b += J * r;
      }
      const Eigen::Matrix<double, 7, 1> d = -(A + 1e-6 * decltype(A)::Identity()).ldlt().solve(b);
      fit.scale *= std::exp(d(6));
      // The scale step moves points about the translation: p = s R v + t stays consistent.
      fit.data_T_model = fit.data_T_model.plus(d.head<6>());
    }
    // 2. The weights, linear given the similarity:
    //    r = n.(s R (v0 + D w) + t - q),  minimised with lambda |w|^2.
    {
      Eigen::MatrixXd A = o.priorWeight * Eigen::MatrixXd::Identity(K, K);
      Eigen::VectorXd b = Eigen::VectorXd::Zero(K);
      const core::Mat3 sR = fit.scale * fit.data_T_model.rotation().toRotationMatrix();
      std::vector<double> inactiveW = fit.weights;
      for (int a : active) inactiveW[static_cast<std::size_t>(a)] = 0;
      const std::vector<Eigen::Vector3f> vFixed = head.shape(inactiveW);
      Eigen::VectorXd J(K);
      for (const Correspondence& k : c) {
        const core::Vec3 ns = sR.transpose() * k.n;
        for (Eigen::Index a = 0; a < K; ++a)
          J(a) = ns.dot(D[static_cast<std::size_t>(a)][k.vertex].cast<double>());
        const double r0 =
            k.n.dot(sR * vFixed[k.vertex].cast<double>() + fit.data_T_model.translation() - k.q);
        A.noalias() += J * J.transpose();
        b.noalias() -= J * r0;
      }
      const Eigen::VectorXd w = A.ldlt().solve(b);
      for (Eigen::Index a = 0; a < K; ++a)
        fit.weights[static_cast<std::size_t>(active[static_cast<std::size_t>(a)])] = w(a);
    }
  }
  const std::vector<Eigen::Vector3f> v = head.shape(fit.weights);
  const std::vector<Correspondence> c =
      correspond(v, modelMask, fit.scale, fit.data_T_model, data, o.finalDistanceMm);
  double sse = 0;
  for (const Correspondence& k : c) {
    const double r = k.n.dot(fit.data_T_model * (fit.scale * v[k.vertex].cast<double>()) - k.q);
    sse += r * r;
  }
  std::size_t masked = 0;
  for (std::size_t i = 0; i < v.size() && i < modelMask.size(); ++i) masked += modelMask[i] ? 1 : 0;
  fit.rmsMm = c.empty() ? 0 : std::sqrt(sse / static_cast<double>(c.size()));
  fit.inlierFraction = masked ? static_cast<double>(c.size()) / static_cast<double>(masked) : 0;
  return fit;
}

}  // namespace nasion::enroll
