#include "optics/siderostat.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "optics/kmirror.hpp"

namespace lvmagp::optics {
namespace {

using core::Angle;

const Angle kLcoLatitude = Angle::from_deg(-29.01091);

// ---- An independent ray trace --------------------------------------------------------------
// Mirrors are finite planes placed as the mount holds them: M2 at the origin on the polar axis,
// M1 240 mm out along axis1; their normals are the home normals (45 deg mirrors) turned by the
// mechanical rotations, not the bisector formulas of the implementation. Rays are intersected
// with the planes and reflected; an ideal lens 1000 mm down the beam images a ray of direction
// d at f * (transverse part of d) / (axial part of d).
struct Plane {
  Eigen::Vector3d point, normal;
};

Eigen::Vector3d reflect(const Eigen::Vector3d& d, const Eigen::Vector3d& n) {
  return d - 2.0 * d.dot(n) * n;
}

Eigen::Vector3d intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& d,
                          const Plane& pl) {
  const double t = (pl.point - origin).dot(pl.normal) / d.dot(pl.normal);
  return origin + t * d;
}

struct TraceResult {
  Eigen::Vector2d image_mm;  // on the focal plane, axes x = beam x up, y = up
  Eigen::Vector3d final_direction;
};

TraceResult trace(double axis0_rad, double axis1_rad, const Eigen::Vector3d& star) {
  const Eigen::Vector3d north(0, 1, 0), east(1, 0, 0), up(0, 0, 1);
  const Eigen::AngleAxisd turn0(axis0_rad, north), turn1(axis1_rad, east);
  const Eigen::Vector3d axis1 = turn0 * east;
  const Eigen::Vector3d beam_home = -north;  // telescope_side +1 looks north along the axis
  Plane m2{Eigen::Vector3d::Zero(), (turn0 * (east + beam_home)).normalized()};
  Plane m1{240.0 * axis1, (turn0 * (turn1 * (up - east))).normalized()};
  // A ray aimed at the centre of M1, coming from the star.
  Eigen::Vector3d d = -star.normalized();
  Eigen::Vector3d at1 = m1.point;
  d = reflect(d, m1.normal);
  const Eigen::Vector3d at2 = intersect(at1, d, m2);
  d = reflect(d, m2.normal);
  (void)at2;
  const Eigen::Vector3d fx = beam_home.cross(up), fy = up;
  const double f = 1000.0;
  const double axial = d.dot(beam_home);
  return {Eigen::Vector2d(f * d.dot(fx) / axial, f * d.dot(fy) / axial), d};
}

Eigen::Vector3d offset_direction(const Eigen::Vector3d& s, const Eigen::Vector3d& towards,
                                 double rad) {
  return (s + rad * towards).normalized();
}

// ---- Geometry of axes ------------------------------------------------------------------------

TEST(Siderostat, HomePointsAtZenith) {
  Siderostat sid;
  const Vector3 s = sid.direction_for({Angle::from_deg(0), Angle::from_deg(0)});
  EXPECT_NEAR(s.z(), 1.0, 1e-15);
}

// lvmguider's delta_radec2mot_axis relations (reference §3.3 item 6), hand-derived for a polar
// axis pointing north: axis1 = acos(cos el cos az) - 90 deg, |axis0| = 90 - asin(sin el / cos
// axis1).
TEST(Siderostat, AxesMatchLvmguiderRelations) {
  Siderostat sid;
  for (double az : {10.0, 80.0, 135.0, 200.0, 290.0}) {
    for (double alt : {25.0, 50.0, 75.0}) {
      const auto axes =
          sid.axes_for(direction_from_altaz(Angle::from_deg(az), Angle::from_deg(alt)));
      ASSERT_TRUE(axes) << axes.error().brief();
      const double a = az * std::numbers::pi / 180, e = alt * std::numbers::pi / 180;
      const double sel = std::acos(std::cos(e) * std::cos(a)) - std::numbers::pi / 2;
      const double saz = std::numbers::pi / 2 - std::asin(std::sin(e) / std::cos(sel));
      EXPECT_NEAR(axes->axis1.rad(), sel, 1e-12) << "az " << az << " alt " << alt;
      EXPECT_NEAR(std::abs(axes->axis0.rad()), saz, 1e-12) << "az " << az << " alt " << alt;
      // East of the meridian plane of the polar axis is positive axis0.
      EXPECT_EQ(axes->axis0.rad() > 0, std::sin(a) > 0);
    }
  }
}

TEST(Siderostat, AxesRoundTrip) {
  Siderostat sid;
  for (double az = 0; az < 360; az += 23) {
    for (double alt = -10; alt <= 90; alt += 11) {
      const Vector3 s = direction_from_altaz(Angle::from_deg(az), Angle::from_deg(alt));
      const auto axes = sid.axes_for(s);
      ASSERT_TRUE(axes);
      EXPECT_LT((sid.direction_for(*axes) - s).norm(), 1e-14);
    }
  }
}

TEST(Siderostat, SingularPointIsAnError) {
  Siderostat sid;
  const auto axes = sid.axes_for(direction_from_altaz(Angle::from_deg(0), Angle::from_arcsec(20)));
  ASSERT_FALSE(axes);
  EXPECT_EQ(axes.error().code, core::ErrorCode::kOutOfRange);
  EXPECT_FALSE(sid.axes_for(Vector3(0, 0, 0)));
  EXPECT_FALSE(sid.axes_for(Vector3(NAN, 0, 1)));
}

TEST(Siderostat, GeometryValidation) {
  SiderostatGeometry g;
  EXPECT_TRUE(g.validate());
  g.telescope_side = 0;
  EXPECT_FALSE(g.validate());
  g = {};
  g.m1_m2_distance_mm = -1;
  EXPECT_FALSE(g.validate());
}

// ---- Field orientation against the ray trace --------------------------------------------------

TEST(Siderostat, TargetBeamLeavesAlongThePolarAxis) {
  Siderostat sid;
  for (double az : {30.0, 120.0, 250.0}) {
    const Vector3 s = direction_from_altaz(Angle::from_deg(az), Angle::from_deg(55));
    const auto axes = sid.axes_for(s);
    ASSERT_TRUE(axes);
    const TraceResult r = trace(axes->axis0.rad(), axes->axis1.rad(), s);
    EXPECT_LT((r.final_direction - Vector3(0, -1, 0)).norm(), 1e-12);
    const auto frame = sid.frame(*axes);
    EXPECT_LT((frame.beam_to_telescope - Vector3(0, -1, 0)).norm(), 1e-15);
  }
}

TEST(Siderostat, SkyToFocalPlaneMatchesRayTrace) {
  Siderostat sid;
  const double delta = 1e-6;  // rad: small enough that the map is linear to ~1e-6
  for (double az : {15.0, 100.0, 170.0, 230.0, 310.0}) {
    for (double alt : {30.0, 60.0, 85.0}) {
      const Vector3 s = direction_from_altaz(Angle::from_deg(az), Angle::from_deg(alt));
      const auto axes = sid.axes_for(s);
      ASSERT_TRUE(axes);
      const SkyBasis basis = sky_basis(s, kLcoLatitude);
      const auto centre = trace(axes->axis0.rad(), axes->axis1.rad(), s).image_mm;
      const auto to_e =
          trace(axes->axis0.rad(), axes->axis1.rad(), offset_direction(s, basis.east, delta))
              .image_mm;
      const auto to_n =
          trace(axes->axis0.rad(), axes->axis1.rad(), offset_direction(s, basis.north, delta))
              .image_mm;
      Matrix2 traced;
      traced.col(0) = (to_e - centre) / (1000.0 * delta);
      traced.col(1) = (to_n - centre) / (1000.0 * delta);
      const auto j = sid.sky_to_focal_plane(s, kLcoLatitude);
      ASSERT_TRUE(j) << j.error().brief();
      EXPECT_LT((*j - traced).norm(), 1e-5) << "az " << az << " alt " << alt << "\nwant\n"
                                            << traced << "\ngot\n"
                                            << *j;
      // Two reflections keep handedness and the lens is a 180 deg rotation: |det| = 1 and the
      // image is the mirror of the sky seen from behind (det > 0 here, parity -1).
      EXPECT_NEAR(j->determinant(), 1.0, 1e-9);
    }
  }
}

// Hand-derived: at home (target at the zenith) the light turns -z -> -E at M1 and -E -> -N at
// M2; a star north of the zenith (towards +N) is imaged by the inverting lens at -(M2 M1 N).
// M1 maps N -> N (N is in M1's plane), M2 maps N -> E, so north is imaged along -E; with
// focal-plane x = beam x up = (-N) x z = -E, north lands on +x.
TEST(Siderostat, ZenithOrientationByHand) {
  Siderostat sid;
  // At latitude 0 the celestial pole is on the north horizon, so sky north at the zenith is +N.
  const auto j = sid.sky_to_focal_plane(Vector3(0, 0, 1), Angle::from_deg(0));
  ASSERT_TRUE(j);
  EXPECT_NEAR((*j)(0, 1), 1.0, 1e-12);  // north -> +x
  EXPECT_NEAR((*j)(1, 1), 0.0, 1e-12);
  // East at the zenith (+E): M1 maps E -> z, M2 maps z -> z; imaged at -z: east -> -y.
  EXPECT_NEAR((*j)(1, 0), -1.0, 1e-12);
  EXPECT_NEAR((*j)(0, 0), 0.0, 1e-12);
  const FieldOrientation o = orientation_of(*j);
  // +y on the sky is west (-east): PA 270; det = 0*0 - 1*(-1) = 1 > 0: parity -1.
  EXPECT_NEAR(o.pa.deg(), 270.0, 1e-9);
  EXPECT_EQ(o.parity, -1);
}

// ---- Field rotation rate against finite differences -------------------------------------------

// Horizontal direction of a star at hour angle h and declination dec for latitude lat (textbook
// spherical astronomy, no refraction).
Vector3 star_direction(double h, double dec, double lat) {
  const double sin_alt =
      std::sin(dec) * std::sin(lat) + std::cos(dec) * std::cos(lat) * std::cos(h);
  const double alt = std::asin(sin_alt);
  const double az =
      std::atan2(-std::cos(dec) * std::sin(h),
                 std::sin(dec) * std::cos(lat) - std::cos(dec) * std::sin(lat) * std::cos(h));
  return direction_from_altaz(Angle::from_rad(az), Angle::from_rad(alt));
}

TEST(Siderostat, FieldRotationRateMatchesFiniteDifferences) {
  Siderostat sid;
  const double lat = kLcoLatitude.rad();
  const double dt = 5.0;  // s
  for (double h_deg : {-50.0, -20.0, 5.0, 30.0, 60.0}) {
    for (double dec_deg : {-70.0, -30.0, 0.0, 20.0}) {
      const double h = h_deg * std::numbers::pi / 180, dec = dec_deg * std::numbers::pi / 180;
      const Vector3 s = star_direction(h, dec, lat);
      if (altaz_from_direction(s).altitude.deg() < 20) continue;
      const double dh = kSiderealRateRadPerS * dt;
      const auto before = sid.field_orientation(star_direction(h - dh, dec, lat), kLcoLatitude);
      const auto after = sid.field_orientation(star_direction(h + dh, dec, lat), kLcoLatitude);
      const auto rate = sid.field_rotation_rate(s, kLcoLatitude);
      ASSERT_TRUE(before && after && rate);
      const double fd = (after->pa - before->pa).wrap_pm180().rad() / (2 * dt);
      EXPECT_NEAR(*rate, fd, 1e-4 * std::abs(fd) + 1e-10)
          << "h " << h_deg << " dec " << dec_deg << " want " << fd << " got " << *rate;
    }
  }
}

// ---- K-mirror ---------------------------------------------------------------------------------

TEST(KMirror, FlipsParityAndTurnsTwiceAsFast) {
  Siderostat sid;
  const Vector3 s = direction_from_altaz(Angle::from_deg(140), Angle::from_deg(50));
  const auto j = sid.sky_to_focal_plane(s, kLcoLatitude);
  ASSERT_TRUE(j);
  const FieldOrientation before = orientation_of(*j);
  const FieldOrientation at0 = orientation_of(kmirror_map(Angle::from_deg(0)) * *j);
  const FieldOrientation at10 = orientation_of(kmirror_map(Angle::from_deg(10)) * *j);
  EXPECT_EQ(at0.parity, -before.parity);
  EXPECT_NEAR(std::abs((at10.pa - at0.pa).wrap_pm180().deg()), 20.0, 1e-9);
  // 180 deg of mechanical angle is the identity.
  EXPECT_LT((kmirror_map(Angle::from_deg(190)) - kmirror_map(Angle::from_deg(10))).norm(), 1e-12);
}

TEST(KMirror, AngleForPositionAngle) {
  Siderostat sid;
  KMirrorGeometry g{Angle::from_deg(12.5)};
  for (double az : {40.0, 200.0}) {
    const auto j = sid.sky_to_focal_plane(
        direction_from_altaz(Angle::from_deg(az), Angle::from_deg(45)), kLcoLatitude);
    ASSERT_TRUE(j);
    for (double pa : {0.0, 90.0, 180.0, 271.0}) {
      const Angle mech = kmirror_angle_for(*j, Angle::from_deg(pa), g);
      EXPECT_GE(mech.deg(), -90.0);
      EXPECT_LT(mech.deg(), 90.0);
      const FieldOrientation o = orientation_of(kmirror_map(mech, g) * *j);
      EXPECT_NEAR((o.pa - Angle::from_deg(pa)).wrap_pm180().deg(), 0.0, 1e-9) << "pa " << pa;
    }
  }
}

// Derotation: with the K-mirror following kmirror_angle_for, the field PA stays fixed over an
// hour while the underived field turns by the integral of the rate.
TEST(KMirror, DerotationHoldsThePositionAngle) {
  Siderostat sid;
  const double lat = kLcoLatitude.rad();
  const double dec = -40 * std::numbers::pi / 180;
  double turned = 0;
  Angle first_pa;
  for (int minute = 0; minute <= 60; ++minute) {
    const double h = (-30.0 + minute * 0.25) * std::numbers::pi / 180;
    const auto j = sid.sky_to_focal_plane(star_direction(h, dec, lat), kLcoLatitude);
    ASSERT_TRUE(j);
    const Angle mech = kmirror_angle_for(*j, Angle::from_deg(180));
    const FieldOrientation o = orientation_of(kmirror_map(mech) * *j);
    EXPECT_NEAR((o.pa - Angle::from_deg(180)).wrap_pm180().arcsec(), 0.0, 1e-6);
    if (minute == 0) first_pa = orientation_of(*j).pa;
    if (minute == 60) turned = (orientation_of(*j).pa - first_pa).wrap_pm180().deg();
  }
  EXPECT_GT(std::abs(turned), 1.0);  // without the K-mirror the field turns by degrees per hour
}

}  // namespace
}  // namespace lvmagp::optics
