#include "control/guide_solution.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include <erfa.h>
#include <gtest/gtest.h>

namespace lvmagp::control {
namespace {

using core::Angle;
constexpr double kGuideX = 2501.0, kGuideZ = 1001.0;
constexpr double kRadToArcsec = 180.0 / std::numbers::pi * 3600.0;

astrometry::Wcs reference_wcs(int parity, double pa_deg = 20.0) {
  return *astrometry::Wcs::from_pointing({Angle::from_deg(150.0), Angle::from_deg(-30.0)}, kGuideX,
                                         kGuideZ, 1.009, Angle::from_deg(pa_deg), parity);
}

// Stars spread over the two guide cameras' parts of the full frame (east near x ~ 4300, west
// near x ~ 700), seeded.
std::vector<std::array<double, 2>> reference_positions(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(1.0, 1100.0), z(200.0, 1800.0);
  std::vector<std::array<double, 2>> out;
  for (int i = 0; i < n; ++i) {
    const double xx = x(rng);
    out.push_back({i % 2 == 0 ? 150.0 + xx : 3750.0 + xx, z(rng)});
  }
  return out;
}

// A hand-built similarity about the guide pixel: m = g + s R(theta) (r - g) + t.
struct Truth {
  double theta_rad = 0.0, scale = 1.0, tx = 0.0, tz = 0.0;
  std::array<double, 2> apply(std::array<double, 2> r) const {
    const double dx = r[0] - kGuideX, dz = r[1] - kGuideZ;
    const double c = std::cos(theta_rad), s = std::sin(theta_rad);
    return {kGuideX + scale * (c * dx - s * dz) + tx, kGuideZ + scale * (s * dx + c * dz) + tz};
  }
  // The reference pixel that lands on the guide pixel: g + R(-theta) (-t) / s.
  std::array<double, 2> source_of_guide_pixel() const {
    const double c = std::cos(theta_rad), s = std::sin(theta_rad);
    return {kGuideX + (c * -tx + s * -tz) / scale, kGuideZ + (-s * -tx + c * -tz) / scale};
  }
};

std::vector<StarPair> make_pairs(const Truth& truth, int n, unsigned seed, double noise_px = 0.0) {
  std::mt19937 rng(seed + 1);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<StarPair> pairs;
  for (const auto& r : reference_positions(n, seed)) {
    const auto m = truth.apply(r);
    pairs.push_back({m[0] + noise_px * noise(rng), m[1] + noise_px * noise(rng), r[0], r[1], 1.0});
  }
  return pairs;
}

void expect_sky_error_matches(const GuideSolution& sol, const Truth& truth,
                              const astrometry::Wcs& wcs, double tol_arcsec) {
  const auto src = truth.source_of_guide_pixel();
  const auto want = wcs.pixel_to_sky(src[0], src[1]);
  const auto ref = wcs.pixel_to_sky(kGuideX, kGuideZ);
  ASSERT_TRUE(want && ref);
  // Gnomonic standard coordinates of the measured pointing about the reference (ERFA eraTpxes).
  double xi = 0, eta = 0;
  ASSERT_EQ(eraTpxes(want->ra.rad(), want->dec.rad(), ref->ra.rad(), ref->dec.rad(), &xi, &eta), 0);
  EXPECT_NEAR(sol.ra_error_arcsec, xi * kRadToArcsec, tol_arcsec);
  EXPECT_NEAR(sol.dec_error_arcsec, eta * kRadToArcsec, tol_arcsec);
}

TEST(GuideSolution, NoiselessSimilarityRecovered) {
  for (int parity : {+1, -1}) {
    const Truth truth{Angle::from_arcsec(40.0).rad(), 1.0 + 8e-5, 2.3, -1.7};
    const auto wcs = reference_wcs(parity);
    const auto pairs = make_pairs(truth, 40, 7);
    auto sol = solve_guide(pairs, wcs, kGuideX, kGuideZ);
    ASSERT_TRUE(sol) << sol.error().brief();
    EXPECT_NEAR(sol->translation_x_px, truth.tx, 1e-6);
    EXPECT_NEAR(sol->translation_z_px, truth.tz, 1e-6);
    EXPECT_NEAR(sol->rotation.rad(), truth.theta_rad, 1e-9);
    EXPECT_NEAR(sol->scale, truth.scale, 1e-9);
    EXPECT_EQ(sol->n_used, 40);
    EXPECT_EQ(sol->n_rejected, 0);
    EXPECT_LT(sol->rms_px, 1e-6);
    expect_sky_error_matches(*sol, truth, wcs, 1e-6);
    // PA of the measured +y: a counter-clockwise image turn by theta lowers a parity +1 PA by
    // theta and raises a parity -1 PA (derived from the CD matrix of Wcs::from_pointing); at the
    // measured pointing, dRA east of the reference, local north is turned by dRA sin(Dec)
    // (meridian convergence). Second order in the 3" offset: < 1e-9 rad.
    const double dra =
        sol->ra_error_arcsec / kRadToArcsec / std::cos(30.0 * std::numbers::pi / 180.0);
    const double convergence = dra * std::sin(-30.0 * std::numbers::pi / 180.0);
    EXPECT_NEAR(sol->pa_error.rad(), -parity * truth.theta_rad + convergence, 2e-9)
        << "parity " << parity;
  }
}

// Independent truth: two TAN WCSs (reference, and the field as it really is), catalog stars
// through both. The errors are the difference of the two WCSs' centres and PAs.
TEST(GuideSolution, CatalogThroughTwoWcsRecoversPointingAndPa) {
  for (int parity : {+1, -1}) {
    const auto ref = reference_wcs(parity, 200.0);
    const core::SkyPosition true_centre{
        Angle::from_deg(150.0) +
            Angle::from_arcsec(3.0 / std::cos(30.0 * std::numbers::pi / 180.0)),
        Angle::from_deg(-30.0) + Angle::from_arcsec(-2.0)};
    const double true_scale = 1.009 * 1.0002;
    auto now = astrometry::Wcs::from_pointing(true_centre, kGuideX, kGuideZ, true_scale,
                                              Angle::from_deg(200.0 + 0.01), parity);
    ASSERT_TRUE(now);
    std::vector<core::SkyPosition> catalog;
    std::vector<PixelPosition> measured;
    for (const auto& r : reference_positions(40, 3)) {
      auto sky = ref.pixel_to_sky(r[0], r[1]);
      ASSERT_TRUE(sky);
      catalog.push_back(*sky);
      auto m = now->sky_to_pixel(*sky);
      ASSERT_TRUE(m);
      measured.push_back({(*m)[0], (*m)[1]});
    }
    auto pairs = pairs_from_catalog(measured, catalog, ref);
    ASSERT_TRUE(pairs);
    auto sol = solve_guide(*pairs, ref, kGuideX, kGuideZ);
    ASSERT_TRUE(sol) << sol.error().brief();
    // Two gnomonic projections 3.6" apart differ from a similarity by ~(field^2 x offset) ~
    // 1e-4 px over the 0.4 deg full frame: the sky errors hold to a few mas.
    EXPECT_NEAR(sol->ra_error_arcsec, 3.0, 5e-3);
    EXPECT_NEAR(sol->dec_error_arcsec, -2.0, 5e-3);
    EXPECT_NEAR(sol->pa_error.deg(), 0.01, 1e-5);
    EXPECT_NEAR(sol->scale, 1.009 / true_scale, 1e-6);
    EXPECT_NEAR(sol->measured_pointing.dec.deg(), true_centre.dec.deg(), 5e-3 / 3600.0);
    EXPECT_EQ(sol->n_rejected, 0);
  }
}

TEST(GuideSolution, OutliersRejected) {
  const Truth truth{Angle::from_arcsec(-25.0).rad(), 1.0 - 5e-5, -4.0, 3.0};
  const auto wcs = reference_wcs(+1);
  auto pairs = make_pairs(truth, 40, 11);
  // Four mismatches (a neighbour taken for the star): 8 to 25 px off.
  const int bad[] = {3, 10, 17, 30};
  const double kick[][2] = {{8, 0}, {0, -12}, {15, 15}, {-25, 4}};
  for (int k = 0; k < 4; ++k) {
    pairs[bad[k]].x_ff += kick[k][0];
    pairs[bad[k]].z_ff += kick[k][1];
  }
  auto sol = solve_guide(pairs, wcs, kGuideX, kGuideZ);
  ASSERT_TRUE(sol);
  EXPECT_EQ(sol->n_rejected, 4);
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(sol->residuals[bad[k]].rejected) << bad[k];
  EXPECT_NEAR(sol->translation_x_px, truth.tx, 1e-6);
  EXPECT_NEAR(sol->translation_z_px, truth.tz, 1e-6);
  EXPECT_NEAR(sol->rotation.rad(), truth.theta_rad, 1e-9);
  EXPECT_NEAR(sol->scale, truth.scale, 1e-9);
  expect_sky_error_matches(*sol, truth, wcs, 1e-6);
  EXPECT_NEAR(sol->residuals[bad[3]].dx_px, -25.0, 1e-6);
}

TEST(GuideSolution, NoisyPairsWithinStatisticalError) {
  const Truth truth{Angle::from_arcsec(30.0).rad(), 1.0, 1.0, 0.5};
  const auto wcs = reference_wcs(+1);
  const double noise = 0.15;  // px per axis
  auto sol = solve_guide(make_pairs(truth, 40, 5, noise), wcs, kGuideX, kGuideZ);
  ASSERT_TRUE(sol);
  // Translation at the guide pixel: sigma ~ noise / sqrt(40) (the stars straddle g) = 0.024 px;
  // 4 sigma.
  EXPECT_NEAR(sol->translation_x_px, truth.tx, 0.1);
  EXPECT_NEAR(sol->translation_z_px, truth.tz, 0.1);
  // Rotation: sigma ~ noise / (sqrt(40) x ~1900 px lever arm) = 1.2e-5 rad; 4 sigma.
  EXPECT_NEAR(sol->rotation.rad(), truth.theta_rad, 5e-5);
  EXPECT_NEAR(sol->rms_px, noise * std::sqrt(2.0), 0.05);
}

TEST(GuideSolution, TranslationOnlyNeedsOneStar) {
  const Truth truth{0.0, 1.0, 0.7, -0.4};
  GuideSolutionOptions o;
  o.fit_rotation = false;
  o.fit_scale = false;
  o.min_stars = 1;
  auto sol = solve_guide(make_pairs(truth, 1, 2), reference_wcs(+1), kGuideX, kGuideZ, o);
  ASSERT_TRUE(sol);
  EXPECT_NEAR(sol->translation_x_px, 0.7, 1e-9);
  EXPECT_NEAR(sol->translation_z_px, -0.4, 1e-9);
  EXPECT_DOUBLE_EQ(sol->scale, 1.0);
  EXPECT_DOUBLE_EQ(sol->rotation.rad(), 0.0);
}

// One camera's stars, ~1800 px east of the guide pixel: a rotation and scale change about the
// guide pixel move them like a translation. Held at the true values the translation is exact;
// held at the reference's (0, 1) it is off by the lever arm x the change (~0.36 px and ~0.54 px).
TEST(GuideSolution, HeldRotationAndScaleGiveOneCameraItsTranslation) {
  const Truth truth{2e-4, 1.0003, 0.7, -0.4};
  std::vector<StarPair> east;
  for (const auto& p : make_pairs(truth, 30, 9))
    if (p.ref_x_ff > 3000.0) east.push_back(p);
  ASSERT_GE(east.size(), 10u);
  GuideSolutionOptions o;
  o.fit_rotation = false;
  o.fit_scale = false;
  o.held_rotation = Angle::from_rad(truth.theta_rad);
  o.held_scale = truth.scale;
  auto held = solve_guide(east, reference_wcs(+1), kGuideX, kGuideZ, o);
  ASSERT_TRUE(held);
  EXPECT_NEAR(held->translation_x_px, truth.tx, 1e-9);
  EXPECT_NEAR(held->translation_z_px, truth.tz, 1e-9);
  EXPECT_NEAR(held->rotation.rad(), truth.theta_rad, 1e-15);
  EXPECT_NEAR(held->scale, truth.scale, 1e-15);
  // Scale fitted along the held rotation.
  o.fit_scale = true;
  auto scaled = solve_guide(east, reference_wcs(+1), kGuideX, kGuideZ, o);
  ASSERT_TRUE(scaled);
  EXPECT_NEAR(scaled->scale, truth.scale, 1e-9);
  EXPECT_NEAR(scaled->translation_x_px, truth.tx, 1e-6);
  // Held at the reference's: the change leaks into the translation.
  GuideSolutionOptions plain;
  plain.fit_rotation = false;
  plain.fit_scale = false;
  auto biased = solve_guide(east, reference_wcs(+1), kGuideX, kGuideZ, plain);
  ASSERT_TRUE(biased);
  EXPECT_GT(std::abs(biased->translation_x_px - truth.tx), 0.3);
  EXPECT_GT(std::abs(biased->translation_z_px - truth.tz), 0.2);
  o.held_scale = 0.0;
  EXPECT_FALSE(solve_guide(east, reference_wcs(+1), kGuideX, kGuideZ, o));
}

TEST(GuideSolution, DegenerateInputsAreErrors) {
  const auto wcs = reference_wcs(+1);
  const Truth truth{0.0, 1.0, 0.5, 0.5};
  EXPECT_FALSE(solve_guide({}, wcs, kGuideX, kGuideZ));
  auto one = solve_guide(make_pairs(truth, 1, 1), wcs, kGuideX, kGuideZ);
  ASSERT_FALSE(one);
  EXPECT_NE(one.error().message.find("at least 2"), std::string::npos);
  std::vector<StarPair> coincident = {{100, 100, 100, 100, 1}, {100.2, 100, 100.2, 100, 1}};
  auto co = solve_guide(coincident, wcs, kGuideX, kGuideZ);
  ASSERT_FALSE(co);
  EXPECT_NE(co.error().message.find("coincident"), std::string::npos);
  auto pairs = make_pairs(truth, 5, 1);
  pairs[2].weight = 0.0;
  EXPECT_FALSE(solve_guide(pairs, wcs, kGuideX, kGuideZ));
  pairs[2].weight = 1.0;
  pairs[1].x_ff = NAN;
  EXPECT_FALSE(solve_guide(pairs, wcs, kGuideX, kGuideZ));
  GuideSolutionOptions bad;
  bad.clip_sigma = -1;
  auto st = bad.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("clip_sigma"), std::string::npos);
  EXPECT_TRUE(GuideSolutionOptions{}.validate());
  std::vector<PixelPosition> m(2);
  std::vector<core::SkyPosition> c(3);
  EXPECT_FALSE(pairs_from_catalog(m, c, wcs));
}

// ---- paper mode ----

TEST(PaperGuide, CentroidOffsetAndThreshold) {
  const std::vector<GuideStar> reg = {{100, 200, 5e4}, {400, 250, 3e4}, {250, 600, 2e4}};
  std::vector<GuideStar> now = reg;
  for (auto& s : now) {
    s.x_px += 0.5;
    s.y_px -= 0.2;
    s.flux_adu *= 1.1;
  }
  auto step = paper_guide_step(reg, now);
  ASSERT_TRUE(step);
  EXPECT_TRUE(step->flux_ok);
  EXPECT_NEAR(step->dx_px, 0.5, 1e-12);
  EXPECT_NEAR(step->dy_px, -0.2, 1e-12);
  EXPECT_NEAR(step->offset_px, std::hypot(0.5, 0.2), 1e-12);
  EXPECT_NEAR(step->centroid_x_px, 750.0 / 3.0 + 0.5, 1e-12);
  EXPECT_TRUE(step->correct);
  // 0.25 px: below the paper's 0.3 px.
  for (auto& s : now) s.x_px -= 0.25 + 0.5, s.y_px += 0.2;
  step = paper_guide_step(reg, now);
  ASSERT_TRUE(step);
  EXPECT_NEAR(step->offset_px, 0.25, 1e-12);
  EXPECT_FALSE(step->correct);
}

TEST(PaperGuide, FluxChangeRejectsTheFrame) {
  const std::vector<GuideStar> reg = {{100, 200, 5e4}, {400, 250, 3e4}, {250, 600, 2e4}};
  std::vector<GuideStar> now = reg;
  for (auto& s : now) s.x_px += 2.0;
  now[1].flux_adu *= 0.69;  // 31 % fainter
  auto step = paper_guide_step(reg, now);
  ASSERT_TRUE(step);
  EXPECT_FALSE(step->flux_ok);
  EXPECT_FALSE(step->correct);
  now[1].flux_adu = reg[1].flux_adu * 0.71;  // 29 %
  step = paper_guide_step(reg, now);
  ASSERT_TRUE(step);
  EXPECT_TRUE(step->flux_ok);
  EXPECT_TRUE(step->correct);
}

TEST(PaperGuide, BadInput) {
  const std::vector<GuideStar> reg = {{100, 200, 5e4}, {400, 250, 3e4}};
  const std::vector<GuideStar> three = {{100, 200, 5e4}, {400, 250, 3e4}, {1, 1, 1}};
  EXPECT_FALSE(paper_guide_step(reg, three));
  EXPECT_FALSE(paper_guide_step({}, {}));
  std::vector<GuideStar> zero = reg;
  zero[0].flux_adu = 0.0;
  EXPECT_FALSE(paper_guide_step(zero, reg));
  PaperGuideOptions o;
  o.max_flux_change = 0;
  EXPECT_FALSE(o.validate());
}

}  // namespace
}  // namespace lvmagp::control
