#include "sim/fiber_selector_sim.hpp"

#include <gtest/gtest.h>

#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using simtest::night_start;
using simtest::secs;

FiberSelectorSim make(core::VirtualClock& clock, const FiberSelectorOptions& o = {}) {
  auto f = FiberSelectorSim::create(o, clock);
  EXPECT_TRUE(f);
  return std::move(*f);
}

TEST(FiberSelectorSim, LvmTableHas24Positions) {
  const auto positions = lvm_fiber_positions();
  ASSERT_EQ(positions.size(), 24u);
  EXPECT_EQ(positions.front().name, "P1-1");
  EXPECT_EQ(positions.front().steps, 1650);
  EXPECT_EQ(positions.back().name, "P2-12");
  EXPECT_EQ(positions.back().steps, 17340);
  EXPECT_TRUE(FiberSelectorOptions{}.validate());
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
