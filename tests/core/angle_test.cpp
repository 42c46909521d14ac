#include "core/angle.hpp"

#include <gtest/gtest.h>

namespace lvmagp::core {
namespace {

TEST(Angle, UnitsRoundTrip) {
  EXPECT_DOUBLE_EQ(Angle::from_deg(180.0).rad(), std::numbers::pi);
  EXPECT_DOUBLE_EQ(Angle::from_hours(6.0).deg(), 90.0);
  EXPECT_NEAR(Angle::from_arcsec(3600.0).deg(), 1.0, 1e-15);
  EXPECT_NEAR(Angle::from_mas(1.0).arcsec(), 1e-3, 1e-18);
}

TEST(Angle, Wrapping) {
  EXPECT_NEAR(Angle::from_deg(-10.0).wrap_0_360().deg(), 350.0, 1e-12);
  EXPECT_NEAR(Angle::from_deg(725.0).wrap_0_360().deg(), 5.0, 1e-12);
  EXPECT_NEAR(Angle::from_deg(190.0).wrap_pm180().deg(), -170.0, 1e-12);
  EXPECT_NEAR(Angle::from_deg(-180.0).wrap_pm180().deg(), -180.0, 1e-12);
}

// Hand-derived: from the north celestial pole every direction is due south, so the separation
// is 90 - Dec and the PA of the pole seen from a star is 0.
TEST(Angle, SeparationAndPositionAngle) {
  const auto ra = Angle::from_deg(123.0), dec = Angle::from_deg(30.0);
  EXPECT_NEAR(separation(ra, dec, Angle::from_deg(0), Angle::from_deg(90)).deg(), 60.0, 1e-12);
  EXPECT_NEAR(position_angle(ra, dec, Angle::from_deg(0), Angle::from_deg(90)).wrap_pm180().deg(),
              0.0, 1e-9);
  // A point a little east along the equator is at PA 90.
  EXPECT_NEAR(position_angle(Angle::from_deg(10), Angle::from_deg(0), Angle::from_deg(10.1),
                             Angle::from_deg(0))
                  .deg(),
              90.0, 1e-9);
}

}  // namespace
}  // namespace lvmagp::core
