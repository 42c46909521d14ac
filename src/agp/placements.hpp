// agp/placements.hpp: learning where the guide cameras really are, from their own solved frames.
//
// The config's placements (optics::lvm_camera_placement) are how the cameras were believed to be
// mounted; the real ones differ by arcseconds and hundredths of a degree. The sky shows part of
// that: each camera's own solved WCS gives the field's true orientation and scale on that chip,
// which the joint full-frame fit over all cameras (built through the placements) gets wrong when
// the placements are wrong: cameras rotated on their mounts turn their own fields against the
// joint one, each by its own angle; cameras set too far apart or turned about each other shrink
// or turn the joint fit against all of them alike. refine_placements() moves the placements by
// `gain` of what one exposure says: each camera's rotation by its angle less the cameras' mean,
// the cameras' centres about `pivot` (the IFU pixel, whose sky the move leaves alone) by the mean
// angle and scale, and by each camera's local offset from the joint fit less the mean. What the sky
// cannot tell (the frame's common shift, rotation and scale: where the IFU is) stays where it was:
// the IFU registration (agp/ifu_calibration.hpp) measures that against the fibres. Pure;
// thread-safe.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "agp/acquisition.hpp"
#include "astrometry/wcs.hpp"
#include "optics/focal_plane.hpp"

namespace lvmagp::agp {

// What one exposure says of one camera against the joint fit.
struct PlacementDeviation {
  int index = -1;               // into the placements
  double rotation_deg = 0;      // the camera's own field, turned against the joint fit's (CCW)
  double scale = 0;             // the camera's own scale over the joint fit's, less 1
  double dx_px = 0, dz_px = 0;  // the chip centre's own sky, in the joint fit, less its placement
};

// The deviations of the cameras that solved on their own (own WCS, >= 5 matches); a camera whose
// deviation is beyond any mounting error (2 deg, 2 %, 200 px) is left out as a bad solution.
std::vector<PlacementDeviation> placement_deviations(
    std::span<const optics::CameraPlacement> placements, std::span<const CameraMatches> cams,
    const astrometry::Wcs& joint);

// The placements moved by `gain` in (0, 1] of the deviations, turned and scaled about `pivot`
// (full-frame px); unchanged with fewer than two deviations.
std::vector<optics::CameraPlacement> refine_placements(
    std::span<const optics::CameraPlacement> placements,
    std::span<const PlacementDeviation> deviations, double gain, std::array<double, 2> pivot);

}  // namespace lvmagp::agp
