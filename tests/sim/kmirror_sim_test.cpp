#include "sim/kmirror_sim.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "optics/kmirror.hpp"
#include "sim/observatory.hpp"
#include "sim/truth.hpp"
#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using core::Angle;
using optics::Matrix2;
using simtest::night_start;
using simtest::secs;

constexpr double kRateDegPerS = 0.005;  // field rotation of the synthetic optics, 18 deg/h

// A field that turns at a known rate: J(t) = R(omega t) * mirror. Hand-derived: a reflection at
// theta after a rotation by phi is the reflection at theta - phi / 2, so the K-mirror must turn
// at omega / 2 to hold the field.
FieldMapProvider rotating_field(core::TimePoint t0) {
  return [t0](core::TimePoint t, const core::SkyPosition&) -> core::Result<Matrix2> {
    const double phi = kRateDegPerS * seconds_between(t0, t) * std::numbers::pi / 180.0;
    Matrix2 r;
    r << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
    Matrix2 mirror;
    mirror << -1, 0, 0, 1;
    return Matrix2(r * mirror);
  };
}

double field_pa_deg(const KMirrorSim& km, const FieldMapProvider& map, core::TimePoint t) {
  const Matrix2 j = *map(t, core::SkyPosition{});
  return optics::orientation_of(
             optics::kmirror_map(Angle::from_deg(TruthAccess::kmirror_true_deg(km, t))) * j)
      .pa.deg();
}

std::unique_ptr<KMirrorSim> make(core::VirtualClock& clock, const KMirrorSimOptions& o = {}) {
  auto km = KMirrorSim::create(o, clock, 9, rotating_field(clock.now()));
  EXPECT_TRUE(km);
  return std::move(*km);
}

TEST(KMirrorSim, DefaultsAreValidAndUnitsMatchLvmtan) {
  EXPECT_TRUE(KMirrorSimOptions{}.validate());
  EXPECT_DOUBLE_EQ(kmirror_steps_to_deg(0), -135.0);  // home
  EXPECT_DOUBLE_EQ(kmirror_deg_to_steps(90.0), 225.0 * 18000.0);
  EXPECT_NEAR(KMirrorSimOptions{}.max_deg, 4868000.0 / 18000.0 - 135.0, 1e-12);
}

TEST(KMirrorSim, DerotationHoldsTheFieldAndTurnsAtHalfTheRate) {
  core::VirtualClock clock(night_start());
  auto km = make(clock);
  const FieldMapProvider map = rotating_field(clock.now());
  ASSERT_TRUE(km->move_absolute_deg(0.0));
  clock.advance_by(secs(80));
  ASSERT_TRUE(km->slew_start(5.0, -30.0, 30.0));
  clock.advance_by(secs(60));  // the approach move (up to ~90 deg at 2 deg/s) and settling in
  ASSERT_TRUE(km->status().slewing);
  const core::TimePoint t0 = clock.now();
  const double pa0 = field_pa_deg(*km, map, t0), theta0 = km->position_deg();
  // The field leaves at the requested PA, up to the hidden zero-point error (2 x ~0.02 deg) and
  // half the backlash (2 x 75 steps).
  EXPECT_NEAR(pa0, 30.0, 0.2);
  double worst = 0;
  for (int i = 1; i <= 360; ++i) {
    clock.advance_by(secs(10));
    worst = std::max(
        worst, std::abs(std::remainder(field_pa_deg(*km, map, clock.now()) - pa0, 360.0)) * 3600.0);
  }
  EXPECT_LT(worst, 0.5);  // the segments are exact for a linear field rotation
  const double turned = km->position_deg() - theta0;
  EXPECT_NEAR(std::abs(turned), kRateDegPerS * 3600.0 / 2.0, 1e-6);
}

// slewStart approaches from behind by the 300-step margin, so the lost motion is taken up and
// the mirror trails the motor by half the backlash in the direction of motion.
TEST(KMirrorSim, ApproachTakesUpTheBacklash) {
  core::VirtualClock clock(night_start());
  KMirrorSimOptions o;
  o.zero_error_sigma_deg = 0.0;
  auto km = make(clock, o);
  ASSERT_TRUE(km->move_absolute_deg(10.0));
  clock.advance_by(secs(100));
  ASSERT_TRUE(km->slew_start(5.0, -30.0, 0.0));
  clock.advance_by(secs(20));
  const KMirrorStatus s = km->status();
  const int dir = s.moving_in_positive_direction ? +1 : -1;
  const double lag = s.position_deg - TruthAccess::kmirror_true_deg(*km, clock.now());
  EXPECT_NEAR(lag, dir * 0.5 * o.backlash_steps / 18000.0, 1e-9);
}

TEST(KMirrorSim, SlewAdjustOffsetsTheFieldOnce) {
  core::VirtualClock clock(night_start());
  auto km = make(clock);
  const FieldMapProvider map = rotating_field(clock.now());
  ASSERT_TRUE(km->slew_start(5.0, -30.0, 0.0));
  clock.advance_by(secs(120));
  const double before = field_pa_deg(*km, map, clock.now());
  // One sign turns the mirror along its motion (accepted), the other against it (refused).
  core::Status plus = km->slew_adjust(0.1);
  const double offset = plus ? 0.1 : -0.1;
  if (!plus) {
    EXPECT_EQ(plus.error().code, core::ErrorCode::kInvalidArgument);
    ASSERT_TRUE(km->slew_adjust(offset));
  } else {
    clock.advance_by(secs(10));
    auto against = km->slew_adjust(-offset);
    ASSERT_FALSE(against);
    EXPECT_EQ(against.error().code, core::ErrorCode::kInvalidArgument);
    ASSERT_TRUE(km->slew_adjust(offset));  // a second one, once the first is done
  }
  auto twice = km->slew_adjust(offset);
  ASSERT_FALSE(twice);
  EXPECT_EQ(twice.error().code, core::ErrorCode::kBusy);
  clock.advance_by(secs(10));
  EXPECT_FALSE(km->status().adjustment_pending);
  // The sky PA moves by the signed offset (the mirror turns half of it), as if slewStart had been
  // given offset_angle + offset: +0.1 deg (twice when the first was accepted).
  const double total = plus ? 2.0 * offset : offset;
  EXPECT_NEAR(std::remainder(field_pa_deg(*km, map, clock.now()) - before, 360.0), total, 1e-6);
  EXPECT_NEAR(km->status().offset_in_sky_deg, total, 1e-12);
}

TEST(KMirrorSim, MovesTakeTimeHomeAndPark) {
  core::VirtualClock clock(night_start());
  const KMirrorSimOptions o;
  auto km = make(clock, o);
  EXPECT_TRUE(km->status().at_home);
  ASSERT_TRUE(km->park());
  const auto end = km->motion_end();
  ASSERT_TRUE(end);
  EXPECT_NEAR(seconds_between(clock.now(), *end),
              o.move_overhead_s + (o.park_deg - o.home_deg) / o.speed_deg_per_s, 1e-6);
  clock.advance_to(*end);
  EXPECT_DOUBLE_EQ(km->position_deg(), 90.0);
  ASSERT_TRUE(km->move_to_home());
  // Homing from park at lvmtan's VELOCITY.HOME (10 deg/s): 0.2 s + 225 deg / 10 deg/s = 22.7 s,
  // well inside gort's 60 s moveToHome time-out.
  const auto home_end = km->motion_end();
  ASSERT_TRUE(home_end);
  EXPECT_NEAR(seconds_between(clock.now(), *home_end), 22.7, 1e-6);
  clock.advance_to(*home_end);
  EXPECT_TRUE(km->status().at_home);
}

// lvmtan's K-mirror speeds (PI_MICOS_datasheet.conf: VELOCITY.STRAIGHT 499.9936 rev/min, HOME
// 299.9977 rev/min, 200 steps x 180 microsteps per revolution, 18000 steps per degree).
TEST(KMirrorSim, LcoSpeedsAreLvmtans) {
  auto world = world_preset("lco");
  ASSERT_TRUE(world);
  const KMirrorSimOptions& o = world->kmirror;
  const double deg_per_rev = 200.0 * 180.0 / 18000.0;
  EXPECT_NEAR(o.speed_deg_per_s, 499.9936 * deg_per_rev / 60.0, 1e-3);
  EXPECT_NEAR(o.home_speed_deg_per_s, 299.9977 * deg_per_rev / 60.0, 1e-3);
  // The longest move, end to end of the travel, fits gort's 60 s moveAbsolute time-out.
  EXPECT_LT(o.move_overhead_s + (o.max_deg - o.min_deg) / o.speed_deg_per_s, 60.0);
}

TEST(KMirrorSim, BadInputIsRefusedAndNothingChanges) {
  core::VirtualClock clock(night_start());
  auto km = make(clock);
  ASSERT_TRUE(km->move_absolute_deg(20.0));
  clock.advance_by(secs(1));
  auto busy = km->move_absolute_deg(30.0);
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().code, core::ErrorCode::kBusy);
  clock.advance_by(secs(200));
  const KMirrorStatus before = km->status();
  auto far = km->move_absolute_deg(150.0);
  ASSERT_FALSE(far);
  EXPECT_EQ(far.error().code, core::ErrorCode::kOutOfRange);
  auto dec = km->slew_start(5.0, 95.0, 0.0);
  ASSERT_FALSE(dec);
  EXPECT_EQ(dec.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(dec.error().message.find("Dec"), std::string::npos);
  auto ra = km->slew_start(24.5, 0.0, 0.0);
  ASSERT_FALSE(ra);
  auto adjust = km->slew_adjust(0.1);
  ASSERT_FALSE(adjust);
  EXPECT_EQ(adjust.error().code, core::ErrorCode::kUnavailable);
  clock.advance_by(secs(5));
  const KMirrorStatus after = km->status();
  EXPECT_EQ(after.position_steps, before.position_steps);
  EXPECT_FALSE(after.moving);
  EXPECT_FALSE(after.slewing);
}

}  // namespace
}  // namespace lvmagp::sim
