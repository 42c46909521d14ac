#include "image/daofind.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "image/select.hpp"
#include "star_synth.hpp"

namespace lvmagp::image {
namespace {

constexpr double kGain = 5.0, kReadNoise = 5.6, kSky = 200.0;

double sky_rms() {
  return std::sqrt(kSky / kGain + std::pow(kReadNoise / kGain, 2));
}

// Matches detections to truth within radius px; returns the number of matched truth stars with
// SNR > snr_min, the number of such stars, and the detections matching no truth star.
struct Match {
  int found = 0, total = 0, spurious = 0, detections = 0;
};
Match match(const std::vector<test::TruthStar>& truth, const std::vector<Detection>& det,
            double snr_min, double radius) {
  Match m;
  m.detections = int(det.size());
  for (const auto& t : truth) {
    if (t.snr <= snr_min) continue;
    ++m.total;
    for (const auto& d : det)
      if (std::hypot(d.x_px - to_fits(t.x0), d.y_px - to_fits(t.y0)) < radius) {
        ++m.found;
        break;
      }
  }
  for (const auto& d : det) {
    bool any = false;
    for (const auto& t : truth)
      any |= std::hypot(d.x_px - to_fits(t.x0), d.y_px - to_fits(t.y0)) < radius;
    m.spurious += any ? 0 : 1;
  }
  return m;
}

TEST(Daofind, DefaultsAreValid) {
  EXPECT_TRUE(DaofindOptions{}.validate().has_value());
  DaofindOptions o;
  o.fwhm_px = -1;
  ASSERT_FALSE(o.validate().has_value());
  EXPECT_NE(o.validate().error().message.find("fwhm_px"), std::string::npos);
}

// photutils kernel: footprint within 1.5 sigma, zero sum, and the convolution of a point-sampled
// Gaussian of the kernel's FWHM with amplitude A on a flat background gives exactly A.
TEST(Daofind, KernelIsAmplitudeEstimator) {
  for (double fwhm : {2.0, 3.0, 4.5}) {
    DaofindOptions o;
    o.fwhm_px = fwhm;
    const DaofindKernel k(o);
    double sum = 0;
    for (int j = -k.half_size(); j <= k.half_size(); ++j)
      for (int i = -k.half_size(); i <= k.half_size(); ++i) sum += k.weight(i, j);
    EXPECT_NEAR(sum, 0.0, 1e-12);
    const double s = fwhm * test::kSigmaPerFwhm;
    ImageF im(41, 41, 100.0f);
    for (int j = 0; j < 41; ++j)
      for (int i = 0; i < 41; ++i)
        im.at(i, j) +=
            float(500.0 * std::exp(-((i - 20) * (i - 20) + (j - 20) * (j - 20)) / (2 * s * s)));
    const auto bkg = Background::constant(41, 41, 100.0, 2.0);
    Detection d;
    ASSERT_TRUE(k.measure(im, bkg, nullptr, 20, 20, d));
    EXPECT_NEAR(d.snr * 2.0 * k.relerr(), 500.0, 0.01) << fwhm;
    EXPECT_NEAR(d.x_px, 21.0, 1e-6);
    EXPECT_NEAR(d.roundness1, 0.0, 1e-6);
    EXPECT_NEAR(d.roundness2, 0.0, 1e-6);
    EXPECT_GT(d.sharpness, 0.2);
    EXPECT_LT(d.sharpness, 1.0);
  }
}

// Uncrowded field: completeness >= 99 % for SNR > 10, < 1 % spurious, over 4 seeded frames of
// 60 stars (SNR 8-2000, FWHM 3 px) with 30 hot pixels each that must never be reported.
TEST(Daofind, CompletenessSpuriousAndHotPixels) {
  std::mt19937_64 rng(7);
  int found = 0, total = 0, spurious = 0, detections = 0, hot_reported = 0;
  for (int frame = 0; frame < 4; ++frame) {
    std::vector<test::TruthStar> truth;
    ImageD mean =
        test::make_field(600, 500, 60, 3.0, kSky, kGain, kReadNoise, 8, 2000, 15, 12, rng, truth);
    ImageF im = test::add_noise(mean, kGain, kReadNoise, rng);
    std::uniform_int_distribution<int> ux(10, 589), uy(10, 489);
    std::uniform_real_distribution<double> uh(100, 30000);
    std::vector<std::pair<int, int>> hot;
    while (hot.size() < 30) {
      const int x = ux(rng), y = uy(rng);
      bool far = true;
      for (const auto& t : truth) far &= std::hypot(t.x0 - x, t.y0 - y) > 8;
      if (!far) continue;
      im.at(x, y) += float(uh(rng));
      hot.emplace_back(x, y);
    }
    auto bkg = estimate_background(im, {});
    ASSERT_TRUE(bkg.has_value());
    auto det = DaofindDetector({}).detect(im, *bkg);
    ASSERT_TRUE(det.has_value()) << det.error().brief();
    const Match m = match(truth, det->stars, 10.0, 1.5);
    found += m.found;
    total += m.total;
    spurious += m.spurious;
    detections += m.detections;
    for (const auto& [x, y] : hot)
      for (const auto& d : det->stars)
        hot_reported += std::hypot(d.x_px - to_fits(x), d.y_px - to_fits(y)) < 2;
  }
  EXPECT_GE(found, 0.99 * total) << found << " of " << total;
  EXPECT_LT(spurious, 0.01 * detections) << spurious << " of " << detections;
  EXPECT_EQ(hot_reported, 0);
}

// Masked pixels contribute nothing: a star under a mask covering its core is not found.
TEST(Daofind, MaskedStarIsNotDetected) {
  ImageD mean(101, 101, kSky);
  test::add_gaussian(mean, 20000, 50, 50, 3.0 * test::kSigmaPerFwhm);
  std::mt19937_64 rng(3);
  const ImageF im = test::add_noise(mean, kGain, kReadNoise, rng);
  const auto bkg = Background::constant(101, 101, kSky, sky_rms());
  auto det = DaofindDetector({}).detect(im, bkg);
  ASSERT_TRUE(det.has_value());
  ASSERT_EQ(det->stars.size(), 1u);
  Mask mask(101, 101, 0);
  for (int j = 44; j <= 56; ++j)
    for (int i = 44; i <= 56; ++i) mask.at(i, j) = 1;
  det = DaofindDetector({}).detect(im, bkg, &mask);
  ASSERT_TRUE(det.has_value());
  EXPECT_TRUE(det->stars.empty());
}

// Bad input through the whole chain, both detectors: a clear result or an error, never a crash.
TEST(Daofind, BadFramesGiveClearResults) {
  for (DetectorKind kind : {DetectorKind::kDaofind, DetectorKind::kSep}) {
    FindStarsOptions o;
    o.detector = kind;
    EXPECT_FALSE(find_stars(ImageF(), o).has_value());                       // empty
    EXPECT_FALSE(find_stars(ImageF(50, 40, std::nanf("")), o).has_value());  // NaN-filled
    auto zero = find_stars(ImageF(200, 100, 0.0f), o);                       // all zero
    ASSERT_TRUE(zero.has_value());
    EXPECT_EQ(zero->n_detected, 0);
    auto sat = find_stars(ImageF(200, 100, 65535.0f), o);  // all saturated
    ASSERT_TRUE(sat.has_value());
    EXPECT_EQ(sat->n_detected, 0);
    auto one = find_stars(ImageF(1, 1, 10.0f), o);  // 1x1
    ASSERT_TRUE(one.has_value());
    EXPECT_EQ(one->n_detected, 0);
    Mask wrong(3, 3, 0);
    EXPECT_FALSE(find_stars(ImageF(200, 100, 0.0f), o, &wrong).has_value());  // mask size
    o.max_measured = 0;
    auto bad = find_stars(ImageF(200, 100, 0.0f), o);
    ASSERT_FALSE(bad.has_value());
    EXPECT_NE(bad.error().message.find("max_measured"), std::string::npos);
  }
  const auto bkg = Background::constant(10, 10, 0, 1);
  EXPECT_FALSE(DaofindDetector({}).detect(ImageF(20, 20, 0.0f), bkg).has_value());  // size mismatch
}

}  // namespace
}  // namespace lvmagp::image
