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
