#include "image/badpixel.hpp"

#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>

namespace lvmagp::image {
namespace {

// Five 200x150 darks (level 100 ADU, Gaussian noise 2 ADU) sharing 20 hot pixels (+200..+5000
// ADU) and 5 dead pixels (0 ADU); dark 2 also has a cosmic ray (+3000 ADU, one frame only, which
// the median combine removes) and dark 4 a NaN pixel.
struct Darks {
  std::vector<ImageF> frames;
  std::set<std::pair<int, int>> hot, cold;
  std::pair<int, int> cosmic{50, 60}, nan_pixel{120, 30};
};
Darks make_darks() {
  Darks d;
  std::mt19937_64 rng(17);
  std::normal_distribution<double> noise(0.0, 2.0);
  std::uniform_int_distribution<int> ux(0, 199), uy(0, 149);
  std::uniform_real_distribution<double> uh(200, 5000);
  while (d.hot.size() < 20) d.hot.insert({ux(rng), uy(rng)});
  while (d.cold.size() < 5) {
    const std::pair<int, int> p{ux(rng), uy(rng)};
    if (!d.hot.count(p)) d.cold.insert(p);
  }
  std::vector<double> heat;
  for (std::size_t k = 0; k < d.hot.size(); ++k) heat.push_back(uh(rng));
  for (int f = 0; f < 5; ++f) {
    ImageF im(200, 150);
    for (int j = 0; j < 150; ++j)
      for (int i = 0; i < 200; ++i) im.at(i, j) = float(100.0 + noise(rng));
    std::size_t k = 0;
    for (const auto& [x, y] : d.hot) im.at(x, y) += float(heat[k++]);
    for (const auto& [x, y] : d.cold) im.at(x, y) = 0.0f;
    if (f == 2) im.at(d.cosmic.first, d.cosmic.second) += 3000.0f;
    if (f == 4) im.at(d.nan_pixel.first, d.nan_pixel.second) = std::nanf("");
    d.frames.push_back(std::move(im));
  }
  return d;
}

TEST(BadPixel, DefaultsAreValid) {
  EXPECT_TRUE(BadPixelOptions{}.validate().has_value());
  BadPixelOptions o;
  o.hot_sigma = 0;
  ASSERT_FALSE(o.validate().has_value());
  EXPECT_NE(o.validate().error().message.find("hot_sigma"), std::string::npos);
}

// Exactly the planted pixels are flagged: every hot, cold and NaN pixel, nothing else (the
// 5-sigma cut on ~30000 pixels of Gaussian noise has an expected 0.02 false flags; the median of
// five darks has sigma ~1.2 x 2 ADU / sqrt(5) ~ 1.1 ADU, so +200 ADU is > 100 sigma).
TEST(BadPixel, FlagsExactlyThePlantedPixels) {
  const Darks d = make_darks();
  auto m = build_bad_pixel_mask(d.frames);
  ASSERT_TRUE(m.has_value()) << m.error().brief();
  EXPECT_EQ(m->n_hot, 20);
  EXPECT_EQ(m->n_cold, 5);
  EXPECT_EQ(m->n_nonfinite, 1);
  EXPECT_NEAR(m->median_adu, 100.0, 0.1);
  for (int j = 0; j < 150; ++j)
    for (int i = 0; i < 200; ++i) {
      const bool planted =
          d.hot.count({i, j}) || d.cold.count({i, j}) || std::make_pair(i, j) == d.nan_pixel;
      ASSERT_EQ(m->mask.at(i, j) != 0, planted) << i << "," << j;
    }
  EXPECT_EQ(m->mask.at(d.cosmic.first, d.cosmic.second), 0);  // one frame only: not hot
}

// hot_adu flags pixels above median + hot_adu whatever sigma says; cold_sigma 0 disables cold.
TEST(BadPixel, AbsoluteHotLimitAndColdDisabled) {
  const Darks d = make_darks();
  BadPixelOptions o;
  o.hot_sigma = 1e6;  // sigma rule off in practice
  o.hot_adu = 1000;
  o.cold_sigma = 0;
  auto m = build_bad_pixel_mask(d.frames, o);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->n_cold, 0);
  EXPECT_GT(m->n_hot, 0);
  EXPECT_LT(m->n_hot, 20);  // only the hot pixels above +1000 ADU
}

TEST(BadPixel, BadInput) {
  EXPECT_FALSE(build_bad_pixel_mask({}).has_value());
  std::vector<ImageF> mixed{ImageF(10, 10, 1.0f), ImageF(11, 10, 1.0f)};
  auto r = build_bad_pixel_mask(mixed);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("dark 1"), std::string::npos);
  std::vector<ImageF> empty{ImageF()};
  EXPECT_FALSE(build_bad_pixel_mask(empty).has_value());
  std::vector<ImageF> nan{ImageF(5, 5, std::nanf(""))};
  EXPECT_FALSE(build_bad_pixel_mask(nan).has_value());
}

}  // namespace
}  // namespace lvmagp::image
