#include "sim/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>
#include <set>

#include <gtest/gtest.h>

#include "sim/rng.hpp"

namespace lvmagp::sim {
namespace {

TEST(CameraModel, DefaultsAreTheLvmGuideCamera) {
  const CameraModel camera;
  ASSERT_TRUE(camera.validate());
  // 9 um / 1839.8 mm = 1.00899" per px (lvmguider PIXSCALE 1.009).
  EXPECT_NEAR(camera.plate_scale_arcsec_per_px(), 1.009, 5e-4);
  EXPECT_NEAR(camera.focal_ratio(), 11.43, 0.01);
  // pi/4 * 16.1^2 cm^2 = 203.58 cm^2; 1.6e6 e-/s/cm^2 at mag 0.
  const double area = std::numbers::pi * 8.05 * 8.05;
  EXPECT_NEAR(camera.collecting_area_cm2(), area, 1e-9);
  EXPECT_NEAR(camera.star_e_per_s(10.0), 1.6e6 * area * 1e-4, 1e-6);
  // A sky of m mag/arcsec^2 gives the flux of a star of m mag times the pixel area in arcsec^2.
  EXPECT_NEAR(camera.sky_e_per_px_s(20.0), camera.star_e_per_s(20.0) * 1.00899 * 1.00899, 1e-3);
}

TEST(CameraModel, ValidateNamesTheField) {
  CameraModel camera;
  camera.gain_e_per_adu = -1;
  auto status = camera.validate();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(status.error().message.find("gain_e_per_adu"), std::string::npos);
  EXPECT_NE(status.error().message.find("-1"), std::string::npos);
  camera = CameraModel{};
  camera.central_obstruction = 1.0;
  EXPECT_FALSE(camera.validate());
  camera = CameraModel{};
  camera.width_px = 0;
  EXPECT_FALSE(camera.validate());
  camera = CameraModel{};
  camera.hot_pixel_max_e_per_s = 1.0;  // below the minimum
  EXPECT_FALSE(camera.validate());
  camera = CameraModel{};
  camera.name.clear();
  EXPECT_FALSE(camera.validate());
}

TEST(HotPixelMap, FixedPerCameraAndDifferentBetweenCameras) {
  CameraModel east, west;
  west.name = "lvm.sci.agcam.west";
  const auto a = hot_pixel_map(east), b = hot_pixel_map(east), c = hot_pixel_map(west);
  ASSERT_EQ(a.size(), 40u);
  ASSERT_EQ(c.size(), 40u);
  std::set<std::pair<int, int>> pa, pc;
  int very_hot = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x_px, b[i].x_px);
    EXPECT_EQ(a[i].y_px, b[i].y_px);
    EXPECT_EQ(a[i].dark_e_per_s, b[i].dark_e_per_s);
    EXPECT_GE(a[i].x_px, 1);
    EXPECT_LE(a[i].x_px, 1600);
    EXPECT_GE(a[i].y_px, 1);
    EXPECT_LE(a[i].y_px, 1100);
    EXPECT_GE(a[i].dark_e_per_s, 100.0);
    EXPECT_LE(a[i].dark_e_per_s, 1e5);
    if (a[i].dark_e_per_s > 1e4) ++very_hot;
    pa.insert({a[i].x_px, a[i].y_px});
    pc.insert({c[i].x_px, c[i].y_px});
  }
  EXPECT_EQ(pa.size(), 40u);  // distinct pixels
  EXPECT_GE(very_hot, 3);     // log-uniform over 3 decades: ~1/3 above 1e4 e-/s
  std::vector<std::pair<int, int>> common;
  std::set_intersection(pa.begin(), pa.end(), pc.begin(), pc.end(), std::back_inserter(common));
  EXPECT_LE(common.size(), 1u);  // two cameras share (almost surely) no hot pixel
}

TEST(Rng, SameSeedSameStreamAndNormalMoments) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_NE(Rng(42).next_u64(), c.next_u64());
  // N(0, 1) moments from 1e6 draws: standard errors 1e-3 (mean), 1.4e-3 (variance), so 6 sigma.
  Rng rng(1);
  const int n = 1000000;
  double s = 0, ss = 0, s4 = 0;
  int beyond3 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.normal();
    s += z;
    ss += z * z;
    s4 += z * z * z * z;
    if (std::fabs(z) > 3.0) ++beyond3;
  }
  EXPECT_NEAR(s / n, 0.0, 6e-3);
  EXPECT_NEAR(ss / n, 1.0, 9e-3);
  EXPECT_NEAR(s4 / n, 3.0, 0.05);  // kurtosis: the tails are right
  // P(|z| > 3) = 2.70e-3: 2700 expected, Poisson sigma 52.
  EXPECT_NEAR(beyond3, 2700, 260);
}

TEST(Rng, PoissonMomentsBothRegimes) {
  Rng rng(5);
  for (double mean : {0.5, 4.0, 29.0, 31.0, 500.0}) {
    const int n = 200000;
    double s = 0, ss = 0;
    for (int i = 0; i < n; ++i) {
      const double k = static_cast<double>(rng.poisson(mean));
      s += k;
      ss += k * k;
    }
    const double m = s / n, v = ss / n - m * m;
    // Standard error of the mean sqrt(mean/n); of the variance ~ mean sqrt(2/n): 6 sigma.
    EXPECT_NEAR(m, mean, 6 * std::sqrt(mean / n)) << mean;
    EXPECT_NEAR(v, mean, 6 * mean * std::sqrt(2.0 / n) + 0.01) << mean;
  }
  EXPECT_EQ(rng.poisson(0.0), 0);
  EXPECT_EQ(rng.poisson(-1.0), 0);
}

TEST(Rng, SeedFromNameIsStable) {
  EXPECT_EQ(seed_from_name("lvm.sci.agcam.east"), seed_from_name("lvm.sci.agcam.east"));
  EXPECT_NE(seed_from_name("lvm.sci.agcam.east"), seed_from_name("lvm.sci.agcam.west"));
  EXPECT_NE(seed_from_name("x", 1), seed_from_name("x", 2));
}

}  // namespace
}  // namespace lvmagp::sim
