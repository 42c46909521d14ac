#include "optics/kmirror.hpp"

#include <cmath>

namespace lvmagp::optics {

Matrix2 kmirror_map(core::Angle mechanical, const KMirrorGeometry& geometry) {
  const double two_theta = 2.0 * (mechanical - geometry.zero_offset).rad();
  Matrix2 m;
  m << std::cos(two_theta), std::sin(two_theta), std::sin(two_theta), -std::cos(two_theta);
  return m;
}

core::Angle kmirror_angle_for(const Matrix2& sky_to_plane, core::Angle pa,
                              const KMirrorGeometry& geometry) {
  // Reflection(theta) = Rotation(2 theta) * Reflection(0): the PA leaving the K-mirror is linear
  // in theta with slope +-2; find the intercept and the sign, then solve.
  const Matrix2 flipped = kmirror_map(geometry.zero_offset, geometry) * sky_to_plane;
  const core::Angle pa0 = orientation_of(flipped).pa;
  const core::Angle step = core::Angle::from_deg(1.0);
  const core::Angle pa1 =
      orientation_of(kmirror_map(geometry.zero_offset + step, geometry) * sky_to_plane).pa;
  const double slope = (pa1 - pa0).wrap_pm180().deg() > 0 ? 2.0 : -2.0;
  const core::Angle theta = ((pa - pa0).wrap_pm180() / slope);
  // Solutions repeat every 180 deg of mechanical angle; report the one in [-90, 90).
  return ((geometry.zero_offset + theta) * 2.0).wrap_pm180() / 2.0;
}

}  // namespace lvmagp::optics
