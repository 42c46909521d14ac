#include "sim/fiber_selector_sim.hpp"

#include <gtest/gtest.h>

#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using simtest::night_start;
using simtest::secs;

FiberSelectorSim make(core::VirtualClock& clock, const FiberSelectorOptions& o = {},
                      const core::FiberSelectorConfig& wheel = {}) {
  auto f = FiberSelectorSim::create(wheel, o, clock);
  EXPECT_TRUE(f) << (f ? "" : f.error().message);
  return std::move(*f);
}

TEST(FiberSelectorSim, TheWheelIsTheConfiguredOne) {
  core::VirtualClock clock(night_start());
  EXPECT_TRUE(FiberSelectorOptions{}.validate());
  FiberSelectorSim lvm = make(clock);
  EXPECT_EQ(lvm.positions(), core::lvm_fiber_positions());
  EXPECT_EQ(lvm.status().position_steps, 1650);  // P1-1

  // A wheel of 1000 steps with two holes: names, wrap and the short way come from it.
  const core::FiberSelectorConfig wheel{1000, {{"dark", 900}, {"sky", 100}}};
  FiberSelectorOptions o;
  o.initial_position = "dark";
  FiberSelectorSim f = make(clock, o, wheel);
  EXPECT_EQ(f.status().named_position, "dark");
  ASSERT_TRUE(f.move_to_named_position("sky"));  // 200 steps forward through 0
  const auto end = f.motion_end();
  ASSERT_TRUE(end);
  EXPECT_NEAR(seconds_between(clock.now(), *end), o.move_overhead_s + 200.0 / o.speed_steps_per_s,
              1e-6);
  clock.advance_to(*end);
  EXPECT_EQ(f.status().position_steps, 100);
  EXPECT_EQ(f.status().named_position, "sky");
  auto p1 = f.move_to_named_position("P1-1");
  ASSERT_FALSE(p1);
  EXPECT_NE(p1.error().message.find("known: dark, sky"), std::string::npos);

  o.initial_position = "P1-1";  // not on this wheel
  auto bad = FiberSelectorSim::create(wheel, o, clock);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("dark, sky"), std::string::npos);
  EXPECT_FALSE(FiberSelectorSim::create(core::FiberSelectorConfig{1000, {}}, {}, clock));
}

TEST(FiberSelectorSim, MovesToANamedPositionTheShortWay) {
  core::VirtualClock clock(night_start());
  FiberSelectorOptions o;
  o.initial_position = "P1-2";  // 215 steps
  FiberSelectorSim f = make(clock, o);
  EXPECT_EQ(f.status().named_position, "P1-2");
  ASSERT_TRUE(f.move_to_named_position("P2-12"));  // 17340: 814 steps back through 0
  const auto end = f.motion_end();
  ASSERT_TRUE(end);
  EXPECT_NEAR(seconds_between(clock.now(), *end), o.move_overhead_s + 814.0 / o.speed_steps_per_s,
              1e-6);
  EXPECT_TRUE(f.status().moving);
  EXPECT_EQ(f.status().named_position, "");
  clock.advance_to(*end);
  EXPECT_EQ(f.status().position_steps, 17340);
  EXPECT_EQ(f.status().named_position, "P2-12");
  EXPECT_NEAR(f.status().position_deg, 17340 / 49.8296, 1e-9);
}

TEST(FiberSelectorSim, BadInputIsRefusedAndNothingChanges) {
  core::VirtualClock clock(night_start());
  FiberSelectorSim f = make(clock);
  auto unknown = f.move_to_named_position("P3-1");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, core::ErrorCode::kNotFound);
  EXPECT_NE(unknown.error().message.find("P3-1"), std::string::npos);
  EXPECT_NE(unknown.error().message.find("P2-12"), std::string::npos);  // lists the names
  EXPECT_FALSE(f.status().moving);
  EXPECT_EQ(f.status().named_position, "P1-1");
  ASSERT_TRUE(f.move_to_named_position("P1-7"));
  auto busy = f.move_to_named_position("P1-8");
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().code, core::ErrorCode::kBusy);
  clock.advance_by(secs(20));
  EXPECT_EQ(f.status().named_position, "P1-7");
  auto nan = f.move_absolute_steps(std::nan(""));
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, core::ErrorCode::kInvalidArgument);
}

TEST(FiberSelectorSim, RelativeMoveWrapsTheWheel) {
  core::VirtualClock clock(night_start());
  FiberSelectorOptions o;
  o.initial_position = "P2-12";  // 17340
  FiberSelectorSim f = make(clock, o);
  ASSERT_TRUE(f.move_relative_steps(1000));  // gort blocks the mask with moveRelative
  clock.advance_by(secs(10));
  EXPECT_EQ(f.status().position_steps, (17340 + 1000) % 17939);
}

}  // namespace
}  // namespace lvmagp::sim
