#include "astrometry/healpix_cells.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <chealpix.h>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(HealpixCells, MaxPixelRadiusIsHealpixBasesValue) {
  // healpy.max_pixrad(1) = 0.8410686705679303 rad (HEALPix C++ Healpix_Base::max_pixrad).
  EXPECT_NEAR(healpix_max_pixel_radius_rad(1), 0.8410686705679303, 1e-12);
  EXPECT_TRUE(valid_healpix_nside(64));
  EXPECT_FALSE(valid_healpix_nside(48));
  EXPECT_FALSE(valid_healpix_nside(0));
}

TEST(HealpixCells, MaxPixelRadiusBoundsEveryPointAndIsTight) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (long nside : {1L, 4L, 32L, 64L}) {
    SCOPED_TRACE(nside);
    const double bound_deg = healpix_max_pixel_radius_rad(nside) * 180.0 / kPi;
    double worst = 0.0;
    for (int i = 0; i < 200000; ++i) {
      const double ra = 360.0 * u(rng), dec = std::asin(2 * u(rng) - 1) * 180 / kPi;
      double theta, phi;
      pix2ang_nest(nside, healpix_cell(nside, ra, dec), &theta, &phi);
      worst = std::max(worst,
                       testing::separation_deg(ra, dec, phi * 180 / kPi, 90.0 - theta * 180 / kPi));
    }
    EXPECT_LE(worst, bound_deg);
    EXPECT_GT(worst, 0.8 * bound_deg);  // random points come near the worst vertex
  }
}

TEST(HealpixCells, CellsInConeHoldEveryPointOfTheCone) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 40; ++k) {
    const long nside = 1L << (k % 7);  // 1 .. 64
    ConeQuery q{360.0 * u(rng), std::asin(2 * u(rng) - 1) * 180 / kPi, 0.05 + 5.0 * u(rng), 20};
    if (k == 0) q = {0.0, 90.0, 1.0, 20};
    if (k == 1) q = {10.0, -30.0, 180.0, 20};
    SCOPED_TRACE(fmt::format("nside {} cone {} {} r {}", nside, q.ra_deg, q.dec_deg, q.radius_deg));
    const auto cells = healpix_cells_in_cone(nside, q);
    ASSERT_TRUE(std::is_sorted(cells.begin(), cells.end()));
    const ConeTest test(q);
    for (const auto& s : testing::random_stars(300, 100 + k, 0, 1, 0, &q)) {
      ASSERT_TRUE(test.contains(s.ra_deg, s.dec_deg));
      EXPECT_TRUE(
          std::binary_search(cells.begin(), cells.end(), healpix_cell(nside, s.ra_deg, s.dec_deg)));
    }
    if (q.radius_deg == 180.0) {
      EXPECT_EQ(cells.size(), static_cast<std::size_t>(12 * nside * nside));
    }
  }
}

}  // namespace
}  // namespace lvmagp::astrometry
