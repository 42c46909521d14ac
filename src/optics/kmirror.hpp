// optics/kmirror.hpp: the K-mirror field derotator as a map of the focal plane.
//
// A K-mirror is three plane mirrors: an odd number of reflections, so it flips parity, and
// turning it by an angle turns the image by twice that angle (lvmtan TRANS.SKY = 2 x TRANS.DEG).
// On the focal plane it is the reflection across a line through the axis at angle
// (mechanical - zero_offset) from the +x axis, counter-clockwise. Pure; thread-safe.
#pragma once

#include "core/angle.hpp"
#include "optics/siderostat.hpp"

namespace lvmagp::optics {

struct KMirrorGeometry {
  // Mechanical angle at which the reflection line lies along the focal-plane +x axis.
  core::Angle zero_offset = core::Angle::from_deg(0.0);
};

// The 2x2 map of focal-plane offsets through the K-mirror at a mechanical angle.
Matrix2 kmirror_map(core::Angle mechanical, const KMirrorGeometry& geometry = {});

// The mechanical angle, in [-90, 90) deg (the K-mirror repeats every 180 deg), that gives the
// field leaving the K-mirror the position angle `pa` (east of north, of the +y axis), for a field
// arriving with the map `sky_to_plane` (sky east/north -> focal plane x/y). The parity is set by
// the optics (flipped by the K-mirror), not by the angle.
core::Angle kmirror_angle_for(const Matrix2& sky_to_plane, core::Angle pa,
                              const KMirrorGeometry& geometry = {});

}  // namespace lvmagp::optics
