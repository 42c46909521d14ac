// optics/siderostat.hpp: the LVM two-mirror alt-alt siderostat and the sky it puts on the
// focal plane of a fixed telescope.
//
// Geometry (PWI4 "equatorial mode with a horizontal polar axis", reference/lvm-software.md §4.1):
// the polar axis (axis0) is horizontal and points to the polar-axis azimuth (north at LVM); the
// declination-like axis (axis1) is perpendicular to it and turns with axis0. M2 sits on the polar
// axis at 45 deg and turns with axis0; M1 sits on axis1, 240 mm from M2, at 45 deg, and turns with
// axis1. Light goes sky -> M1 -> (along axis1) -> M2 -> (along the polar axis) -> the fixed
// refractor. With both axes at 0 the siderostat points at the zenith; the singular point is the
// horizon point of the polar axis (the paper's "north horizon", Sec. 5.3).
//
// Vectors are unit directions in the local horizontal frame: x east, y north, z up. Angles are
// geometric axis angles (0, 0 = zenith); PWI4's mechanical readings differ by constant offsets
// (SiderostatGeometry). The sky-to-focal-plane map is built by composing the two mirror
// reflections (I - 2 n n^T) and the lens inversion, so parity and field orientation are exact at
// every pointing. Pure functions of their inputs; thread-safe. Failures: core::Error.
#pragma once

#include <Eigen/Core>

#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::optics {

using Vector3 = Eigen::Vector3d;
using Matrix2 = Eigen::Matrix2d;
using Matrix3 = Eigen::Matrix3d;

// Local horizontal frame helpers (azimuth from north through east).
Vector3 direction_from_altaz(core::Angle azimuth, core::Angle altitude);
struct AltAz {
  core::Angle azimuth;   // [0, 360)
  core::Angle altitude;  // [-90, 90]
};
AltAz altaz_from_direction(const Vector3& direction);

// The celestial pole of the site's hemisphere-independent north, in the local frame: (0, cos lat,
// sin lat).
Vector3 north_celestial_pole(core::Angle latitude);

// The tangent-plane basis of the sky at a direction: east and north unit vectors (north towards
// the north celestial pole, east = north x direction, so east is to the left when looking out
// with north up). Undefined at the poles themselves (a precondition: |direction . pole| < 1).
struct SkyBasis {
  Vector3 east;
  Vector3 north;
};
SkyBasis sky_basis(const Vector3& direction, core::Angle latitude);

struct SiderostatGeometry {
  // Azimuth the polar axis points to (lvmtipo azang: 0 at LCO, 180 at MPIA).
  core::Angle polar_axis_azimuth = core::Angle::from_deg(0.0);
  // +1: the fixed telescope looks along the polar axis towards its azimuth (the beam leaving M2
  // travels opposite to it); -1: the telescope sits on the other side.
  int telescope_side = +1;
  // Distance M1-M2 along axis1 (lvmtipo m1m2dist), for ray tracing; it does not change angles.
  double m1_m2_distance_mm = 240.0;
  // Mechanical position reported by PWI4 = geometric angle + offset (lvmtipo optics.yaml
  // m2_off / m1_off are of this kind; they are a calibration, 0 by default).
  core::Angle axis0_offset = core::Angle::from_deg(0.0);
  core::Angle axis1_offset = core::Angle::from_deg(0.0);
  // Directions closer than this to the singular point have no unique axis0 angle.
  core::Angle singularity_radius = core::Angle::from_arcmin(1.0);

  core::Status validate() const;
};

// Geometric axis angles: axis0 turns about the polar axis, axis1 about the declination-like
// axis; (0, 0) points at the zenith.
struct SiderostatAxes {
  core::Angle axis0;
  core::Angle axis1;
};

// The orientation of the sky on an image plane, in the terms a TAN WCS uses: the position angle
// (east of north) of the plane's +y axis, and the parity (+1: as seen on the sky, east to the
// left of north; -1: mirrored). See docs/conventions.md.
struct FieldOrientation {
  core::Angle pa;
  int parity = +1;
};

// The 2x2 map from small sky offsets (east, north; radians) to image-plane offsets (x, y;
// radians, multiply by the focal length for mm), and its orientation.
FieldOrientation orientation_of(const Matrix2& sky_to_plane);

class Siderostat {
 public:
  explicit Siderostat(SiderostatGeometry geometry = {});

  const SiderostatGeometry& geometry() const { return geometry_; }

  // Axis angles that point the beam at `direction` (axis1 in [-90, 90], axis0 in (-180, 180]).
  // Every direction is reachable except within geometry().singularity_radius of the two horizon
  // points of the polar axis, where axis0 is undefined (an error); altitude limits are the
  // caller's (the mount's) business.
  core::Result<SiderostatAxes> axes_for(const Vector3& direction) const;
  // The sky direction the beam goes to at the given axis angles.
  Vector3 direction_for(const SiderostatAxes& axes) const;

  // Mechanical (PWI4) readings from geometric angles and back.
  SiderostatAxes to_mechanical(const SiderostatAxes& geometric) const;
  SiderostatAxes from_mechanical(const SiderostatAxes& mechanical) const;

  // Unit vectors of the mount at the given angles: the polar axis, axis1 (from M2 to M1), and the
  // two mirror normals (on the reflecting side).
  struct Frame {
    Vector3 polar_axis;
    Vector3 m2_to_m1;
    Vector3 m1_normal;
    Vector3 m2_normal;
    Vector3 beam_to_telescope;  // direction the light travels after M2
  };
  Frame frame(const SiderostatAxes& axes) const;

  // The fixed telescope's focal-plane axes in the local frame: +x and +y of the focal plane as
  // seen looking along the beam towards the focal plane (before any K-mirror).
  struct FocalPlaneAxes {
    Vector3 x;
    Vector3 y;
  };
  FocalPlaneAxes focal_plane_axes() const;

  // Small sky offsets (east, north at `direction`, radians) to focal-plane offsets (x, y,
  // radians): the two reflections and the lens inversion. Fails like axes_for.
  core::Result<Matrix2> sky_to_focal_plane(const Vector3& direction, core::Angle latitude) const;

  // Field orientation on the focal plane (before any K-mirror) for a target at `direction`.
  core::Result<FieldOrientation> field_orientation(const Vector3& direction,
                                                   core::Angle latitude) const;

  // d(pa)/dt of field_orientation in rad/s for a target fixed on the sky (turning with the Earth
  // at the sidereal rate about the celestial pole), by forward-mode automatic differentiation of
  // the same composition (ceres::Jet). Refraction's change is not included.
  core::Result<double> field_rotation_rate(const Vector3& direction, core::Angle latitude) const;

 private:
  SiderostatGeometry geometry_;
};

// Earth's rotation rate relative to the stars, rad/s (IERS: 7.292115e-5).
inline constexpr double kSiderealRateRadPerS = 7.2921150e-5;

}  // namespace lvmagp::optics
