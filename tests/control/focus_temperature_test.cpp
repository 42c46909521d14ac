#include "control/focus_temperature.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace lvmagp::control {
namespace {

TEST(FocusTemperature, PredictAndChange) {
  const FocusTemperatureModel m{40.0, -0.15};
  EXPECT_DOUBLE_EQ(m.predict_dt(10.0), 38.5);
  EXPECT_DOUBLE_EQ(m.change_dt(10.0, 8.0), 0.3);
}

TEST(FocusTemperature, RefitRecoversTheLine) {
  const FocusTemperatureModel truth{40.0, -0.15};
  std::vector<FocusTemperatureSample> s;
  for (double t : {12.0, 11.2, 10.1, 9.0, 8.3, 7.1}) s.push_back({t, truth.predict_dt(t), 0.02});
  auto fit = refit_focus_temperature(s, {38.0, 0.0});
  ASSERT_TRUE(fit);
  EXPECT_TRUE(fit->refitted);
  EXPECT_NEAR(fit->model.offset_dt, 40.0, 1e-9);
  EXPECT_NEAR(fit->model.dt_per_degc, -0.15, 1e-10);
  EXPECT_EQ(fit->n_used, 6);
  EXPECT_LT(fit->rms_dt, 1e-9);
}

TEST(FocusTemperature, OutlierRejected) {
  const FocusTemperatureModel truth{40.0, -0.15};
  std::vector<FocusTemperatureSample> s;
  const double ts[] = {12.0, 11.2, 10.1, 9.0, 8.3, 7.1};
  const double wiggle[] = {0.01, -0.012, 0.004, 0.0, -0.008, 0.015};  // within the 0.02 errors
  for (int i = 0; i < 6; ++i) s.push_back({ts[i], truth.predict_dt(ts[i]) + wiggle[i], 0.02});
  s[2].best_focus_dt += 0.5;  // a focus run spoiled by clouds
  auto fit = refit_focus_temperature(s, {38.0, 0.0});
  ASSERT_TRUE(fit);
  EXPECT_TRUE(fit->refitted);
  EXPECT_FALSE(fit->used[2]);
  EXPECT_EQ(fit->n_used, 5);
  // Five samples with 0.01 DT scatter over 5 C: slope to ~0.005 DT/C.
  EXPECT_NEAR(fit->model.dt_per_degc, -0.15, 0.01);
  EXPECT_NEAR(fit->model.predict_dt(10.0), 38.5, 0.02);
}

TEST(FocusTemperature, OneTemperatureKeepsThePrior) {
  const FocusTemperatureModel prior{40.0, -0.15};
  std::vector<FocusTemperatureSample> s = {{10.0, 38.7, 0.02}, {10.05, 38.6, 0.02}};
  auto fit = refit_focus_temperature(s, prior);
  ASSERT_TRUE(fit);
  EXPECT_FALSE(fit->refitted);
  EXPECT_EQ(fit->model.offset_dt, 40.0);
  EXPECT_EQ(fit->model.dt_per_degc, -0.15);
  EXPECT_NE(fit->reason.find("distinct"), std::string::npos);
  auto none = refit_focus_temperature({}, prior);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->refitted);
  // Two temperatures 0.3 C apart: distinct, but below min_span_degc 0.5.
  s[1].temperature_degc = 10.3;
  fit = refit_focus_temperature(s, prior);
  ASSERT_TRUE(fit);
  EXPECT_FALSE(fit->refitted);
  EXPECT_NE(fit->reason.find("span"), std::string::npos);
}

TEST(FocusTemperature, BadInput) {
  std::vector<FocusTemperatureSample> s = {{10.0, NAN, 0.02}, {12.0, 38.0, 0.02}};
  EXPECT_FALSE(refit_focus_temperature(s, {}));
  FocusTemperatureFitOptions o;
  o.clip_sigma = 0;
  auto st = o.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("clip_sigma"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::control
