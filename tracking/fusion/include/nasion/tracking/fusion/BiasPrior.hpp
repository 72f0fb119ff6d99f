// The fused solve's prior on the depth bias b (parameter 6 of core::NormalEquations): the running
// estimate from earlier frames, with its standard deviation. Header-only.
#pragma once

#include "nasion/tracking/core/GaussNewton.hpp"

namespace nasion::fusion {

struct BiasPrior {
  double meanMm = 0;
  double sigmaMm = 0.3;

  // r = b - mean (mm), weight 1 / sigma^2; J, if given, is dr/db = 1.
  double residual(double biasMm, double* J = nullptr) const noexcept {
    if (J != nullptr) *J = 1.0;
    return biasMm - meanMm;
  }
  // Adds the prior to H and g. It constrains a parameter, not the pose: it adds neither to chi^2
  // nor to the residual count the covariance's scale is computed from.
  void accumulate(double biasMm, core::NormalEquations& ne) const noexcept {
    const double wp = 1.0 / (sigmaMm * sigmaMm);
    ne.H(6, 6) += wp;
    ne.g(6) += wp * residual(biasMm);
  }
};

}  // namespace nasion::fusion
