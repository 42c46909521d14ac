#include "image/background.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "star_synth.hpp"

namespace lvmagp::image {
namespace {

constexpr double kGain = 5.0, kReadNoise = 5.6;

// A 640x448 frame: sky with a linear gradient (150 -> 250 ADU across x, +30 ADU across y) and
// 80 stars of SNR 10-3000, Poisson + read noise. The truth of the level is the gradient itself.
struct GradientFrame {
  ImageF image;
  double level(double ix, double iy) const {
    return 150.0 + 100.0 * ix / 639.0 + 30.0 * iy / 447.0;
  }
};
GradientFrame gradient_frame(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<test::TruthStar> truth;
  ImageD mean =
      test::make_field(640, 448, 80, 3.0, 0.0, kGain, kReadNoise, 10, 3000, 12, 8, rng, truth);
  GradientFrame f;
  for (int j = 0; j < 448; ++j)
    for (int i = 0; i < 640; ++i) mean.at(i, j) += f.level(i, j);
  f.image = test::add_noise(mean, kGain, kReadNoise, rng);
  return f;
}

TEST(Background, DefaultsAreValidAndBadOptionsNamed) {
  EXPECT_TRUE(BackgroundOptions{}.validate().has_value());
  BackgroundOptions o;
  o.filter_meshes = 2;
  ASSERT_FALSE(o.validate().has_value());
  EXPECT_NE(o.validate().error().message.find("filter_meshes"), std::string::npos);
  o = {};
  o.sample_stride = 100;  // > mesh_px / 2
  ASSERT_FALSE(o.validate().has_value());
  EXPECT_NE(o.validate().error().message.find("sample_stride"), std::string::npos);
}

// Blank sky of known level and noise: both estimators recover the level to 0.2 sigma (the mode
// 2.5 median - 1.5 mean of one 128 px mesh of 1024 samples scatters by ~0.07 sigma, and the
// corner meshes are not median-filtered) and the RMS to 5 % (SExtractor's 3-sigma clipped RMS of a
// Gaussian is 1.3 % low, and one mesh's RMS scatters by ~2 %).
TEST(Background, FlatSkyLevelAndRms) {
  std::mt19937_64 rng(11);
  const double sky = 200.0, rms = std::sqrt(sky / kGain + std::pow(kReadNoise / kGain, 2));
  const ImageF im = test::add_noise(ImageD(512, 384, sky), kGain, kReadNoise, rng);
  for (auto method : {BackgroundMethod::kMesh, BackgroundMethod::kSep}) {
    BackgroundOptions o;
    o.method = method;
    auto b = estimate_background(im, o);
    ASSERT_TRUE(b.has_value()) << b.error().brief();
    for (int y : {10, 190, 380})
      for (int x : {5, 256, 500}) {
        EXPECT_NEAR(b->level_at(x, y), sky, 0.2 * rms) << int(method) << " " << x << "," << y;
        EXPECT_NEAR(b->rms_at(x, y) / rms, 1.0, 0.05) << int(method);
      }
  }
}

// Mesh vs SEP on a frame with a gradient and stars: the built-in estimator agrees with SEP's
// (SExtractor's own code, every pixel) to 0.2 sigma in level and 5 % in RMS at every pixel of a
// grid (the mesh estimator samples every fourth pixel: ~0.07 sigma of mode scatter per mesh), and
// both follow the true gradient to 0.25 sigma away from the outer half-meshes (bilinear
// interpolation of a linear gradient is exact between mesh centres; stars bias the mode by < 0.1
// sigma).
TEST(Background, MeshAgreesWithSep) {
  const GradientFrame f = gradient_frame(5);
  BackgroundOptions om, os;
  os.method = BackgroundMethod::kSep;
  auto mesh = estimate_background(f.image, om);
  auto sep = estimate_background(f.image, os);
  ASSERT_TRUE(mesh.has_value() && sep.has_value());
  const double rms = sep->global_rms_adu();
  double worst_level = 0, worst_rms = 0;
  for (int y = 0; y < 448; y += 13)
    for (int x = 0; x < 640; x += 17) {
      worst_level = std::max(worst_level, std::abs(mesh->level_at(x, y) - sep->level_at(x, y)));
      worst_rms = std::max(worst_rms, std::abs(mesh->rms_at(x, y) / sep->rms_at(x, y) - 1.0));
      if (x >= 64 && x < 576 && y >= 64 && y < 384) {
        EXPECT_NEAR(mesh->level_at(x, y), f.level(x, y), 0.25 * rms) << x << "," << y;
        EXPECT_NEAR(sep->level_at(x, y), f.level(x, y), 0.25 * rms) << x << "," << y;
      }
    }
  EXPECT_LT(worst_level, 0.2 * rms);
  EXPECT_LT(worst_rms, 0.05);
}

// level_row (the streaming evaluator) equals level_at pixel by pixel.
TEST(Background, LevelRowMatchesLevelAt) {
  const GradientFrame f = gradient_frame(6);
  auto b = estimate_background(f.image, {});
  ASSERT_TRUE(b.has_value());
  std::vector<float> row(640);
  for (int y : {0, 31, 32, 200, 447}) {
    b->level_row(y, row.data());
    for (int x = 0; x < 640; ++x) ASSERT_NEAR(row[x], b->level_at(x, y), 1e-3) << x << "," << y;
  }
}

// A dark-subtracted frame is not integer-valued (the histogram median does not apply): the
// mesh estimator's other order-statistics path still agrees with SEP and the truth as above.
TEST(Background, MeshAgreesWithSepOnDarkSubtractedFrame) {
  GradientFrame f = gradient_frame(7);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<float> dark(10.0f, 14.0f);  // dark current, ADU
  for (float& v : f.image.pixels()) v -= dark(rng);
  BackgroundOptions os;
  os.method = BackgroundMethod::kSep;
  auto mesh = estimate_background(f.image, {});
  auto sep = estimate_background(f.image, os);
  ASSERT_TRUE(mesh.has_value() && sep.has_value());
  const double rms = sep->global_rms_adu();
  for (int y = 64; y < 384; y += 13)
    for (int x = 64; x < 576; x += 17) {
      EXPECT_NEAR(mesh->level_at(x, y), sep->level_at(x, y), 0.2 * rms) << x << "," << y;
      EXPECT_NEAR(mesh->level_at(x, y), f.level(x, y) - 12.0, 0.25 * rms) << x << "," << y;
      EXPECT_NEAR(mesh->rms_at(x, y) / sep->rms_at(x, y), 1.0, 0.05) << x << "," << y;
    }
}

// level_span gives level_at's values exactly, also for spans reaching past the frame.
TEST(Background, LevelSpanMatchesLevelAt) {
  const GradientFrame f = gradient_frame(6);
  auto b = estimate_background(f.image, {});
  ASSERT_TRUE(b.has_value());
  std::vector<double> span(700);
  for (int y : {-3, 0, 31, 200, 447, 460})
    for (int x0 : {-20, 0, 97}) {
      b->level_span(y, x0, int(span.size()), span.data());
      for (int k = 0; k < int(span.size()); ++k)
        ASSERT_EQ(span[k], b->level_at(x0 + k, y)) << x0 + k << "," << y;
    }
}

// to_float minus a scaled dark: pixel for pixel what subtracting from to_float gives (an odd
// size, so the blocked loop's tail is covered); a dark of another size gives an empty image.
TEST(Background, ToFloatMinusScaledDark) {
  std::mt19937_64 rng(9);
  std::uniform_int_distribution<int> adu(0, 65535);
  std::uniform_real_distribution<float> dk(0.0f, 300.0f);
  ImageU16 raw(37, 5);
  ImageF dark(37, 5);
  for (auto& v : raw.pixels()) v = std::uint16_t(adu(rng));
  for (auto& v : dark.pixels()) v = dk(rng);
  const double k = 2.5 / 3.0;
  const ImageF got = to_float(raw, dark, k);
  ImageF want = to_float(raw);
  for (std::size_t i = 0; i < want.size(); ++i)
    want.pixels()[i] -= static_cast<float>(k * dark.pixels()[i]);
  ASSERT_EQ(got.width(), 37);
  ASSERT_EQ(got.height(), 5);
  for (std::size_t i = 0; i < want.size(); ++i) ASSERT_EQ(got.pixels()[i], want.pixels()[i]) << i;
  EXPECT_TRUE(to_float(raw, ImageF(36, 5), k).empty());
}

// Masked and NaN pixels are ignored: a bright masked block does not raise the level.
TEST(Background, MaskAndNanIgnored) {
  std::mt19937_64 rng(12);
  ImageF im = test::add_noise(ImageD(256, 256, 100.0), kGain, kReadNoise, rng);
  Mask mask(256, 256, 0);
  for (int j = 60; j < 200; ++j)
    for (int i = 60; i < 200; ++i) {
      im.at(i, j) = 5000.0f;
      mask.at(i, j) = 1;
    }
  for (int i = 0; i < 256; ++i) im.at(i, 3) = std::nanf("");
  for (auto method : {BackgroundMethod::kMesh, BackgroundMethod::kSep}) {
    BackgroundOptions o;
    o.method = method;
    auto b = estimate_background(im, o, &mask);
    ASSERT_TRUE(b.has_value()) << b.error().brief();
    EXPECT_NEAR(b->level_at(128, 128), 100.0, 1.0) << int(method);
  }
}

TEST(Background, BadFrames) {
  EXPECT_FALSE(estimate_background(ImageF(), {}).has_value());
  EXPECT_FALSE(estimate_background(ImageF(100, 100, std::nanf("")), {}).has_value());
  Mask wrong(3, 3, 0);
  EXPECT_FALSE(estimate_background(ImageF(100, 100, 1.0f), {}, &wrong).has_value());
  Mask all(100, 100, 1);
  EXPECT_FALSE(estimate_background(ImageF(100, 100, 1.0f), {}, &all).has_value());
  // A 1x1 frame and a flat frame are valid: zero RMS, the pixel's level.
  auto one = estimate_background(ImageF(1, 1, 7.0f), {});
  ASSERT_TRUE(one.has_value());
  EXPECT_DOUBLE_EQ(one->level_at(0, 0), 7.0);
  auto flat = estimate_background(ImageF(300, 200, 42.0f), {});
  ASSERT_TRUE(flat.has_value());
  EXPECT_DOUBLE_EQ(flat->global_level_adu(), 42.0);
  EXPECT_DOUBLE_EQ(flat->global_rms_adu(), 0.0);
}

}  // namespace
}  // namespace lvmagp::image
