// The MakeHuman head (assets/makehuman-head, CC0): a linear head model
//   v(w) = base + sum_k w_k target_k
// over the skin of the head and neck, and its fit to a measured surface: a similarity transform
// and the weights, jointly, with a Gaussian prior on the weights (Tikhonov), by alternating
// point-to-plane Gauss-Newton steps over closest-point correspondences.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/enroll/Surface.hpp"

namespace nasion::enroll {

struct TargetOffsets {
  std::string name;  // "<area>/<file stem>", e.g. "nose/nose-flaring-incr"
  std::vector<std::uint32_t> index;
  std::vector<Eigen::Vector3f> offsetMm;  // RAS, mm
};

struct LinearHead {
  std::vector<Eigen::Vector3f> base;  // RAS (x right, y anterior, z superior), mm; origin at
                                      // the centroid of the base mesh
  std::vector<Triangle> triangles;    // counter-clockwise seen from outside
  std::vector<TargetOffsets> targets;
  // Joint centres of the base mesh (joints.txt: eyes, jaw, head), same frame.
  std::vector<std::pair<std::string, Eigen::Vector3f>> joints;
  const Eigen::Vector3f* joint(const std::string& name) const;

  // base + sum_k w_k target_k (weights.size() == targets.size()).
  std::vector<Eigen::Vector3f> shape(std::span<const double> weights) const;
  // The index of a target by name, or -1.
  int find(const std::string& name) const;
};

// Reads DIR/head.obj, DIR/joints.txt and DIR/targets/<area>/*.target (MakeHuman's formats,
// decimetres, y up, z forward, x to the model's left) into S_head's axes and millimetres. Errors
// name the file and line.
core::Expected<LinearHead> loadMakeHuman(const std::string& dir);

struct SimilarityFit {
  double scale = 1.0;
  core::Se3 data_T_model;       // rotation and translation; the model is scaled first
  std::vector<double> weights;  // one per target
  double rmsMm = 0;             // point-to-plane RMS of the inliers at the end
  double inlierFraction = 0;
  int iterations = 0;
};

struct FitOptions {
  int iterations = 30;
  double startScale = 1.0;
  double maxDistanceMm = 10.0, finalDistanceMm = 4.0;  // correspondence gate, shrinking
  double priorWeight = 50.0;       // lambda of lambda * |w|^2 against the mm^2 of the residuals
  std::vector<int> activeTargets;  // the targets that are fitted (empty: all); others stay 0
};

// Fits the model's vertices where `modelMask` is 1 (the region the data covers, e.g. the face)
// onto `data`, from the start transform (scale 1 and data_T_model). Fails when too few vertices
// find a correspondence.
core::Expected<SimilarityFit> fitLinearHead(const LinearHead& head,
                                            std::span<const std::uint8_t> modelMask,
                                            const Surface& data, const core::Se3& start,
                                            const FitOptions& options = {});

}  // namespace nasion::enroll
