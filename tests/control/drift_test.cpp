// DriftEstimator and DriftFit against a hand-made drift: the error target - pointing grows as
// e0 + v t, and each correction removes what the mount executed of it, so e(t) = e0 + v t -
// (executed corrections sent before t).
#include "control/drift.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <utility>
#include <vector>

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

TEST(DriftEstimator, AnAnchorWithoutACorrectionAfterItReplacesTheSetVelocity) {
  DriftEstimator d(DriftOptions{0.3, 0.5});
  // A velocity fitted across a long offset (wrong), then the acquisition's last exposure.
  d.set_velocity({0.18, 0.0});
  EXPECT_FALSE(d.anchored());
  d.anchor(at(0), {-0.56, 0.05}, {0.0, 0.0});
  EXPECT_TRUE(d.anchored());
  EXPECT_EQ(d.last_measured_at(), at(0));
  EXPECT_NEAR(d.predict(at(10))[0], -0.56 + 1.8, 1e-12);
  // The first guide frame at the same pointing: its pair's velocity (0.001, 0) replaces 0.18.
  d.measured(at(10), -0.55, 0.05);
  EXPECT_FALSE(d.anchored());
  EXPECT_NEAR((*d.velocity())[0], 0.001, 1e-12);
  EXPECT_NEAR((*d.velocity())[1], 0.0, 1e-12);
  // The next pair is smoothed as usual: 0.001 + 0.3 x (0.011 - 0.001).
  d.measured(at(20), -0.44, 0.05);
  EXPECT_NEAR((*d.velocity())[0], 0.004, 1e-12);

  // With an offset sent after the anchor the pair spans its execution: smoothed, not replaced.
  DriftEstimator c(DriftOptions{0.3, 0.5});
  c.set_velocity({0.18, 0.0});
  c.anchor(at(0), {-0.56, 0.05}, {-0.5, 0.0});
  EXPECT_NEAR(c.predict(at(10))[0], -0.06 + 1.8, 1e-12);
  c.measured(at(10), -0.05, 0.05);  // pair velocity 0.001
  EXPECT_NEAR((*c.velocity())[0], 0.18 + 0.3 * (0.001 - 0.18), 1e-12);
  // So is a correction recorded after an anchor that had none.
  DriftEstimator r(DriftOptions{0.3, 0.5});
  r.set_velocity({0.18, 0.0});
  r.anchor(at(0), {-0.56, 0.05}, {0.0, 0.0});
  r.corrected(-0.5, 0.0);
  r.measured(at(10), -0.05, 0.05);
  EXPECT_NEAR((*r.velocity())[0], 0.18 + 0.3 * (0.001 - 0.18), 1e-12);
  // Non-finite anchors are ignored.
  DriftEstimator n;
  n.anchor(at(0), {NAN, 0.0}, {0.0, 0.0});
  EXPECT_FALSE(n.last_measured_at());
}

// The truth of the DriftFit tests: e0 + v t less each executed correction sent before t.
struct Track {
  double e0[2] = {150.0, -210.0}, v[2] = {0.12, -0.07};
  std::vector<std::pair<double, std::array<double, 2>>> executed;  // (sent at, size)
  std::array<double, 2> error(double t) const {
    std::array<double, 2> e{e0[0] + v[0] * t, e0[1] + v[1] * t};
    for (const auto& [when, j] : executed)
      if (when < t)
        for (int i = 0; i < 2; ++i) e[i] -= j[i];
    return e;
  }
  // Sends c at t; the mount executes it 0.2 % long and turned by 0.1 % (a pointing model's
  // local scale and rotation: 0.6" on this 255" offset).
  void send(DriftFit& fit, double t, std::array<double, 2> c) {
    fit.corrected(c[0], c[1]);
    executed.push_back({t, {1.002 * c[0] - 0.001 * c[1], 1.002 * c[1] + 0.001 * c[0]}});
  }
};

void measure(DriftFit& fit, const Track& track, double t) {
  const auto e = track.error(t);
  fit.measured(at(t), e[0], e[1]);
}

// Two exposures at each pointing: the velocity from them is the truth's even though the offset
// between them was executed 0.6" off (a free offset prior: the fit takes its size from the data);
// the pairwise estimator takes that 0.6" over 10 s for 0.06"/s of drift.
TEST(DriftFit, TwoExposuresAtOnePointingGiveTheVelocityFreeOfTheOffsetsError) {
  DriftFitOptions o;
  o.offset_accuracy = 1e3;              // the executed size is the data's
  o.velocity_prior_arcsec_per_s = 1e6;  // no pull towards zero
  DriftFit fit(o);
  DriftEstimator pairwise;
  Track track;
  measure(fit, track, 0.0);
  measure(fit, track, 6.0);
  pairwise.measured(at(6.0), track.error(6.0)[0], track.error(6.0)[1]);
  const auto c = track.error(6.0);
  track.send(fit, 8.0, c);
  pairwise.corrected(c[0], c[1]);
  measure(fit, track, 16.0);
  measure(fit, track, 22.0);
  pairwise.measured(at(16.0), track.error(16.0)[0], track.error(16.0)[1]);
  ASSERT_TRUE(fit.velocity());
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR((*fit.velocity())[i], track.v[i], 1e-6);
    EXPECT_GT(std::abs((*pairwise.velocity())[i] - track.v[i]), 0.01);
  }
  // A second correction (executed off by 0.2 % of ~2": 4 mas): the prediction at the middle of
  // the next exposure is the truth to that.
  const auto c2 = fit.predict(at(30.0));
  track.send(fit, 24.0, c2);
  const auto p = fit.predict(at(30.0));
  const auto truth = track.error(30.0);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(p[i], 0.0, 1e-6);  // the correction took out what was predicted
    EXPECT_NEAR(truth[i], 0.0, 0.01);
  }
}

// One exposure per pointing: the offset's commanded size is all there is to go on, so the
// velocity is the pairwise one, (e_2 - (e_1 - c)) / dt, by hand.
TEST(DriftFit, OneExposurePerPointingTakesTheCommandedSize) {
  DriftFitOptions o;
  o.velocity_prior_arcsec_per_s = 1e6;  // no pull towards zero
  DriftFit fit(o);
  Track track;
  measure(fit, track, 0.0);
  const auto e1 = track.error(0.0);
  track.send(fit, 2.0, e1);
  measure(fit, track, 10.0);
  const auto e2 = track.error(10.0);
  ASSERT_TRUE(fit.velocity());
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR((*fit.velocity())[i], (e2[i] - (e1[i] - e1[i])) / 10.0, 1e-6);
    EXPECT_NEAR(fit.predict(at(14.0))[i], e2[i] + (*fit.velocity())[i] * 4.0, 1e-6);
  }
}

// With measurement noise the offset prior weighs in: three exposures around a correction
// executed 0.6" off, each measured 0.05" off in turn (+, -, +), with the default options. Weighted
// least squares by hand (normal equations of a, v, alpha, J per axis) against the fit.
TEST(DriftFit, WeighsTheOffsetPriorAgainstTheMeasurements) {
  const DriftFitOptions o;  // the defaults
  DriftFit fit(o);
  Track track;
  const double noise[3] = {0.05, -0.05, 0.05};
  const double t[3] = {0.0, 6.0, 16.0};
  fit.measured(at(t[0]), track.error(t[0])[0] + noise[0], track.error(t[0])[1] + noise[0]);
  fit.measured(at(t[1]), track.error(t[1])[0] + noise[1], track.error(t[1])[1] + noise[1]);
  const std::array<double, 2> c{-150.0, 210.0};
  track.send(fit, 8.0, c);
  fit.measured(at(t[2]), track.error(t[2])[0] + noise[2], track.error(t[2])[1] + noise[2]);
  const double sj = o.offset_accuracy * std::hypot(c[0], c[1]) + o.offset_floor_arcsec;
  const double sm = o.measurement_noise_arcsec;
  for (int i = 0; i < 2; ++i) {
    const double m[3] = {track.error(t[0])[i] + noise[0], track.error(t[1])[i] + noise[1],
                         track.error(t[2])[i] + noise[2]};
    // Rows (a, v, alpha, J | value) / sigma, times from the last measurement: three
    // measurements, the J prior, the v and alpha priors.
    const double u[3] = {t[0] - t[2], t[1] - t[2], 0.0};
    const double rows[6][5] = {{1, u[0], 0.5 * u[0] * u[0], 0, m[0]},
                               {1, u[1], 0.5 * u[1] * u[1], 0, m[1]},
                               {1, u[2], 0.0, -1, m[2]},
                               {0, 0, 0, 1, c[i]},
                               {0, 1, 0, 0, 0},
                               {0, 0, 1, 0, 0}};
    const double sig[6] = {
        sm, sm, sm, sj, o.velocity_prior_arcsec_per_s, o.acceleration_prior_arcsec_per_s2};
    double n[4][5] = {};
    for (int r = 0; r < 6; ++r)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 5; ++k) n[j][k] += rows[r][j] * rows[r][k] / (sig[r] * sig[r]);
    // Gauss-Jordan on the 4x4 normal equations.
    for (int p = 0; p < 4; ++p) {
      for (int r = 0; r < 4; ++r) {
        if (r == p) continue;
        const double f = n[r][p] / n[p][p];
        for (int k = 0; k < 5; ++k) n[r][k] -= f * n[p][k];
      }
    }
    const double v = n[1][4] / n[1][1];
    EXPECT_NEAR((*fit.velocity())[i], v, 1e-9);
    // Between the free-offset answer (0.1"/s of noise over 6 s) and the pairwise one.
    EXPECT_LT(std::abs(v - track.v[i]), 0.03);
  }
}

// A drift that accelerates (a periodic error's 8.8e-4"/s^2 on east) seen at two pointings 23 s
// apart, measured to 0.005": the fit's curvature follows it and leads the correction to the next
// exposure within 0.01"; a straight line through the same four exposures trails by ~0.1". (At
// 0.05" per measurement two pairs hardly tell the curvature from noise: the prior halves it.)
TEST(DriftFit, FollowsAnAcceleratingDrift) {
  auto run = [](double acceleration_prior) {
    DriftFitOptions o;
    o.acceleration_prior_arcsec_per_s2 = acceleration_prior;
    o.measurement_noise_arcsec = 0.005;
    DriftFit fit(o);
    const double alpha = 8.8e-4;
    std::vector<std::pair<double, std::array<double, 2>>> executed;
    auto truth = [&](double t) {
      std::array<double, 2> e{40.0 + 0.12 * t + 0.5 * alpha * t * t, -30.0 - 0.07 * t};
      for (const auto& [when, j] : executed)
        if (when < t)
          for (int i = 0; i < 2; ++i) e[i] -= j[i];
      return e;
    };
    auto measure = [&](double t) { fit.measured(at(t), truth(t)[0], truth(t)[1]); };
    auto send = [&](double t, double mid) {
      const auto c = fit.predict(at(mid));
      fit.corrected(c[0], c[1]);
      executed.push_back({t, c});
    };
    measure(0.0);
    measure(5.5);
    send(8.0, 23.0);
    measure(23.0);
    measure(28.5);
    send(31.0, 35.0);
    return truth(35.0)[0];
  };
  EXPECT_LT(std::abs(run(1e-3)), 0.01) << run(1e-3);
  EXPECT_GT(std::abs(run(1e-9)), 0.05) << run(1e-9);
}

TEST(DriftFit, OneMeasurementBadInputAndOptions) {
  DriftFit fit;
  EXPECT_EQ(fit.predict(at(0))[0], 0.0);
  fit.corrected(5.0, 5.0);  // before any measurement: nothing to correct
  fit.measured(at(0), 3.0, -2.0);
  fit.measured(at(1), NAN, 0.0);  // ignored
  EXPECT_EQ(fit.measurements(), 1);
  EXPECT_FALSE(fit.velocity());
  fit.corrected(INFINITY, 0.0);  // ignored
  fit.corrected(2.0, -1.0);
  // One measurement: no velocity, the error less the correction.
  EXPECT_NEAR(fit.predict(at(20))[0], 1.0, 1e-9);
  EXPECT_NEAR(fit.predict(at(20))[1], -1.0, 1e-9);
  DriftFitOptions o;
  EXPECT_TRUE(o.validate());
  o.measurement_noise_arcsec = 0.0;
  auto st = o.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("measurement_noise_arcsec"), std::string::npos);
  o = {};
  o.offset_accuracy = -1.0;
  EXPECT_FALSE(o.validate());
  o = {};
  o.offset_floor_arcsec = 0.0;
  EXPECT_FALSE(o.validate());
  o = {};
  o.velocity_prior_arcsec_per_s = NAN;
  EXPECT_FALSE(o.validate());
  o = {};
  o.acceleration_prior_arcsec_per_s2 = 0.0;
  EXPECT_FALSE(o.validate());
}

}  // namespace
}  // namespace lvmagp::control
