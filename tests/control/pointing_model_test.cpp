#include "control/pointing_model.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace lvmagp::control {
namespace {

using core::Angle;
constexpr double kArcsec = std::numbers::pi / 180.0 / 3600.0;

// Commanded axes over the sky above 25 deg altitude, seeded.
std::vector<optics::SiderostatAxes> grid(const optics::Siderostat& sid, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> az(0.0, 360.0), alt(25.0, 85.0);
  std::vector<optics::SiderostatAxes> out;
  while (static_cast<int>(out.size()) < n) {
    auto a = sid.axes_for(
        optics::direction_from_altaz(Angle::from_deg(az(rng)), Angle::from_deg(alt(rng))));
    if (a) out.push_back(*a);
  }
  return out;
}

// Samples of a known model at `axes`, with Gaussian noise of `noise_arcsec` per component.
std::vector<PointingSample> noisy_samples(const optics::Siderostat& sid, const PointingTerms& truth,
                                          const std::vector<optics::SiderostatAxes>& axes,
                                          double noise_arcsec, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_arcsec * kArcsec);
  std::vector<PointingSample> out;
  for (const auto& a : axes) {
    const optics::Vector3 s = model_direction(sid, truth, a);
    out.push_back({a, (s + optics::Vector3(noise(rng), noise(rng), noise(rng))).normalized()});
  }
  return out;
}

TEST(PointingModel, ZeroTermsAreTheSiderostat) {
  const optics::Siderostat sid;
  for (const auto& a : grid(sid, 20, 1)) {
    EXPECT_LT((model_direction(sid, {}, a) - sid.direction_for(a)).norm(), 1e-14);
  }
}

TEST(PointingModel, IndexOffsetsAreAxisOffsets) {
  const optics::Siderostat sid;
  PointingTerms t;
  t.zero0_rad = 30 * kArcsec;
  t.zero1_rad = -20 * kArcsec;
  for (const auto& a : grid(sid, 10, 2)) {
    const optics::SiderostatAxes shifted{a.axis0 + Angle::from_arcsec(30),
                                         a.axis1 + Angle::from_arcsec(-20)};
    EXPECT_LT((model_direction(sid, t, a) - sid.direction_for(shifted)).norm(), 1e-13);
  }
}

// Pairs from a known model (with 0.3" solve noise): the fit predicts the solved directions to the
// noise level and the correction puts the model beam on target.
TEST(PointingModel, FitRecoversAKnownModel) {
  const optics::Siderostat sid;
  PointingTerms truth;
  truth.zero0_rad = 120 * kArcsec;
  truth.zero1_rad = -75 * kArcsec;
  truth.polar_azimuth_rad = 40 * kArcsec;
  truth.polar_elevation_rad = -60 * kArcsec;
  truth.non_perpendicularity_rad = 25 * kArcsec;
  truth.m1_tilt_rad = 50 * kArcsec;
  truth.telescope_tilt_x_rad = 30 * kArcsec;
  truth.telescope_tilt_z_rad = -45 * kArcsec;
  const std::vector<PointingSample> samples = noisy_samples(sid, truth, grid(sid, 40, 3), 0.3, 9);
  auto fit = fit_pointing_model(sid, samples);
  ASSERT_TRUE(fit) << fit.error().brief();
  EXPECT_GT(fit->rms_before_arcsec, 60.0);
  // 3-D noise 0.3" per component, ~2 of them across the line of sight: rms ~0.42"; 8 terms
  // absorb a little of it.
  EXPECT_LT(fit->rms_arcsec, 0.5);
  // Whatever combination the fit found, it predicts the truth everywhere on the sky: ~0.15" rms
  // for 10 terms from 40 samples with 0.3" noise.
  double sum2 = 0.0;
  int n = 0;
  for (const auto& a : grid(sid, 30, 4)) {
    const double miss =
        (model_direction(sid, fit->terms, a) - model_direction(sid, truth, a)).norm() / kArcsec;
    EXPECT_LT(miss, 0.8);
    sum2 += miss * miss;
    ++n;
  }
  EXPECT_LT(std::sqrt(sum2 / n), 0.35);
  // Index terms are well determined by an all-sky grid, within their reported uncertainty.
  EXPECT_NEAR(fit->terms.zero1_rad / kArcsec, -75.0, 3.0 * fit->report[1].sigma_arcsec);
  EXPECT_LT(fit->report[1].sigma_arcsec, 1.5);
}

// The telescope's optical axis tilting 4"/degC along x and -3"/degC along z, samples over a 6
// degC fall (a night's cooling): the thermal pair is kept, comes out within its sigma of the truth
// (zero at the samples' mean temperature, the fit's reference), and the correction at a
// temperature 3 degC past the coldest sample still puts the beam within an arcsecond. The same
// samples at one temperature cannot see the pair: it is dropped, reported undetermined.
TEST(PointingModel, ThermalTiltIsFittedFromSamplesAtDifferentTemperatures) {
  const optics::Siderostat sid;
  PointingTerms truth;
  truth.zero0_rad = 60 * kArcsec;
  truth.telescope_tilt_x_rad = 90 * kArcsec;
  truth.polar_elevation_rad = -40 * kArcsec;
  truth.telescope_thermal_x_rad_per_degc = 4 * kArcsec;
  truth.telescope_thermal_z_rad_per_degc = -3 * kArcsec;
  const auto axes = grid(sid, 40, 21);
  std::mt19937 rng(22);
  std::normal_distribution<double> noise(0.0, 0.5 * kArcsec);
  std::vector<PointingSample> samples, isothermal;
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const double t = 14.0 - 6.0 * static_cast<double>(i) / (axes.size() - 1);  // 14 -> 8 degC
    // The truth's own zero: 11 degC (the fit's reference will be the mean, also 11).
    const optics::Vector3 d = model_direction(sid, truth, axes[i], t - 11.0);
    const optics::Vector3 n(noise(rng), noise(rng), noise(rng));
    samples.push_back({axes[i], (d + n).normalized(), t});
    isothermal.push_back(
        {axes[i], (model_direction(sid, truth, axes[i], 0.0) + n).normalized(), 11.0});
  }
  auto fit = fit_pointing_model(sid, samples);
  ASSERT_TRUE(fit) << fit.error().brief();
  EXPECT_NEAR(fit->reference_temperature_degc, 11.0, 1e-9);
  const PointingTermReport& tx = fit->report[16];
  const PointingTermReport& tz = fit->report[17];
  EXPECT_EQ(tx.name, "tel_x_dT");
  ASSERT_TRUE(tx.used && tz.used) << fit->terms.brief();
  EXPECT_NEAR(tx.value_arcsec, 4.0, 3.0 * tx.sigma_arcsec + 0.3);
  EXPECT_NEAR(tz.value_arcsec, -3.0, 3.0 * tz.sigma_arcsec + 0.3);
  EXPECT_LT(fit->rms_arcsec, 1.0);
  // At 5 degC the truth is 6 degC from its zero: 30" of thermal tilt, which the model follows.
  const double dt = delta_t_degc(*fit, 5.0);
  EXPECT_NEAR(dt, -6.0, 1e-9);
  for (const auto& a : grid(sid, 10, 23)) {
    const optics::Vector3 target = model_direction(sid, truth, a, -6.0);
    auto c = corrected_axes(sid, fit->terms, target, dt);
    ASSERT_TRUE(c);
    EXPECT_LT((model_direction(sid, truth, *c, -6.0) - target).norm() / kArcsec, 1.0);
    auto ignoring = corrected_axes(sid, fit->terms, target, 0.0);
    ASSERT_TRUE(ignoring);
    EXPECT_GT((model_direction(sid, truth, *ignoring, -6.0) - target).norm() / kArcsec, 10.0);
  }
  auto flat = fit_pointing_model(sid, isothermal);
  ASSERT_TRUE(flat) << flat.error().brief();
  EXPECT_FALSE(flat->report[16].used);
  EXPECT_FALSE(flat->report[17].used);
  EXPECT_EQ(flat->terms.telescope_thermal_x_rad_per_degc, 0.0);
  // Without any temperature there is no reference and no thermal term.
  for (auto& s : isothermal) s.temperature_degc = std::nan("");
  auto unknown = fit_pointing_model(sid, isothermal);
  ASSERT_TRUE(unknown);
  EXPECT_TRUE(std::isnan(unknown->reference_temperature_degc));
  EXPECT_FALSE(unknown->report[17].used);
  EXPECT_EQ(delta_t_degc(*unknown, 5.0), 0.0);
}

// Independent truth: the whole siderostat and telescope turned rigidly by a small rotation (a
// mis-levelled pier). The model's terms absorb it to first order.
TEST(PointingModel, AbsorbsARigidTiltOfTheWholeInstrument) {
  const optics::Siderostat sid;
  const Eigen::Matrix3d tilt = (Eigen::AngleAxisd(90 * kArcsec, optics::Vector3::UnitX()) *
                                Eigen::AngleAxisd(-60 * kArcsec, optics::Vector3::UnitY()) *
                                Eigen::AngleAxisd(45 * kArcsec, optics::Vector3::UnitZ()))
                                   .toRotationMatrix();
  std::vector<PointingSample> samples;
  for (const auto& a : grid(sid, 40, 5)) samples.push_back({a, tilt * sid.direction_for(a)});
  auto fit = fit_pointing_model(sid, samples);
  ASSERT_TRUE(fit);
  EXPECT_GT(fit->rms_before_arcsec, 50.0);
  // Second order in a 2' rotation: (6e-4 rad)^2 ~ 4e-7 rad ~ 0.07".
  EXPECT_LT(fit->rms_arcsec, 0.1);
}

// Flexure: M2 bending with axis0 (a harmonic pair) on top of the paper's case, the telescope's
// optical axis 3' off, and an M2 mounting tilt. A fixed telescope tilt seen from the turning M2
// is itself a harmonic of axis0, so the tilt and the two M2 pairs are nearly interchangeable: the
// fit may describe the same sky with another of them. What must hold: it keeps exactly one
// harmonic pair, M1's pair (not in the data) stays out, the terms nothing can mimic come out
// within their reported sigma, the scatter is the noise's, and it predicts the truth everywhere.
TEST(PointingModel, SelectsOneFlexureHarmonicAndPredictsTheSky) {
  const optics::Siderostat sid;
  PointingTerms truth;
  truth.zero0_rad = 60 * kArcsec;
  truth.telescope_tilt_x_rad = 180 * kArcsec;
  truth.telescope_tilt_z_rad = -120 * kArcsec;
  truth.m2_tilt_side_rad = 40 * kArcsec;
  truth.m2_flex_up_cos_rad = 25 * kArcsec;
  truth.m2_flex_up_sin_rad = -15 * kArcsec;
  const std::vector<PointingSample> samples = noisy_samples(sid, truth, grid(sid, 40, 6), 0.5, 11);
  auto fit = fit_pointing_model(sid, samples);
  ASSERT_TRUE(fit) << fit.error().brief();
  ASSERT_EQ(fit->report.size(), static_cast<std::size_t>(PointingTerms::kCount));
  for (int k = 0; k < PointingTerms::kCount; ++k) {
    const PointingTermReport& t = fit->report[k];
    EXPECT_EQ(t.name, PointingTerms::names()[k]);
    if (!t.used) {
      EXPECT_EQ(t.value_arcsec, 0.0) << t.name;
      EXPECT_TRUE(std::isinf(t.sigma_arcsec)) << t.name;
    } else {
      EXPECT_GT(t.sigma_arcsec, 0.0) << t.name;
      EXPECT_LT(t.sigma_arcsec, 5.0) << t.name;
    }
  }
  const auto& r = fit->report;
  EXPECT_FALSE(r[10].used || r[11].used);  // m1_flex
  EXPECT_EQ((r[12].used && r[13].used) + (r[14].used && r[15].used), 1);
  for (int k : {0, 1, 2, 3, 4, 5, 8}) {  // index, polar axis, axis1, M1, M2 up tilt: zero but one
    const double want = truth.as_array()[k] / kArcsec;
    EXPECT_TRUE(r[k].used) << r[k].name;
    EXPECT_NEAR(r[k].value_arcsec, want, 4.0 * r[k].sigma_arcsec) << r[k].name;
  }
  EXPECT_NEAR(fit->sigma_arcsec, 0.5, 0.15);
  EXPECT_GT(fit->rms_before_arcsec, 150.0);
  for (const auto& a : grid(sid, 30, 7)) {
    const double miss =
        (model_direction(sid, fit->terms, a) - model_direction(sid, truth, a)).norm() / kArcsec;
    EXPECT_LT(miss, 1.0);
  }
}

TEST(PointingModel, CorrectedAxesPutTheBeamOnTarget) {
  const optics::Siderostat sid;
  PointingTerms t;
  t.zero0_rad = 200 * kArcsec;
  t.polar_elevation_rad = 90 * kArcsec;
  t.m1_tilt_rad = -40 * kArcsec;
  for (double az : {30.0, 150.0, 260.0}) {
    const optics::Vector3 target =
        optics::direction_from_altaz(Angle::from_deg(az), Angle::from_deg(50.0));
    auto a = corrected_axes(sid, t, target);
    ASSERT_TRUE(a);
    EXPECT_LT((model_direction(sid, t, *a) - target).norm() / kArcsec, 1e-5);
  }
  EXPECT_FALSE(corrected_axes(sid, t, optics::Vector3(0.0, 1.0, 0.0)));  // singular point
}

TEST(PointingModel, BadInput) {
  const optics::Siderostat sid;
  std::vector<PointingSample> few(3);
  for (auto& s : few) s.solved = optics::Vector3(0, 0, 1);
  auto r = fit_pointing_model(sid, few);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("at least 4"), std::string::npos);
  std::vector<PointingSample> bad(5);
  for (auto& s : bad) s.solved = optics::Vector3(0, 0, 1);
  bad[2].solved = optics::Vector3(NAN, 0, 1);
  EXPECT_FALSE(fit_pointing_model(sid, bad));
  // Ten points in one small patch: the terms cannot be told apart.
  const optics::Siderostat sid2;
  std::vector<PointingSample> patch;
  for (int i = 0; i < 10; ++i) {
    auto a = sid2.axes_for(
        optics::direction_from_altaz(Angle::from_deg(100.0 + i), Angle::from_deg(50.0 + 0.5 * i)));
    ASSERT_TRUE(a);
    patch.push_back({*a, sid2.direction_for(*a)});
  }
  auto p = fit_pointing_model(sid2, patch);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("span only"), std::string::npos) << p.error().message;
  PointingFitOptions o;
  o.svd_threshold = 0;
  EXPECT_FALSE(o.validate());
  o = {};
  o.max_term_sigma_arcsec = 0;
  EXPECT_FALSE(o.validate());
}

}  // namespace
}  // namespace lvmagp::control
