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
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.3 * kArcsec);
  std::vector<PointingSample> samples;
  for (const auto& a : grid(sid, 40, 3)) {
    optics::Vector3 s = model_direction(sid, truth, a);
    s = (s + optics::Vector3(noise(rng), noise(rng), noise(rng))).normalized();
    samples.push_back({a, s});
  }
  auto fit = fit_pointing_model(sid, samples);
  ASSERT_TRUE(fit) << fit.error().brief();
  EXPECT_GT(fit->rms_before_arcsec, 60.0);
  // 3-D noise 0.3" per component, ~2 of them across the line of sight: rms ~0.42"; 8 terms
  // absorb a little of it.
  EXPECT_LT(fit->rms_arcsec, 0.5);
  // Whatever combination the fit found, it predicts the truth everywhere on the sky.
  for (const auto& a : grid(sid, 30, 4)) {
    const double miss =
        (model_direction(sid, fit->terms, a) - model_direction(sid, truth, a)).norm() / kArcsec;
    EXPECT_LT(miss, 0.3);
  }
  // Index terms are well determined by an all-sky grid.
  EXPECT_NEAR(fit->terms.zero1_rad / kArcsec, -75.0, 2.0);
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
  PointingFitOptions o;
  o.svd_threshold = 0;
  EXPECT_FALSE(o.validate());
}

}  // namespace
}  // namespace lvmagp::control
