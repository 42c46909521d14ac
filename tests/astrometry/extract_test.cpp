// astrometry::extract_stars on a hand-made frame: Gaussian stars of 1.1 px FWHM (1.1" seeing,
// narrower than DAOFIND's 3 px kernel) and lone hot pixels on a flat, noisy sky. Truth: the
// positions the test drew (0-based pixel ix -> FITS ix + 1).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "astrometry/extract.hpp"

namespace lvmagp::astrometry {
namespace {

struct Drawn {
  double x_fits, y_fits;
};

image::ImageF frame(const std::vector<Drawn>& stars, const std::vector<Drawn>& hot) {
  image::ImageF im(400, 300, 0.0f);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 10.0);
  for (int y = 0; y < im.height(); ++y)
    for (int x = 0; x < im.width(); ++x) im.at(x, y) = static_cast<float>(1000.0 + noise(rng));
  const double sigma = 1.1 / 2.3548;
  for (const auto& s : stars)  // 20000 ADU total, pixel-centre sampled (fine for the test)
    for (int y = 0; y < im.height(); ++y)
      for (int x = 0; x < im.width(); ++x) {
        const double dx = x + 1 - s.x_fits, dy = y + 1 - s.y_fits;
        if (dx * dx + dy * dy > 64) continue;
        im.at(x, y) += static_cast<float>(20000.0 / (2 * M_PI * sigma * sigma) *
                                          std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma)));
      }
  for (const auto& h : hot)
    im.at(static_cast<int>(h.x_fits) - 1, static_cast<int>(h.y_fits) - 1) += 8000.0f;
  return im;
}

TEST(ExtractStars, KeepsStarsNarrowerThanTheKernelDropsHotPixels) {
  const std::vector<Drawn> stars = {
      {50.3, 60.6}, {120.8, 200.2}, {300.5, 100.5}, {350.1, 250.9}, {200.4, 150.3}};
  const std::vector<Drawn> hot = {{80, 250}, {250, 40}, {330, 180}};
  auto r = extract_stars(frame(stars, hot));
  ASSERT_TRUE(r) << r.error().brief();
  ASSERT_EQ(r->size(), stars.size());
  for (const auto& s : stars) {
    int found = 0;
    for (const auto& d : *r)
      if (std::hypot(d.x_px - s.x_fits, d.y_px - s.y_fits) < 0.5) ++found;  // DAOFIND ~0.1-0.3 px
    EXPECT_EQ(found, 1) << "star at " << s.x_fits << ", " << s.y_fits;
  }
  for (const auto& d : *r) EXPECT_GT(d.flux, 0.0);
  // image/'s DAOFIND defaults (photutils sharp_hi 1.0) lose these stars: the reason for the
  // sharpness ceiling being lifted.
  ExtractOptions photutils;
  photutils.daofind = image::DaofindOptions{};
  auto p = extract_stars(frame(stars, hot), photutils);
  ASSERT_TRUE(p) << p.error().brief();
  EXPECT_LT(p->size(), stars.size());
}

TEST(ExtractStars, EmptySkyIsAnEmptyList) {
  auto r = extract_stars(frame({}, {}));
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_TRUE(r->empty());
}

TEST(ExtractStars, BadOptionsNameTheField) {
  ExtractOptions o;
  o.daofind.fwhm_px = -1.0;
  auto r = extract_stars(frame({}, {}), o);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("fwhm_px"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace lvmagp::astrometry
