#include "control/focus_curve.hpp"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace lvmagp::control {
namespace {

// A sweep of n points of `step` DT around `centre`, FWHM from `truth`, error `sigma`.
template <class F>
std::vector<FocusPoint> sweep(F truth, double centre, double step, int n, double sigma,
                              std::mt19937* rng = nullptr) {
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<FocusPoint> pts;
  for (int i = 0; i < n; ++i) {
    const double x = centre + (i - n / 2) * step;
    const double y = truth(x) + (rng ? noise(*rng) : 0.0);
    pts.push_back({x, y, sigma, 3});
  }
  return pts;
}

auto parabola(double c, double x0, double k) {
  return [=](double x) { return c + k * (x - x0) * (x - x0); };
}
auto hyperbola(double a, double x0, double b) {
  return [=](double x) { return a * std::sqrt(1.0 + (x - x0) * (x - x0) / (b * b)); };
}

TEST(FocusCurve, QuadraticNoiselessRecoversMinimum) {
  // Positions near 4000 DT test the centring (focus_curve.hpp Note 1).
  const auto pts = sweep(parabola(1.6, 4012.37, 0.9), 4012.0, 0.2, 7, 0.05);
  auto fit = fit_focus_curve(pts);
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->verdict, FocusVerdict::kOk) << fit->brief();
  EXPECT_NEAR(fit->best_position_dt, 4012.37, 1e-8);
  EXPECT_NEAR(fit->fwhm_at_best_arcsec, 1.6, 1e-9);
  EXPECT_NEAR(fit->r_squared, 1.0, 1e-12);
  EXPECT_LT(fit->best_position_error_dt, 1e-6);  // chi^2 ~ 0 scales the covariance down
  EXPECT_EQ(fit->n_used, 7);
  EXPECT_NEAR(fit->evaluate(4012.77), 1.6 + 0.9 * 0.16, 1e-9);
}

TEST(FocusCurve, HyperbolaNoiselessRecoversParameters) {
  const auto truth = hyperbola(1.5, 40.07, 0.3);
  const auto pts = sweep(truth, 40.0, 0.3, 9, 0.05);  // +-1.2 DT: deep into the linear wings
  FocusFitOptions o;
  o.model = FocusCurveModel::kHyperbola;
  auto fit = fit_focus_curve(pts, o);
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->verdict, FocusVerdict::kOk) << fit->brief();
  EXPECT_NEAR(fit->best_position_dt, 40.07, 1e-7);
  EXPECT_NEAR(fit->c[0], 1.5, 1e-7);
  EXPECT_NEAR(fit->c[2], 0.3, 1e-7);
  EXPECT_NEAR(fit->evaluate(40.9), truth(40.9), 1e-7);
  // The paper's quadratic on the same wide sweep is biased but still near (asymmetric sweep
  // about x0 by 0.07 DT); the hyperbola is the better model there.
  auto quad = fit_focus_curve(pts);
  ASSERT_TRUE(quad);
  EXPECT_NEAR(quad->best_position_dt, 40.07, 0.05);
  EXPECT_GT(std::abs(quad->best_position_dt - 40.07), std::abs(fit->best_position_dt - 40.07));
}

// The reported 1-sigma uncertainty is honest: about 95 % of noisy sweeps land within 2 sigma.
TEST(FocusCurve, NoisyMinimumWithinStatedUncertainty) {
  for (auto model : {FocusCurveModel::kQuadratic, FocusCurveModel::kHyperbola}) {
    std::mt19937 rng(42);
    FocusFitOptions o;
    o.model = model;
    const double x0 = 40.05;
    int within = 0, ok = 0;
    double worst = 0.0;
    for (int trial = 0; trial < 200; ++trial) {
      const auto pts = model == FocusCurveModel::kQuadratic
                           ? sweep(parabola(1.5, x0, 2.0), 40.0, 0.2, 7, 0.03, &rng)
                           : sweep(hyperbola(1.5, x0, 0.3), 40.0, 0.25, 9, 0.03, &rng);
      auto fit = fit_focus_curve(pts, o);
      ASSERT_TRUE(fit);
      if (!fit->ok()) continue;
      ++ok;
      const double miss = std::abs(fit->best_position_dt - x0);
      worst = std::max(worst, miss);
      if (miss < 2.0 * fit->best_position_error_dt) ++within;
    }
    EXPECT_GE(ok, 195);
    // The chi^2-scaled covariance makes the miss / error a Student t: with 4 degrees of freedom
    // (7 points, 3 parameters) P(|t| < 2) = 0.884, with 6 it is 0.908; binomial spread over 200
    // trials ~ 2.3 %; clipping costs a little more.
    EXPECT_GE(within, 0.83 * ok) << "model " << static_cast<int>(model);
    EXPECT_LT(worst, 0.06);  // 0.03" noise on a 1.5" curve: a few hundredths of a DT
  }
}

TEST(FocusCurve, OutlierRejected) {
  for (auto model : {FocusCurveModel::kQuadratic, FocusCurveModel::kHyperbola}) {
    auto pts = model == FocusCurveModel::kQuadratic
                   ? sweep(parabola(1.6, 40.1, 1.5), 40.0, 0.2, 7, 0.05)
                   : sweep(hyperbola(1.5, 40.1, 0.3), 40.0, 0.3, 9, 0.05);
    pts[2].fwhm_arcsec += 0.8;  // a frame with a passing cloud or a bad star
    FocusFitOptions o;
    o.model = model;
    auto fit = fit_focus_curve(pts, o);
    ASSERT_TRUE(fit);
    EXPECT_EQ(fit->verdict, FocusVerdict::kOk) << fit->brief();
    EXPECT_FALSE(fit->used[2]);
    EXPECT_EQ(fit->n_used, static_cast<int>(pts.size()) - 1);
    EXPECT_NEAR(fit->best_position_dt, 40.1, 1e-6);
  }
}

TEST(FocusCurve, MinimumOutsideTheSweepSaysWhichWay) {
  auto above = fit_focus_curve(sweep(parabola(1.5, 41.0, 1.0), 40.0, 0.2, 7, 0.05));
  ASSERT_TRUE(above);
  EXPECT_EQ(above->verdict, FocusVerdict::kOutsideSweep);
  EXPECT_EQ(above->extend_direction, +1);
  EXPECT_NEAR(above->best_position_dt, 41.0, 1e-6);
  auto below = fit_focus_curve(sweep(parabola(1.5, 39.0, 1.0), 40.0, 0.2, 7, 0.05));
  ASSERT_TRUE(below);
  EXPECT_EQ(below->verdict, FocusVerdict::kOutsideSweep);
  EXPECT_EQ(below->extend_direction, -1);
  // A falling, slightly concave-down sweep: no minimum, FWHM decreases towards higher DT.
  auto falling = fit_focus_curve(
      sweep([](double x) { return 3.0 - 0.5 * (x - 40) - 0.05 * (x - 40) * (x - 40); }, 40.0, 0.2,
            7, 0.05));
  ASSERT_TRUE(falling);
  EXPECT_EQ(falling->verdict, FocusVerdict::kOutsideSweep) << falling->brief();
  EXPECT_EQ(falling->extend_direction, +1);
  EXPECT_TRUE(std::isnan(falling->best_position_dt));
}

TEST(FocusCurve, TooFewPoints) {
  auto pts = sweep(parabola(1.5, 40.0, 1.0), 40.0, 0.2, 7, 0.05);
  for (int i = 0; i < 5; ++i) pts[i].n_stars = 0;  // clouds
  auto fit = fit_focus_curve(pts);
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->verdict, FocusVerdict::kTooFewPoints);
  auto none = fit_focus_curve({});
  ASSERT_TRUE(none);
  EXPECT_EQ(none->verdict, FocusVerdict::kTooFewPoints);
  // No stars at all may come with NaN FWHMs: unused, not an error.
  pts[5].n_stars = pts[6].n_stars = 0;
  pts[0].fwhm_arcsec = NAN;
  auto empty = fit_focus_curve(pts);
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->verdict, FocusVerdict::kTooFewPoints);
}

TEST(FocusCurve, BadFits) {
  // Concave down: no minimum, symmetric, so no direction either.
  auto dome = fit_focus_curve(sweep(parabola(3.0, 40.0, -1.0), 40.0, 0.2, 7, 0.05));
  ASSERT_TRUE(dome);
  EXPECT_NE(dome->verdict, FocusVerdict::kOk);
  // Noise on a flat curve (thin clouds come and go): R^2 below the gate.
  std::mt19937 rng(3);
  auto flat = sweep([](double) { return 2.0; }, 40.0, 0.2, 7, 0.2, &rng);
  for (auto& p : flat) p.fwhm_error_arcsec = 0.2;
  flat[3].fwhm_arcsec = 1.9;  // a shallow minimum in the middle, buried in the noise
  auto f = fit_focus_curve(flat);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->verdict, FocusVerdict::kBadFit) << f->brief();
}

TEST(FocusCurve, BadInputIsAnError) {
  auto pts = sweep(parabola(1.5, 40.0, 1.0), 40.0, 0.2, 7, 0.05);
  pts[3].position_dt = NAN;
  EXPECT_FALSE(fit_focus_curve(pts));
  FocusFitOptions o;
  o.min_points = 2;
  auto st = o.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("min_points"), std::string::npos);
  EXPECT_TRUE(FocusFitOptions{}.validate());
  o = {};
  o.min_error_arcsec = 0;
  EXPECT_FALSE(fit_focus_curve(sweep(parabola(1.5, 40.0, 1.0), 40.0, 0.2, 7, 0.05), o));
}

}  // namespace
}  // namespace lvmagp::control
