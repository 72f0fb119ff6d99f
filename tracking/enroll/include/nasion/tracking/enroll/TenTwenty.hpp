// The 10-20 EEG positions on a scalp surface (Jasper 1958; Oostenveld & Praamstra 2001 for the
// T7/T8/P7/P8 names), from the four fiducials: the one implementation shared by the synthetic
// subjects (sim/subject) and the enrolled models, so that both sides of a comparison mean the
// same positions.
//
// Construction, all arc lengths measured on the surface: rays from the centre c (the midpoint of
// the preauricular points moved into the midsagittal plane through the nasion) trace
//   - the midline, nasion to inion over the vertex: Fpz, Fz, Cz, Pz, Oz at 10, 30, 50, 70, 90 %;
//   - the coronal arc, lpa to rpa through Cz: T7, C3, C4, T8 at 10, 30, 70, 90 % (50 % is Cz);
//   - the circumference through Fpz, T7, Oz and T8 (its plane parallel to T7-T8 and Fpz-Oz through
//     their mean; a full turn from Fpz towards T7, rays from c moved into that plane): Fp1, F7,
//     P7, O1, O2, P8, F8, Fp2 at 5, 15, 35, 45, 55, 65, 85, 95 %;
//   - F3, F4, P3, P4 where the ray along the mean direction (from c) of their four neighbours
//     (F3: Fz, F7, Fp1, C3) meets the surface.
// The frame is the surface's: "up" is (rpa - lpa) x (nasion - c), so a model in its own RAS frame
// (an MRI scalp) needs no conversion.
#pragma once

#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/enroll/Surface.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::enroll {

struct Fiducials {
  core::Vec3 nasion = core::Vec3::Zero(), inion = core::Vec3::Zero();
  core::Vec3 lpa = core::Vec3::Zero(), rpa = core::Vec3::Zero();
};

// The 21 positions named as in tracking/phm/README.md (Fpz ... O2), in a fixed order. Fails,
// naming the arc, when a ray misses the surface (a surface that does not cover the scalp).
core::Expected<std::vector<phm::NamedPoint>> placeTenTwenty(const Surface& scalp,
                                                            const Fiducials& f);

// The centre c the arcs are traced from (see above).
core::Vec3 tenTwentyCentre(const Fiducials& f) noexcept;

}  // namespace nasion::enroll
