#include "sim/atmosphere.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "sim/weather.hpp"
#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using simtest::night_start;
using simtest::secs;

TEST(Atmosphere, DefaultsAreValidAndBadOptionsNameTheField) {
  EXPECT_TRUE(AtmosphereOptions{}.validate());
  EXPECT_TRUE(WeatherOptions{}.validate());
  AtmosphereOptions o;
  o.cloud_fraction = 1.5;
  auto s = o.validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("cloud_fraction"), std::string::npos);
  EXPECT_FALSE(Atmosphere::create(o, 1, night_start()));
}

TEST(Atmosphere, SeeingWandersAroundTheMedian) {
  AtmosphereOptions o;
  auto atm = Atmosphere::create(o, 5, night_start());
  ASSERT_TRUE(atm);
  std::vector<double> seeing;
  // 200 h sampled every minute: ~1200 correlation times, enough for the median to 5 %.
  for (int i = 0; i < 200 * 60; ++i)
    seeing.push_back(atm->at(night_start() + secs(60.0 * i)).seeing_fwhm_arcsec);
  std::nth_element(seeing.begin(), seeing.begin() + seeing.size() / 2, seeing.end());
  EXPECT_NEAR(seeing[seeing.size() / 2], o.seeing_median_arcsec, 0.05 * o.seeing_median_arcsec);
  // It varies: consecutive minutes differ, but by little (correlation time 10 min).
  const double a = atm->at(night_start() + secs(600)).seeing_fwhm_arcsec;
  const double b = atm->at(night_start() + secs(660)).seeing_fwhm_arcsec;
  EXPECT_NE(a, b);
  EXPECT_LT(std::abs(std::log(a / b)), 0.25);
}

TEST(Atmosphere, ValuesDoNotDependOnTheQueryOrder) {
  auto forward = Atmosphere::create(AtmosphereOptions{}, 8, night_start());
  auto backward = Atmosphere::create(AtmosphereOptions{}, 8, night_start());
  auto other = Atmosphere::create(AtmosphereOptions{}, 9, night_start());
  std::vector<double> f, b;
  for (int i = 0; i < 100; ++i)
    f.push_back(forward->at(night_start() + secs(37.0 * i)).seeing_fwhm_arcsec);
  for (int i = 99; i >= 0; --i)
    b.push_back(backward->at(night_start() + secs(37.0 * i)).seeing_fwhm_arcsec);
  std::reverse(b.begin(), b.end());
  EXPECT_EQ(f, b);
  EXPECT_NE(f[50], other->at(night_start() + secs(37.0 * 50)).seeing_fwhm_arcsec);
}

TEST(Atmosphere, CloudsCoverTheConfiguredFractionAndHideStars) {
  AtmosphereOptions clear;
  auto none = Atmosphere::create(clear, 3, night_start());
  AtmosphereOptions o;
  o.cloud_fraction = 0.3;
  auto atm = Atmosphere::create(o, 3, night_start());
  ASSERT_TRUE(none && atm);
  int clouded = 0, thick = 0;
  const int n = 100 * 60;  // 100 h every minute, ~1200 cloud correlation times
  for (int i = 0; i < n; ++i) {
    const auto t = night_start() + secs(60.0 * i);
    EXPECT_EQ(none->at(t).transparency, 1.0);
    const AtmosphereState s = atm->at(t);
    if (s.cloud_extinction_mag > 0.0) ++clouded;
    if (s.transparency < 0.05) ++thick;  // > 3.3 mag: the guide stars are gone
  }
  EXPECT_NEAR(static_cast<double>(clouded) / n, 0.3, 0.05);
  EXPECT_GT(thick, 0);
}

TEST(Weather, BenchCoolsOverTheNight) {
  WeatherOptions o;
  auto w = Weather::create(o, 2, night_start());
  ASSERT_TRUE(w);
  const WeatherState start = w->at(night_start());
  const WeatherState later = w->at(night_start() + secs(8 * 3600.0));
  // 0.5 C/h for 8 h, with a 0.2 C wander at each end.
  EXPECT_NEAR(start.bench_temperature_degc, o.bench_start_degc, 1.0);
  EXPECT_NEAR(start.bench_temperature_degc - later.bench_temperature_degc, 4.0, 1.2);
  EXPECT_DOUBLE_EQ(later.outside_temperature_degc - later.bench_temperature_degc,
                   o.outside_minus_bench_degc);
  EXPECT_TRUE(later.conditions().validate());
}

}  // namespace
}  // namespace lvmagp::sim
