#include "image/measure.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "star_synth.hpp"

namespace lvmagp::image {
namespace {

constexpr double kGain = 5.0, kReadNoise = 5.6, kSky = 200.0;
constexpr double kArcsecPerPx = 1.00899;  // LVM guide camera

double sky_rms() {
  return std::sqrt(kSky / kGain + std::pow(kReadNoise / kGain, 2));
}

Detection detection_at(int ix, int iy) {
  Detection d;
  d.peak_ix = ix;
  d.peak_iy = iy;
  d.x_px = to_fits(ix);
  d.y_px = to_fits(iy);
  return d;
}

TEST(Measure, DefaultsAreValid) {
  EXPECT_TRUE(MeasureOptions{}.validate().has_value());
  MeasureOptions o;
  o.cutout_half_px = 2;
  ASSERT_FALSE(o.validate().has_value());
  EXPECT_NE(o.validate().error().message.find("cutout_half_px"), std::string::npos);
  EXPECT_EQ(MeasureOptions{}.cutout_half(), 7);  // ceil(2 x 3) + 1
}

// Moffat (beta 3) stars for seeing 1.5-4" on the LVM scale: the reported FWHM (the Moffat, which
// must win by chi2) is within 2 % of the truth, as the median over 12 noisy stars of SNR ~300
// each (the per-star scatter is ~1 %); the Gaussian fit of the same stars reads > 8 % wide.
TEST(Measure, FwhmWithinTwoPercentOnMoffatStars) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> phase(-0.5, 0.5);
  for (double seeing : {1.5, 2.0, 3.0, 4.0}) {
    const double fwhm = seeing / kArcsecPerPx;
    MeasureOptions o;
    o.fwhm_guess_px = 3.0;  // the detector's default kernel, not the truth
    o.cutout_half_px = int(std::ceil(2.5 * fwhm)) + 2;
    std::vector<double> got, gauss;
    for (int k = 0; k < 12; ++k) {
      ImageD mean(61, 61, kSky);
      test::add_moffat(mean, 60000.0, 30 + phase(rng), 30 + phase(rng), fwhm, 3.0);
      const ImageF im = test::add_noise(mean, kGain, kReadNoise, rng);
      const auto bkg = Background::constant(61, 61, kSky, sky_rms());
      const Star s = measure_star(im, bkg, nullptr, detection_at(30, 30), o);
      ASSERT_TRUE(s.measured()) << s.gaussian.message;
      EXPECT_EQ(s.model, PsfModel::kMoffat) << seeing;
      got.push_back(s.fwhm_px);
      gauss.push_back(s.gaussian.fwhm_px);
      EXPECT_NEAR(s.moffat.beta, 3.0, 0.6) << seeing;
    }
    std::sort(got.begin(), got.end());
    std::sort(gauss.begin(), gauss.end());
    const double med = 0.5 * (got[5] + got[6]), med_g = 0.5 * (gauss[5] + gauss[6]);
    EXPECT_NEAR(med / fwhm, 1.0, 0.02) << "seeing " << seeing << "\" FWHM " << fwhm << " px";
    EXPECT_GT(med_g / fwhm, 1.08) << seeing;
  }
}

// Noiseless Gaussian: HFD equals the FWHM of the pixel-convolved profile (for a Gaussian the
// half-flux radius is sigma sqrt(2 ln 2), i.e. HFD = FWHM) within 3 % (radial binning of a
// 15x15 box), the Gaussian is reported (the Moffat runs to beta's bound or loses on AIC), and
// the fit's flux and position are exact to 0.5 % / 1e-3 px.
TEST(Measure, GaussianStarHfdFluxPosition) {
  const double fwhm = 3.5, sigma = fwhm * test::kSigmaPerFwhm;
  ImageD mean(41, 41, kSky);
  test::add_gaussian(mean, 40000.0, 20.3, 19.6, sigma);
  const ImageF im = test::to_float_image(mean);
  const auto bkg = Background::constant(41, 41, kSky, sky_rms());
  MeasureOptions o;
  o.fwhm_guess_px = 3.5;
  const Star s = measure_star(im, bkg, nullptr, detection_at(20, 20), o);
  ASSERT_TRUE(s.measured());
  EXPECT_EQ(s.model, PsfModel::kGaussian);
  EXPECT_NEAR(s.x_px, to_fits(20.3), 1e-3);
  EXPECT_NEAR(s.y_px, to_fits(19.6), 1e-3);
  EXPECT_NEAR(s.flux_adu / 40000.0, 1.0, 0.005);
  const double fwhm_pix = 2.3548200450309493 * std::sqrt(sigma * sigma + 1.0 / 12);
  EXPECT_NEAR(s.hfd_px / fwhm_pix, 1.0, 0.03);
}

// Failure never throws: a star in an all-masked box, a box of pure noise, and a star at the frame
// corner (truncated box) give flagged stars with finite or NaN values, no exception.
TEST(Measure, FailuresAreFlags) {
  std::mt19937_64 rng(5);
  const ImageF noise = test::add_noise(ImageD(40, 40, kSky), kGain, kReadNoise, rng);
  const auto bkg = Background::constant(40, 40, kSky, sky_rms());
  Mask all(40, 40, 1);
  const Star masked = measure_star(noise, bkg, &all, detection_at(20, 20), {});
  EXPECT_FALSE(masked.measured());
  EXPECT_TRUE(masked.flags & kStarMasked);
  EXPECT_TRUE(std::isnan(masked.fwhm_px));
  ImageD corner(40, 40, kSky);
  test::add_gaussian(corner, 20000.0, 1.2, 1.4, 1.3);
  const Star c = measure_star(test::to_float_image(corner), bkg, nullptr, detection_at(1, 1), {});
  EXPECT_TRUE(c.flags & kStarTruncated);
  if (c.measured()) {
    EXPECT_NEAR(c.x_px, to_fits(1.2), 0.05);
  }
  MeasureOptions bad;
  bad.fwhm_guess_px = -3;
  EXPECT_FALSE(measure_star(noise, bkg, nullptr, detection_at(20, 20), bad).measured());
}

// add_moffat_fit on a Gaussian-only measurement gives the same result as measuring with both.
TEST(Measure, AddMoffatLaterEqualsBoth) {
  std::mt19937_64 rng(6);
  ImageD mean(51, 51, kSky);
  test::add_moffat(mean, 30000.0, 25.2, 24.7, 3.0, 3.0);
  const ImageF im = test::add_noise(mean, kGain, kReadNoise, rng);
  const auto bkg = Background::constant(51, 51, kSky, sky_rms());
  MeasureOptions g;
  g.fit_moffat = false;
  Star later = measure_star(im, bkg, nullptr, detection_at(25, 25), g);
  EXPECT_EQ(later.model, PsfModel::kGaussian);
  EXPECT_FALSE(later.flags & kStarMoffatTried);
  add_moffat_fit(im, bkg, nullptr, later, {});
  const Star both = measure_star(im, bkg, nullptr, detection_at(25, 25), {});
  EXPECT_TRUE(later.flags & kStarMoffatTried);
  EXPECT_EQ(later.model, PsfModel::kMoffat);
  EXPECT_DOUBLE_EQ(later.fwhm_px, both.fwhm_px);
  EXPECT_DOUBLE_EQ(later.x_px, both.x_px);
}

}  // namespace
}  // namespace lvmagp::image
