#include "optics/siderostat.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <ceres/jet.h>
#include <Eigen/Geometry>

namespace lvmagp::optics {

namespace {

template <class T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <class T>
using Mat2 = Eigen::Matrix<T, 2, 2>;

constexpr double kNearPole = 1e-12;

// Unit vectors of the mount that do not move: the polar axis p, axis1 at home b0 = p x up, and
// the zenith.
struct FixedAxes {
  Vector3 polar;
  Vector3 axis1_home;
  Vector3 zenith{0.0, 0.0, 1.0};
};

FixedAxes fixed_axes(const SiderostatGeometry& g) {
  FixedAxes a;
  a.polar = direction_from_altaz(g.polar_axis_azimuth, core::Angle::from_deg(0.0));
  a.axis1_home = a.polar.cross(a.zenith);
  return a;
}

template <class T>
Vec3<T> cast(const Vector3& v) {
  return Vec3<T>(T(v.x()), T(v.y()), T(v.z()));
}

// The composition sky (east, north) -> focal plane (x, y) for a beam pointed at s: M1 and M2 are
// plane mirrors R = I - 2 n n^T; a ray travelling along (beam + eps) focuses at f * eps, so a
// sky offset ds lands at -f * M2 M1 ds (the lens inverts). Written once for double and Jet.
template <class T>
Mat2<T> compose(const Vec3<T>& s_raw, const FixedAxes& axes, int telescope_side,
                const Vector3& pole_dir) {
  using std::sqrt;
  const Vec3<T> s = s_raw / s_raw.norm();
  const Vec3<T> p = cast<T>(axes.polar);
  const Vec3<T> b0 = cast<T>(axes.axis1_home);
  const Vec3<T> up = cast<T>(axes.zenith);
  // axis1 direction (M2 -> M1) after axis0 turned: b = b0 cos(a0) - up sin(a0), with
  // cos(a0), sin(a0) = (s.up, s.b0) / cos(a1) and cos(a1) = sqrt(1 - (s.p)^2).
  const T cos_a1 = sqrt(T(1.0) - s.dot(p) * s.dot(p));
  const Vec3<T> b = (b0 * s.dot(up) - up * s.dot(b0)) / cos_a1;
  const Vec3<T> beam = -p * T(telescope_side);
  const Vec3<T> n1 = (s - b).normalized();
  const Vec3<T> n2 = (b + beam).normalized();
  const Eigen::Matrix<T, 3, 3> identity = Eigen::Matrix<T, 3, 3>::Identity();
  const Eigen::Matrix<T, 3, 3> m1 = identity - T(2.0) * n1 * n1.transpose();
  const Eigen::Matrix<T, 3, 3> m2 = identity - T(2.0) * n2 * n2.transpose();
  const Eigen::Matrix<T, 3, 3> mirrors = m2 * m1;

  // Sky basis at s: north towards the pole, east = north x s.
  const Vec3<T> pole = cast<T>(pole_dir);
  const Vec3<T> north = (pole - s * s.dot(pole)).normalized();
  const Vec3<T> east = north.cross(s);

  // Focal-plane axes seen looking along the beam: x = beam x up, y = up.
  const Vec3<T> fx = beam.cross(up);
  const Vec3<T> fy = up;
  const Vec3<T> image_east = -(mirrors * east);
  const Vec3<T> image_north = -(mirrors * north);
  Mat2<T> j;
  j << fx.dot(image_east), fx.dot(image_north), fy.dot(image_east), fy.dot(image_north);
  return j;
}

template <class T>
T pa_of(const Mat2<T>& j) {
  using std::atan2;
  // The image +y axis on the sky: solve J (de, dn) = (0, 1) -> (de, dn) ~ (-j01, j00) / det.
  const T det = j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0);
  const T de = -j(0, 1) / det;
  const T dn = j(0, 0) / det;
  return atan2(de, dn);
}

core::Status check_direction(const Vector3& direction) {
  if (!direction.allFinite() || direction.norm() < 1e-9) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "direction must be a finite, non-zero vector");
  }
  return core::ok();
}

}  // namespace

Vector3 direction_from_altaz(core::Angle azimuth, core::Angle altitude) {
  return {altitude.cos() * azimuth.sin(), altitude.cos() * azimuth.cos(), altitude.sin()};
}

AltAz altaz_from_direction(const Vector3& direction) {
  const Vector3 d = direction.normalized();
  return {core::Angle::from_rad(std::atan2(d.x(), d.y())).wrap_0_360(),
          core::Angle::from_rad(std::asin(std::clamp(d.z(), -1.0, 1.0)))};
}

Vector3 north_celestial_pole(core::Angle latitude) {
  return {0.0, latitude.cos(), latitude.sin()};
}

SkyBasis sky_basis(const Vector3& direction, core::Angle latitude) {
  const Vector3 s = direction.normalized();
  const Vector3 pole = north_celestial_pole(latitude);
  const Vector3 north = (pole - s * s.dot(pole)).normalized();
  return {north.cross(s), north};
}

FieldOrientation orientation_of(const Matrix2& sky_to_plane) {
  return {core::Angle::from_rad(pa_of<double>(sky_to_plane)).wrap_0_360(),
          sky_to_plane.determinant() < 0 ? +1 : -1};
}

core::Status SiderostatGeometry::validate() const {
  if (telescope_side != 1 && telescope_side != -1) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "telescope_side is " + std::to_string(telescope_side) + ", must be +1 or -1");
  }
  if (!(m1_m2_distance_mm > 0.0)) {
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        "m1_m2_distance_mm is " + std::to_string(m1_m2_distance_mm) + ", must be positive");
  }
  if (!(singularity_radius.rad() > 0.0)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "singularity_radius must be positive");
  }
  return core::ok();
}

Siderostat::Siderostat(SiderostatGeometry geometry) : geometry_(geometry) {}

core::Result<SiderostatAxes> Siderostat::axes_for(const Vector3& direction) const {
  if (auto st = check_direction(direction); !st) return tl::unexpected(st.error());
  const FixedAxes a = fixed_axes(geometry_);
  const Vector3 s = direction.normalized();
  const double along_polar = s.dot(a.polar);
  const double cos_a1 = std::sqrt(std::max(0.0, 1.0 - along_polar * along_polar));
  if (cos_a1 < geometry_.singularity_radius.sin()) {
    return core::fail(core::ErrorCode::kOutOfRange,
                      "direction is within " +
                          std::to_string(geometry_.singularity_radius.arcmin()) +
                          " arcmin of the siderostat's singular point (the polar-axis horizon)");
  }
  // s = R_p(a0) R_b0(a1) up = (b0 cos(a1) sin(a0)) - p sin(a1) + up cos(a1) cos(a0).
  return SiderostatAxes{core::Angle::from_rad(std::atan2(s.dot(a.axis1_home), s.dot(a.zenith))),
                        core::Angle::from_rad(std::asin(std::clamp(-along_polar, -1.0, 1.0)))};
}

Vector3 Siderostat::direction_for(const SiderostatAxes& axes) const {
  const FixedAxes a = fixed_axes(geometry_);
  const Eigen::AngleAxisd turn0(axes.axis0.rad(), a.polar);
  const Eigen::AngleAxisd turn1(axes.axis1.rad(), a.axis1_home);
  return turn0 * (turn1 * a.zenith);
}

SiderostatAxes Siderostat::to_mechanical(const SiderostatAxes& geometric) const {
  return {geometric.axis0 + geometry_.axis0_offset, geometric.axis1 + geometry_.axis1_offset};
}

SiderostatAxes Siderostat::from_mechanical(const SiderostatAxes& mechanical) const {
  return {mechanical.axis0 - geometry_.axis0_offset, mechanical.axis1 - geometry_.axis1_offset};
}

Siderostat::Frame Siderostat::frame(const SiderostatAxes& axes) const {
  const FixedAxes a = fixed_axes(geometry_);
  const Eigen::AngleAxisd turn0(axes.axis0.rad(), a.polar);
  Frame f;
  f.polar_axis = a.polar;
  f.m2_to_m1 = turn0 * a.axis1_home;
  const Vector3 s = direction_for(axes);
  f.beam_to_telescope = -a.polar * geometry_.telescope_side;
  f.m1_normal = (s - f.m2_to_m1).normalized();
  f.m2_normal = (f.m2_to_m1 + f.beam_to_telescope).normalized();
  return f;
}

Siderostat::FocalPlaneAxes Siderostat::focal_plane_axes() const {
  const FixedAxes a = fixed_axes(geometry_);
  const Vector3 beam = -a.polar * geometry_.telescope_side;
  return {beam.cross(a.zenith), a.zenith};
}

core::Result<Matrix2> Siderostat::sky_to_focal_plane(const Vector3& direction,
                                                     core::Angle latitude) const {
  if (auto axes = axes_for(direction); !axes) return tl::unexpected(axes.error());
  const Vector3 pole = north_celestial_pole(latitude);
  if (std::abs(direction.normalized().dot(pole)) > 1.0 - kNearPole) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "the field orientation is undefined at the celestial pole itself");
  }
  return compose<double>(direction, fixed_axes(geometry_), geometry_.telescope_side, pole);
}

core::Result<FieldOrientation> Siderostat::field_orientation(const Vector3& direction,
                                                             core::Angle latitude) const {
  auto j = sky_to_focal_plane(direction, latitude);
  if (!j) return tl::unexpected(j.error());
  return orientation_of(*j);
}

core::Result<double> Siderostat::field_rotation_rate(const Vector3& direction,
                                                     core::Angle latitude) const {
  if (auto j = sky_to_focal_plane(direction, latitude); !j) return tl::unexpected(j.error());
  using Jet = ceres::Jet<double, 1>;
  // A star fixed on the sky moves as ds/dt = -Omega (pole x s) in the Earth-fixed frame.
  const Vector3 pole = north_celestial_pole(latitude);
  const Vector3 s = direction.normalized();
  const Vector3 velocity = -kSiderealRateRadPerS * pole.cross(s);
  Vec3<Jet> s_of_t;
  for (int i = 0; i < 3; ++i) {
    s_of_t[i] = Jet(s[i]);
    s_of_t[i].v[0] = velocity[i];
  }
  const Mat2<Jet> j = compose<Jet>(s_of_t, fixed_axes(geometry_), geometry_.telescope_side, pole);
  return pa_of<Jet>(j).v[0];
}

}  // namespace lvmagp::optics
