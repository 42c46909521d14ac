#include "control/pid.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace lvmagp::control {
namespace {

TEST(Pid, DefaultsAreLvmguiders) {
  EXPECT_DOUBLE_EQ(PidOptions::translation().kp, 0.99);
  EXPECT_DOUBLE_EQ(PidOptions::rotation().kp, 0.9);
  EXPECT_DOUBLE_EQ(PidOptions{}.ki, 0.0);
  EXPECT_DOUBLE_EQ(PidOptions{}.kd, 0.0);
  EXPECT_TRUE(GuidePidOptions{}.validate());
  Pid pid;
  auto out = pid.update(2.0, 3.0);
  ASSERT_TRUE(out);
  EXPECT_DOUBLE_EQ(*out, 1.98);  // lvmguider: "the correction is 0.99 x the measured offset"
}

TEST(Pid, IntegralAndDerivativeByHand) {
  PidOptions o;
  o.kp = 0.5;
  o.ki = 0.1;
  o.kd = 0.2;
  o.integral_limit = std::numeric_limits<double>::infinity();
  Pid pid(o);
  EXPECT_DOUBLE_EQ(*pid.update(1.0, 3.0), 0.5);  // first step: P only
  // Trapezoid (1 + 3) / 2 * 2 s = 4; derivative (3 - 1) / 2 = 1.
  EXPECT_DOUBLE_EQ(*pid.update(3.0, 2.0), 0.5 * 3 + 0.1 * 4 + 0.2 * 1);
  EXPECT_DOUBLE_EQ(pid.integral(), 4.0);
  // dt 0: no new integral, no derivative.
  EXPECT_DOUBLE_EQ(*pid.update(-1.0, 0.0), -0.5 + 0.1 * 4);
  pid.reset();
  EXPECT_DOUBLE_EQ(pid.integral(), 0.0);
  EXPECT_FALSE(pid.has_previous());
  EXPECT_DOUBLE_EQ(*pid.update(2.0, 3.0), 1.0);
}

TEST(Pid, WindupAndOutputLimits) {
  PidOptions o;
  o.kp = 0.0;
  o.ki = 1.0;
  o.integral_limit = 5.0;
  o.output_limit = 4.0;
  Pid pid(o);
  ASSERT_TRUE(pid.update(10.0, 1.0));
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(pid.update(10.0, 1.0));
  EXPECT_DOUBLE_EQ(pid.integral(), 5.0);
  EXPECT_DOUBLE_EQ(*pid.update(10.0, 1.0), 4.0);
  // The trapezoid from +10 to -10 adds 0: the integral stays at the clamp (5, output 4) ...
  EXPECT_DOUBLE_EQ(*pid.update(-10.0, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(pid.integral(), 5.0);
  // ... and unwinds from the clamp, not from a hidden excess: 5 - 10 = -5.
  EXPECT_DOUBLE_EQ(*pid.update(-10.0, 1.0), -4.0);
  EXPECT_DOUBLE_EQ(pid.integral(), -5.0);
}

TEST(Pid, BadInput) {
  Pid pid;
  EXPECT_FALSE(pid.update(NAN, 1.0));
  EXPECT_FALSE(pid.update(1.0, -1.0));
  EXPECT_FALSE(pid.has_previous());  // state unchanged
  PidOptions o;
  o.kp = -1;
  auto st = o.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("kp"), std::string::npos);
  GuidePidOptions g;
  g.rotation.integral_limit = 0;
  st = g.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("rotation.integral_limit"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::control
