// Do the rig's two depth cameras agree about the face? The subordinate depth camera's readings of
// the face (its pixels chosen where the PHM's face points, at the fused pose, project) are put in
// S_ref through the rig's calibration and aligned to the master depth camera's surface by
// point-to-plane Gauss-Newton (the master's normals from its own neighbouring readings). The
// correction found is the rig's error, whatever the PHM's shape: the PHM only says where to look,
// and both surfaces are measurements. With the subordinate where rig.json says, the correction is
// the identity to within the sensors' noise; with a subordinate moved since calibration,
//   correction = ref_T_sub(true) * ref_T_sub(rig.json)^-1.
// Pure; nothing allocates.
#pragma once

#include "nasion/tracking/depth/PointToPlane.hpp"

namespace nasion::depth {

struct DepthAgreementConfig {
  int iterations = 5;
  double gateMm = 10.0;  // association: within this of the master's surface (half after two steps)
  double huberMm = 2.0;
  int normalSpanPx = 2;        // the master's normal from the readings this far on each side
  double maxNormalStepMm = 8;  // neighbours further apart along the ray are an edge: no normal
};

struct DepthAgreementResult {
  core::SolveStatus status = core::SolveStatus::TooFewResiduals;
  Se3 correction;  // moves the subordinate's face onto the master's, in S_ref
  int points = 0;  // residuals at the last step
  double rmsMm = -1;
  bool ok() const noexcept { return core::succeeded(status); }
};

// biasMm: the time-of-flight bias removed from both cameras' readings along their rays.
DepthAgreementResult depthAgreement(const PointToPlaneTerm& term, const DepthImages& depth,
                                    const Se3& ref_T_head, double biasMm,
                                    const DepthAgreementConfig& config = {}) noexcept;

}  // namespace nasion::depth
