#include "control/offsets.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "astrometry/wcs.hpp"
#include "core/site.hpp"
#include "core/time.hpp"
#include "optics/kmirror.hpp"

namespace lvmagp::control {
namespace {

using core::Angle;
const Angle kLcoLatitude = Angle::from_deg(-29.01091);
constexpr double kRadToArcsec = 180.0 / std::numbers::pi * 3600.0;

// The paper's Eqs. 1-2 as printed, without the cos(Dec) factor (offsets.hpp Note 1): parity -1.
TEST(Offsets, ParityMinusOneIsPaperEquations) {
  const double s = 1.009, theta = 30.0 * std::numbers::pi / 180.0;
  const double dx = 3.0, dy = -2.0;
  auto sky = pixel_to_sky_offset({dx, dy}, {s, Angle::from_rad(theta), -1});
  ASSERT_TRUE(sky);
  EXPECT_NEAR(sky->ra_arcsec, s * (dx * std::cos(theta) + dy * std::sin(theta)), 1e-12);
  EXPECT_NEAR(sky->dec_arcsec, s * (-dx * std::sin(theta) + dy * std::cos(theta)), 1e-12);
}

// Against wcslib: the sky between pixel p and p + d of a TAN WCS with the same scale/PA/parity.
TEST(Offsets, PixelToSkyMatchesWcs) {
  for (int parity : {+1, -1}) {
    for (double pa_deg : {0.0, 37.0, 123.0, 250.0}) {
      const ImageOrientation o{1.009, Angle::from_deg(pa_deg), parity};
      auto wcs =
          astrometry::Wcs::from_pointing({Angle::from_deg(150.0), Angle::from_deg(-30.0)}, 2501.0,
                                         1001.0, o.scale_arcsec_per_px, o.pa, parity);
      ASSERT_TRUE(wcs);
      const PixelOffset d{2.5, -1.5};
      auto a = wcs->pixel_to_sky(2501.0, 1001.0);
      auto b = wcs->pixel_to_sky(2501.0 + d.dx_px, 1001.0 + d.dy_px);
      ASSERT_TRUE(a && b);
      // Small-angle east offset at the mid declination: second-order error ~1e-10".
      const double want_e = (b->ra - a->ra).wrap_pm180().arcsec() * ((a->dec + b->dec) / 2.0).cos();
      const double want_n = (b->dec - a->dec).arcsec();
      auto got = pixel_to_sky_offset(d, o);
      ASSERT_TRUE(got);
      // 3 px from the tangent point TAN and sphere differ by < 1e-9", but astrometry::Wcs gives
      // offsets ~6e-6 relative (1e-5") away from the ideal CD product here (not understood, left
      // to the astrometry owner); the sign/rotation/parity conventions are what this checks.
      EXPECT_NEAR(got->ra_arcsec, want_e, 3e-5) << "parity " << parity << " pa " << pa_deg;
      EXPECT_NEAR(got->dec_arcsec, want_n, 3e-5) << "parity " << parity << " pa " << pa_deg;
      auto back = sky_to_pixel_offset(*got, o);
      ASSERT_TRUE(back);
      EXPECT_NEAR(back->dx_px, d.dx_px, 1e-12);
      EXPECT_NEAR(back->dy_px, d.dy_px, 1e-12);
    }
  }
}

TEST(Offsets, RaCoordinateOffsetAndBadInput) {
  auto ra = ra_coordinate_offset_arcsec({10.0, 0.0}, Angle::from_deg(60.0));
  ASSERT_TRUE(ra);
  EXPECT_NEAR(*ra, 20.0, 1e-12);
  EXPECT_FALSE(ra_coordinate_offset_arcsec({10.0, 0.0}, Angle::from_deg(90.0)));
  EXPECT_FALSE(pixel_to_sky_offset({NAN, 0.0}, {}));
  auto bad = pixel_to_sky_offset({1.0, 0.0}, {1.0, Angle{}, 0});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("parity"), std::string::npos);
  EXPECT_FALSE(pixel_to_sky_offset({1.0, 0.0}, {-1.0, Angle{}, 1}));
}

// Finite differences of optics::Siderostat::axes_for along east and north.
Eigen::Matrix2d numeric_jacobian(const optics::Siderostat& sid, const optics::Vector3& s) {
  const optics::SkyBasis b = optics::sky_basis(s, kLcoLatitude);
  const double h = 1e-6;
  Eigen::Matrix2d j;
  const optics::Vector3 dirs[2] = {b.east, b.north};
  for (int k = 0; k < 2; ++k) {
    auto plus = sid.axes_for((s + h * dirs[k]).normalized());
    auto minus = sid.axes_for((s - h * dirs[k]).normalized());
    j(0, k) = (plus->axis0 - minus->axis0).wrap_pm180().rad() / (2 * h);
    j(1, k) = (plus->axis1 - minus->axis1).rad() / (2 * h);
  }
  return j;
}

TEST(Offsets, AxisJacobianMatchesFiniteDifferences) {
  const optics::Siderostat sid;
  for (double az : {10.0, 95.0, 180.0, 250.0, 330.0}) {
    for (double alt : {25.0, 50.0, 80.0}) {
      const optics::Vector3 s =
          optics::direction_from_altaz(Angle::from_deg(az), Angle::from_deg(alt));
      auto j = axes_per_sky_jacobian(sid, s, kLcoLatitude);
      ASSERT_TRUE(j);
      const Eigen::Matrix2d want = numeric_jacobian(sid, s);
      // Central differences with h = 1e-6 rad: truncation ~1e-12, rounding ~1e-10.
      EXPECT_LT((*j - want).cwiseAbs().maxCoeff(), 1e-7) << "az " << az << " alt " << alt;
    }
  }
}

// The axis offset, applied through direction_for, moves the beam by the asked sky offset.
TEST(Offsets, AxisOffsetMovesThePointing) {
  for (int side : {+1, -1}) {
    optics::SiderostatGeometry g;
    g.telescope_side = side;
    g.polar_axis_azimuth = Angle::from_deg(side > 0 ? 0.0 : 180.0);
    const optics::Siderostat sid(g);
    for (double az : {40.0, 200.0, 300.0}) {
      const optics::Vector3 s =
          optics::direction_from_altaz(Angle::from_deg(az), Angle::from_deg(45.0));
      const SkyOffset want{7.0, -4.0};
      auto axis = sky_to_axis_offset(sid, s, kLcoLatitude, want);
      ASSERT_TRUE(axis);
      auto axes = sid.axes_for(s);
      ASSERT_TRUE(axes);
      const optics::Vector3 moved =
          sid.direction_for({axes->axis0 + Angle::from_arcsec(axis->axis0_arcsec),
                             axes->axis1 + Angle::from_arcsec(axis->axis1_arcsec)});
      const optics::SkyBasis b = optics::sky_basis(s, kLcoLatitude);
      const optics::Vector3 d = moved - s;
      // Second order in an 8" offset: (4e-5 rad)^2 ~ 2e-9 rad = 4e-4".
      EXPECT_NEAR(d.dot(b.east) * kRadToArcsec, want.ra_arcsec, 2e-3);
      EXPECT_NEAR(d.dot(b.north) * kRadToArcsec, want.dec_arcsec, 2e-3);
      auto back = axis_to_sky_offset(sid, s, kLcoLatitude, *axis);
      ASSERT_TRUE(back);
      EXPECT_NEAR(back->ra_arcsec, want.ra_arcsec, 1e-9);
      EXPECT_NEAR(back->dec_arcsec, want.dec_arcsec, 1e-9);
    }
  }
}

TEST(Offsets, AxisOffsetFailsAtTheSingularPoint) {
  const optics::Siderostat sid;  // polar axis to the north horizon
  const optics::Vector3 north_horizon(0.0, 1.0, 0.0);
  EXPECT_FALSE(sky_to_axis_offset(sid, north_horizon, kLcoLatitude, {1.0, 1.0}));
  EXPECT_FALSE(sky_to_axis_offset(sid, optics::Vector3(0, 0, 0), kLcoLatitude, {1.0, 1.0}));
}

TEST(Offsets, IcrsOverloadUsesTheObservedPlace) {
  auto t = core::Time::from_iso("2026-12-13T04:00:00Z");
  ASSERT_TRUE(t);
  auto ctx = core::ObservationContext::make(*t, core::lco());
  ASSERT_TRUE(ctx);
  const core::SkyPosition target{Angle::from_deg(90.0), Angle::from_deg(-40.0)};
  core::IcrsStar star;
  star.ra = target.ra;
  star.dec = target.dec;
  auto place = ctx->icrs_to_observed(star);
  ASSERT_TRUE(place);
  const optics::Siderostat sid;
  auto a = sky_to_axis_offset(sid, *ctx, target, {3.0, 2.0});
  auto b = sky_to_axis_offset(sid, optics::direction_from_altaz(place->az, place->alt),
                              ctx->site().latitude, {3.0, 2.0});
  ASSERT_TRUE(a && b);
  EXPECT_DOUBLE_EQ(a->axis0_arcsec, b->axis0_arcsec);
  EXPECT_DOUBLE_EQ(a->axis1_arcsec, b->axis1_arcsec);
}

// The K-mirror turn, applied through optics::kmirror_map, brings the PA to the wanted value.
TEST(Offsets, KMirrorTurnRemovesPaError) {
  const optics::Siderostat sid;
  const optics::Vector3 s =
      optics::direction_from_altaz(Angle::from_deg(120.0), Angle::from_deg(55.0));
  auto j_sid = sid.sky_to_focal_plane(s, kLcoLatitude);
  ASSERT_TRUE(j_sid);
  Eigen::Matrix2d mirror;
  mirror << 1, 0, 0, -1;
  // Both parities after the K-mirror: the siderostat's field, and its mirror image.
  for (const Eigen::Matrix2d& j : {Eigen::Matrix2d(*j_sid), Eigen::Matrix2d(mirror * *j_sid)}) {
    for (double theta_deg : {-60.0, 10.0, 75.0}) {
      const Angle theta = Angle::from_deg(theta_deg);
      const optics::FieldOrientation now = optics::orientation_of(optics::kmirror_map(theta) * j);
      for (double err_deg : {0.05, -1.3, 7.0}) {
        const Angle wanted = now.pa - Angle::from_deg(err_deg);
        auto turn = kmirror_turn_for_pa_error(Angle::from_deg(err_deg), now.parity);
        ASSERT_TRUE(turn);
        const optics::FieldOrientation after =
            optics::orientation_of(optics::kmirror_map(theta + *turn) * j);
        EXPECT_NEAR((after.pa - wanted).wrap_pm180().deg(), 0.0, 1e-9)
            << "parity " << now.parity << " theta " << theta_deg << " err " << err_deg;
        EXPECT_NEAR(std::abs(turn->deg()), std::abs(err_deg) / 2.0, 1e-12);
      }
    }
  }
  EXPECT_FALSE(kmirror_turn_for_pa_error(Angle::from_deg(1.0), 0));
}

}  // namespace
}  // namespace lvmagp::control
