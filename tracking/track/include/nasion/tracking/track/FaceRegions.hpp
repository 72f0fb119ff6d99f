// Where the face is in a color image, from a pose: the region of the image to decode for the
// next frame, and the box the shape predictor fits the 68 landmarks in. Keeps the calibration of
// the detector's box against the landmarks, learned from HOG acquisitions. The tracker's ROI
// planner.
#pragma once

#include <array>

#include "nasion/tracking/track/CameraInput.hpp"

namespace nasion::track {

class FaceRegions {
 public:
  explicit FaceRegions(const std::array<Vec3, 68>& phmLandmarks) : m_landmarks(phmLandmarks) {}

  // The full-resolution region (scale 1) around the face of pose ref_T_head in view: the box the
  // shape predictor samples, with a margin. Writes x, y, width, height and scale of out; false
  // (out untouched) when the face does not project into the view.
  bool regionAround(const View& view, const Se3& ref_T_head, Roi& out) const noexcept;

  // Fits the 68 landmarks (full-resolution pixels) in the decoded region of in: inside the box
  // around the face at *around when given (allocation-free), else by face detection (allocates;
  // only to acquire), which also recalibrates the box from a HOG detection. False when there is
  // no decoded region or detection finds no face.
  bool fit(landmarks::Detector& detector, const View& view, const CameraInput& in,
           const Se3* around, std::array<landmarks::Point, 68>& out) noexcept;

 private:
  std::array<Vec3, 68> m_landmarks;  // the PHM's (S_head): what the regions are placed around
  // The detector's box relative to the landmarks' bounding box. Defaults: the median over HOG
  // acquisitions on synthetic sessions (updated by each one).
  double m_boxScale = 1.33, m_boxDx = -0.05, m_boxDy = 0.09;
};

}  // namespace nasion::track
