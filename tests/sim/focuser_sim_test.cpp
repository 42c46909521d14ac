#include "sim/focuser_sim.hpp"

#include <gtest/gtest.h>

#include "sim/truth.hpp"
#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using simtest::night_start;
using simtest::secs;

FocuserSim make(core::VirtualClock& clock, const FocuserSimOptions& o = {}) {
  auto f = FocuserSim::create(core::FocuserConfig{}, o, clock, 3);
  EXPECT_TRUE(f);
  return std::move(*f);
}

TEST(FocuserSim, DefaultsAndLvmtanUnits) {
  EXPECT_TRUE(FocuserSimOptions{}.validate());
  // lvmtan TRANS.DT = [0.002, -20000]: the stage's -21000..21000 steps are -2..82 DT.
  EXPECT_DOUBLE_EQ(focuser_steps_to_dt(-21000), -2.0);
  EXPECT_DOUBLE_EQ(focuser_steps_to_dt(21000), 82.0);
  EXPECT_DOUBLE_EQ(focuser_dt_to_steps(40.0), 0.0);
  core::VirtualClock clock(night_start());
  const FocuserSim f = make(clock);
  EXPECT_DOUBLE_EQ(f.status().position_dt, 40.0);  // starts at home
  EXPECT_TRUE(f.status().at_home);
}

TEST(FocuserSim, MovesAtItsSpeedOnTheClock) {
  core::VirtualClock clock(night_start());
  const FocuserSimOptions o;
  FocuserSim f = make(clock, o);
  ASSERT_TRUE(f.move_absolute(42.0));
  const auto end = f.motion_end();
  ASSERT_TRUE(end);
  EXPECT_NEAR(seconds_between(clock.now(), *end), o.move_overhead_s + 2.0 / o.speed_dt_per_s, 1e-6);
  clock.advance_by(secs(o.move_overhead_s + 1.0 / o.speed_dt_per_s));
  EXPECT_NEAR(f.position_dt(), 41.0, 1e-6);
  EXPECT_TRUE(f.status().moving);
  clock.advance_to(*end);
  EXPECT_DOUBLE_EQ(f.position_dt(), 42.0);
  EXPECT_FALSE(f.status().moving);
  EXPECT_FALSE(f.status().at_home);
  ASSERT_TRUE(f.move_relative(-0.5));
  clock.advance_by(secs(5));
  EXPECT_DOUBLE_EQ(f.position_dt(), 41.5);
  EXPECT_EQ(f.status().position_steps, 750);
}

TEST(FocuserSim, BadInputIsRefusedAndNothingChanges) {
  core::VirtualClock clock(night_start());
  FocuserSim f = make(clock);
  for (double bad : {82.5, -2.01}) {
    auto s = f.move_absolute(bad);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, core::ErrorCode::kOutOfRange);
    EXPECT_NE(s.error().message.find("beyond the travel"), std::string::npos);
  }
  auto rel = f.move_relative(50.0);  // 40 + 50 > 82
  ASSERT_FALSE(rel);
  auto nan = f.move_absolute(std::nan(""));
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_DOUBLE_EQ(f.position_dt(), 40.0);
  EXPECT_FALSE(f.status().moving);
  ASSERT_TRUE(f.move_absolute(45.0));
  auto busy = f.move_absolute(41.0);
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().code, core::ErrorCode::kBusy);
  clock.advance_by(secs(10));
  EXPECT_DOUBLE_EQ(f.position_dt(), 45.0);  // the refused move changed nothing
}

TEST(FocuserSim, TrueBestFocusFollowsTheBenchTemperatureAndBacklashLags) {
  core::VirtualClock clock(night_start());
  FocuserSimOptions o;
  o.best_focus_scatter_dt = 0.0;
  FocuserSim f = make(clock, o);
  EXPECT_DOUBLE_EQ(TruthAccess::focuser_true_best_focus_dt(f, o.reference_temperature_degc),
                   o.best_focus_dt);
  EXPECT_NEAR(TruthAccess::focuser_true_best_focus_dt(f, o.reference_temperature_degc - 4.0) -
                  o.best_focus_dt,
              -4.0 * o.focus_dt_per_degc, 1e-12);
  ASSERT_TRUE(f.move_absolute(41.0));
  clock.advance_by(secs(5));
  const double up = TruthAccess::focuser_true_position_dt(f, clock.now());
  ASSERT_TRUE(f.move_absolute(42.0));
  clock.advance_by(secs(5));
  ASSERT_TRUE(f.move_absolute(41.0));
  clock.advance_by(secs(5));
  const double down = TruthAccess::focuser_true_position_dt(f, clock.now());
  // Same reported 41.0 from either side: the stage sits one backlash apart.
  EXPECT_NEAR(down - up, o.backlash_dt, 1e-12);
}

TEST(FocuserSim, StopHaltsMidway) {
  core::VirtualClock clock(night_start());
  FocuserSim f = make(clock);
  ASSERT_TRUE(f.move_absolute(50.0));
  clock.advance_by(secs(3.2));
  ASSERT_TRUE(f.stop());
  EXPECT_NEAR(f.position_dt(), 43.0, 1e-6);
  EXPECT_FALSE(f.status().moving);
}

}  // namespace
}  // namespace lvmagp::sim
