// DriftEstimator against a hand-made drift: the error target - pointing grows as e0 + v t, and
// each correction c removes itself, so e(t) = e0 + v t - (corrections sent before t).
#include "control/drift.hpp"

#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

namespace lvmagp::control {
namespace {

core::TimePoint at(double s) {
  return core::TimePoint{} + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::duration<double>(1.8e9 + s));
}

TEST(DriftEstimator, RecoversALinearDriftThroughCorrections) {
  const double e0[2] = {3.0, -2.0}, v[2] = {0.12, -0.07};
  DriftEstimator d;
  EXPECT_FALSE(d.velocity());
  EXPECT_EQ(d.predict(at(0))[0], 0.0);
  double sent[2] = {0, 0};
  for (int k = 0; k < 4; ++k) {
    const double t = 5.5 * k;
    d.measured(at(t), e0[0] + v[0] * t - sent[0], e0[1] + v[1] * t - sent[1]);
    // Correct by 80 % of the error: the bookkeeping must take it out of the next pair.
    const double c[2] = {0.8 * (e0[0] + v[0] * t - sent[0]), 0.8 * (e0[1] + v[1] * t - sent[1])};
    d.corrected(c[0], c[1]);
    sent[0] += c[0];
    sent[1] += c[1];
  }
  ASSERT_TRUE(d.velocity());
  EXPECT_NEAR((*d.velocity())[0], v[0], 1e-9);
  EXPECT_NEAR((*d.velocity())[1], v[1], 1e-9);
  // 4 s after the last measurement (t = 16.5): e0 + v t - all corrections.
  const auto p = d.predict(at(20.5));
  EXPECT_NEAR(p[0], e0[0] + v[0] * 20.5 - sent[0], 1e-9);
  EXPECT_NEAR(p[1], e0[1] + v[1] * 20.5 - sent[1], 1e-9);
}

TEST(DriftEstimator, SmoothsVelocitiesAndSkipsShortPairsAndBadInput) {
  DriftEstimator d(DriftOptions{0.3, 0.5});
  d.measured(at(0), 0.0, 0.0);
  d.measured(at(0.2), 5.0, 5.0);  // 0.2 s apart: not a velocity
  EXPECT_FALSE(d.velocity());
  d.measured(at(10.2), 5.0 + 1.0, 5.0);  // v = (0.1, 0)
  ASSERT_TRUE(d.velocity());
  EXPECT_NEAR((*d.velocity())[0], 0.1, 1e-12);
  d.measured(at(20.2), 6.0 + 2.0, 5.0);  // v = (0.2, 0): smoothed 0.1 + 0.3 x 0.1
  EXPECT_NEAR((*d.velocity())[0], 0.13, 1e-12);
  d.measured(at(30.2), NAN, 1.0);  // ignored: the state is kept
  d.corrected(INFINITY, 0.0);
  EXPECT_NEAR((*d.velocity())[0], 0.13, 1e-12);
  EXPECT_NEAR(d.predict(at(20.2))[0], 8.0, 1e-12);
  EXPECT_EQ(d.last_measured_at(), at(20.2));  // the NaN measurement was not taken
  // Forgetting the measurement keeps the velocity; the next one starts a new pair.
  d.forget_measurement();
  EXPECT_FALSE(d.last_measured_at());
  d.measured(at(40.2), 0.0, 0.0);
  EXPECT_NEAR((*d.velocity())[0], 0.13, 1e-12);
  EXPECT_NEAR(d.predict(at(50.2))[0], 1.3, 1e-12);
  // A velocity from elsewhere (the acquisition's) replaces the estimate.
  d.set_velocity({-0.2, 0.05});
  EXPECT_NEAR(d.predict(at(50.2))[0], -2.0, 1e-12);
  EXPECT_NEAR(d.predict(at(50.2))[1], 0.5, 1e-12);
}

}  // namespace
}  // namespace lvmagp::control
