// fit_tan and the quad codes against wcslib (astrometry::Wcs) as the independent truth.
#include "astrometry/fit_tan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "astrometry/quad_hash.hpp"
#include "solver_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using core::Angle;

// Points on a 1600 x 1100 frame mapped through a wcslib WCS.
std::vector<FitPoint> points_through(const Wcs& wcs, int n, std::uint64_t seed, double noise_px) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(1, 1600), uy(1, 1100);
  std::normal_distribution<double> g(0, noise_px);
  std::vector<FitPoint> pts;
  for (int i = 0; i < n; ++i) {
    const double x = ux(rng), y = uy(rng);
    auto s = wcs.pixel_to_sky(x, y);
    pts.push_back({x + g(rng), y + g(rng), s->ra.deg(), s->dec.deg()});
  }
  return pts;
}

TEST(TangentPlaneTest, RoundTripAndKnownValues) {
  const TangentPlane p(10.0, 89.0);
  double xi = 0, eta = 0;
  // A point due north by 0.5 deg: xi = 0, eta = tan(0.5 deg) in degrees.
  ASSERT_TRUE(p.sky_to_plane(10.0, 89.5, xi, eta));
  EXPECT_NEAR(xi, 0.0, 1e-12);
  EXPECT_NEAR(eta, std::tan(0.5 * M_PI / 180) * 180 / M_PI, 1e-12);
  double ra = 0, dec = 0;
  p.plane_to_sky(0.3, -0.2, ra, dec);
  ASSERT_TRUE(p.sky_to_plane(ra, dec, xi, eta));
  EXPECT_NEAR(xi, 0.3, 1e-12);
  EXPECT_NEAR(eta, -0.2, 1e-12);
  EXPECT_FALSE(p.sky_to_plane(190.0, -10.0, xi, eta));  // behind the tangent point
}

// Noiseless points from a TAN WCS (CRPIX at the centre) give back CRVAL and CD to rounding.
TEST(FitTanTest, RecoversAWcslibTan) {
  for (auto [ra, dec, pa, parity] :
       {std::tuple{0.01, 0.0, 30.0, 1}, {359.99, -89.9, 200.0, -1}, {123.4, 45.6, 359.0, 1}}) {
    auto truth = Wcs::from_pointing({Angle::from_deg(ra), Angle::from_deg(dec)}, 800.5, 550.5,
                                    1.009, Angle::from_deg(pa), parity);
    ASSERT_TRUE(truth);
    const auto pts = points_through(*truth, 40, 1, 0.0);
    TanFitOptions o;
    // Start 1' away so the CRVAL iteration is exercised.
    o.crval_guess = testing::offset_position(ra, dec, 1.0 / 60, 45);
    auto fit = fit_tan(pts, o);
    ASSERT_TRUE(fit) << fit.error().brief();
    auto wcs = fit->wcs();
    ASSERT_TRUE(wcs);
    // 1e-9 deg = 3.6 uas: double rounding through wcslib and the fit.
    const auto& t = truth->tan_parameters();
    EXPECT_LT(testing::separation_arcsec(
                  {Angle::from_deg(t.crval_ra_deg), Angle::from_deg(t.crval_dec_deg)},
                  {Angle::from_deg(fit->model.plane.ra0_deg()),
                   Angle::from_deg(fit->model.plane.dec0_deg())}),
              1e-5);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(fit->model.cd[k], t.cd[k], 1e-12) << k;
    EXPECT_EQ(wcs->parity(), parity);
    EXPECT_LT(fit->rms_arcsec, 1e-5);
  }
}

// 10 % of the pairs are wrong matches far off: clipping drops them all and keeps the rest.
TEST(FitTanTest, RejectsOutliers) {
  auto truth = Wcs::from_pointing({Angle::from_deg(50), Angle::from_deg(-30)}, 800.5, 550.5, 1.009,
                                  Angle::from_deg(77), 1);
  auto pts = points_through(*truth, 60, 2, 0.1);
  for (int i = 0; i < 6; ++i) pts[i * 10].x_px += 20.0 + 7 * i;
  auto fit = fit_tan(pts, TanFitOptions{});
  ASSERT_TRUE(fit) << fit.error().brief();
  for (int i = 0; i < 60; ++i) EXPECT_EQ(fit->inlier[i], i % 10 != 0) << i;
  // 0.1 px of noise is 0.1"; the RMS of 54 draws lies within 30 % of it.
  EXPECT_NEAR(fit->rms_arcsec, 0.1 * 1.009 * std::sqrt(2.0), 0.05);
}

// Points through a TAN-SIP WCS: an order-3 fit recovers the distortion at the corners.
TEST(FitTanTest, RecoversSip) {
  Sip sip;
  sip.order = 3;
  sip.a.assign(4, std::vector<double>(4, 0.0));
  sip.b = sip.a;
  sip.a[2][0] = 3e-6;
  sip.a[0][2] = -1e-6;
  sip.b[1][1] = 2e-6;
  sip.b[0][3] = 5e-9;
  auto base = Wcs::from_pointing({Angle::from_deg(200), Angle::from_deg(10)}, 800.5, 550.5, 1.009,
                                 Angle::from_deg(10), -1);
  auto truth = Wcs::tan(base->tan_parameters(), sip);
  ASSERT_TRUE(truth) << truth.error().brief();
  const auto pts = points_through(*truth, 200, 3, 0.0);
  TanFitOptions o;
  o.sip_order = 3;
  auto fit = fit_tan(pts, o);
  ASSERT_TRUE(fit) << fit.error().brief();
  ASSERT_TRUE(fit->sip);
  EXPECT_NEAR(fit->sip->a[2][0], 3e-6, 1e-10);
  EXPECT_NEAR(fit->sip->b[1][1], 2e-6, 1e-10);
  auto wcs = fit->wcs();
  ASSERT_TRUE(wcs) << wcs.error().brief();
  for (auto [x, y] : {std::pair{1.0, 1.0}, {1600.0, 1100.0}, {1.0, 1100.0}}) {
    auto a = wcs->pixel_to_sky(x, y);
    auto b = truth->pixel_to_sky(x, y);
    // 1 mas: the fit is exact up to rounding; wcslib's inverse (sky_to_pixel) iterates.
    EXPECT_LT(testing::separation_arcsec(*a, *b), 1e-3);
    auto p = wcs->sky_to_pixel(*b);
    ASSERT_TRUE(p);
    EXPECT_NEAR((*p)[0], x, 1e-3);
    EXPECT_NEAR((*p)[1], y, 1e-3);
  }
}

TEST(FitTanTest, BadInput) {
  auto truth = Wcs::from_pointing({Angle::from_deg(50), Angle::from_deg(-30)}, 800.5, 550.5, 1.009,
                                  Angle::from_deg(0), 1);
  auto pts = points_through(*truth, 2, 4, 0.0);
  EXPECT_FALSE(fit_tan(pts, TanFitOptions{}));
  // Collinear points: the linear model is singular.
  std::vector<FitPoint> line;
  for (int i = 0; i < 10; ++i) {
    auto s = truth->pixel_to_sky(100.0 + 100 * i, 100.0 + 50 * i);
    line.push_back({100.0 + 100 * i, 100.0 + 50 * i, s->ra.deg(), s->dec.deg()});
  }
  auto r = fit_tan(line, TanFitOptions{});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kNotConverged);
  TanFitOptions o;
  o.sip_order = 1;
  EXPECT_FALSE(fit_tan(points_through(*truth, 20, 5, 0.0), o));
}

// Hand-derived codes: with A = (0, 0) and B = (1, 1) the similarity is the identity;
// the canonical code is invariant to rotation, scale, translation and point order.
TEST(QuadCodeTest, KnownValuesAndInvariance) {
  auto c = quad_code_for({0, 0}, {1, 1}, {0.2, 0.5}, {0.7, 0.6});
  EXPECT_NEAR(c[0], 0.2, 1e-15);
  EXPECT_NEAR(c[1], 0.5, 1e-15);
  const std::array<QuadPoint, 4> q{{{0, 0}, {10, 10}, {2, 5}, {7, 6}}};
  const QuadCode a = quad_code(q);
  EXPECT_TRUE(a.c_and_d_inside);
  EXPECT_NEAR(a.ab, std::sqrt(200.0), 1e-12);
  const double th = 1.1, s = 37.0;
  std::array<QuadPoint, 4> moved;
  const int perm[4] = {2, 0, 3, 1};
  for (int k = 0; k < 4; ++k) {
    const auto p = q[perm[k]];
    moved[k] = {s * (std::cos(th) * p.x - std::sin(th) * p.y) + 5,
                s * (std::sin(th) * p.x + std::cos(th) * p.y) - 3};
  }
  const QuadCode b = quad_code(moved);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(a.code[k], b.code[k], 1e-12);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(perm[b.order[k]], a.order[k]);
  EXPECT_LE(a.code[0], a.code[2]);
  EXPECT_LE(a.code[0] + a.code[2], 1.0);
}

}  // namespace
}  // namespace lvmagp::astrometry
