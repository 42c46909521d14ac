#include "image/daofind.hpp"

#include <algorithm>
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

// Issue 3: stars of FWHM ~1 px against the default 3 px kernel. DAOFIND's sharpness of such a star
// is ~1.25, so photutils' default sharp_hi = 1.0 removes most of them: the cut is DAOFIND's own
// semantics, not a bug of this port. Measured with photutils' DAOStarFinder (fwhm=3,
// sigma_radius=2) on the same kind of frame (25 pixel-integrated FWHM 1 px stars, flux 5000 ADU,
// sky 200): sharpness 0.98-1.41 (median 1.25), 2/25 kept at sharphi=1.0, 25/25 at sharphi=2.0
// (FWHM 1.5 px: 0.73-0.98, all kept either way). Raising sharp_hi keeps them while
// hot_pixel_ratio (0.8 of a lone hot pixel's 1/K(0,0) = 2.09, i.e. 1.67) still rejects every hot
// pixel.
TEST(Daofind, UndersampledStarsNeedSharpHiAboveOne) {
  std::mt19937_64 rng(11);
  const double sigma = 1.0 * test::kSigmaPerFwhm;
  ImageD mean(400, 400, kSky);
  std::vector<std::pair<double, double>> truth;
  std::uniform_real_distribution<double> sub(-0.5, 0.5);
  for (int k = 0; k < 25; ++k) {
    const double x = 40 + 80 * (k % 5) + sub(rng), y = 40 + 80 * (k / 5) + sub(rng);
    // flux 5000 ADU on sky 200: SNR ~ 150, far above threshold
    test::add_gaussian(mean, 5000.0, x, y, sigma);
    truth.push_back({x, y});
  }
  ImageF im = test::add_noise(mean, kGain, kReadNoise, rng);
  std::vector<std::pair<int, int>> hot;
  for (int k = 0; k < 10; ++k) {  // between the stars
    const int x = 80 + 80 * (k % 4), y = 80 + 80 * (k / 4 % 3);
    im.at(x, y) += 3000.0f;
    hot.push_back({x, y});
  }
  const auto bkg = *estimate_background(im, {});
  auto count = [&](const DetectionList& list, int* n_hot) {
    int found = 0;
    *n_hot = 0;
    for (const auto& [x, y] : truth)
      for (const auto& d : list.stars)
        if (std::hypot(d.x_px - 1 - x, d.y_px - 1 - y) < 1.5) {
          ++found;
          break;
        }
    for (const auto& [x, y] : hot)
      for (const auto& d : list.stars)
        if (std::hypot(d.x_px - 1 - x, d.y_px - 1 - y) < 1.5) ++*n_hot;
    return found;
  };
  DaofindOptions o;  // fwhm 3 px, sharp_hi 1.0 (photutils)
  int n_hot = 0;
  const auto cut = *DaofindDetector(o).detect(im, bkg);
  // photutils kept 2/25; shape_noise_sigma widens the limit by 3 sigma of the sharpness noise,
  // which lets a few more through (3 here): allow up to 5.
  EXPECT_LE(count(cut, &n_hot), 5) << "photutils' sharp_hi = 1 keeps FWHM 1 px stars?";
  EXPECT_EQ(n_hot, 0);
  EXPECT_GE(cut.n_rejected_sharp, 20);
  o.sharp_hi = 2.0;
  const auto kept = *DaofindDetector(o).detect(im, bkg);
  EXPECT_EQ(count(kept, &n_hot), 25);
  EXPECT_EQ(n_hot, 0) << "hot_pixel_ratio must still reject the hot pixels";
  std::vector<double> sharp;
  for (const auto& d : kept.stars) sharp.push_back(d.sharpness);
  std::nth_element(sharp.begin(), sharp.begin() + sharp.size() / 2, sharp.end());
  // photutils' median 1.25 on its own realisation: within 0.1
  EXPECT_NEAR(sharp[sharp.size() / 2], 1.25, 0.1);
  // A kernel of the stars' own FWHM is no way out: at sigma_radius 2 a 1 px kernel's footprint
  // is its centre pixel alone (r <= 0.85 px), which has no sharpness, so nothing is detected
  // (documented at DaofindOptions::fwhm_px).
  DaofindOptions o1;
  o1.fwhm_px = 1.0;
  EXPECT_EQ(DaofindKernel(o1).npix(), 1);
  EXPECT_EQ(DaofindDetector(o1).detect(im, bkg)->stars.size(), 0u);
}

}  // namespace
}  // namespace lvmagp::image
