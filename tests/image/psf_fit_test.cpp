#include "image/psf_fit.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "star_synth.hpp"

namespace lvmagp::image {
namespace {

using test::kSigmaPerFwhm;

constexpr double kGain = 5.0;  // e-/ADU, LVM guide camera
constexpr double kReadNoise = 5.6;
constexpr double kSky = 200.0;  // ADU per pixel

Cutout cutout_of(const ImageF& im, int ix, int iy, int half) {
  const double rms = std::sqrt(kSky / kGain + std::pow(kReadNoise / kGain, 2));
  return make_cutout(im, Background::constant(im.width(), im.height(), kSky, rms), nullptr, ix, iy,
                     half);
}

// Noiseless pixel-integrated Gaussians: the fit recovers position to 1e-3 px and FWHM to 1 %
// (the model approximates pixel integration by adding 1/12 px^2; 1 % covers it at FWHM 1.5 px).
TEST(PsfFit, NoiselessGaussianKnownValues) {
  for (double fwhm : {1.5, 2.0, 3.0, 4.0, 6.0}) {
    ImageD im(41, 41, kSky);
    const double x0 = 20.3, y0 = 19.8;
    test::add_gaussian(im, 20000.0, x0, y0, fwhm * kSigmaPerFwhm);
    const ImageF f = test::to_float_image(im);
    const auto fit = fit_psf(cutout_of(f, 20, 20, int(std::ceil(2.5 * fwhm)) + 2),
                             PsfModel::kGaussian, {to_fits(20), to_fits(20), 3.0}, {});
    ASSERT_TRUE(fit.usable()) << fit.brief() << " " << fit.message;
    EXPECT_NEAR(fit.x_px, to_fits(x0), 1e-3) << fwhm;
    EXPECT_NEAR(fit.y_px, to_fits(y0), 1e-3) << fwhm;
    EXPECT_NEAR(fit.fwhm_px / fwhm, 1.0, 0.01) << fwhm;
    EXPECT_NEAR(fit.flux_adu / 20000.0, 1.0, 0.01) << fwhm;
    // The 1/12 px^2 pixel approximation leaves a tiny wing mismatch that the background absorbs:
    // 0.13 ADU at FWHM 1.5 px, i.e. 2e-5 of the peak; allow 0.3 ADU.
    EXPECT_NEAR(fit.background_adu, kSky, 0.3) << fwhm;
  }
}

// An elliptical Gaussian (FWHM 4 x 2.5 px, major axis at 30 deg): axes within 2 %, angle 1 deg.
TEST(PsfFit, EllipticalGaussianAxesAndAngle) {
  ImageD im(41, 41, kSky);
  test::add_elliptical_gaussian(im, 30000.0, 20.2, 20.4, 4.0 * kSigmaPerFwhm, 2.5 * kSigmaPerFwhm,
                                30.0);
  const auto fit = fit_psf(cutout_of(test::to_float_image(im), 20, 20, 10), PsfModel::kGaussian,
                           {to_fits(20), to_fits(20), 3.0}, {});
  ASSERT_TRUE(fit.usable()) << fit.message;
  EXPECT_NEAR(fit.fwhm_major_px / 4.0, 1.0, 0.02);
  EXPECT_NEAR(fit.fwhm_minor_px / 2.5, 1.0, 0.02);
  EXPECT_NEAR(fit.angle_deg, 30.0, 1.0);
}

// A beta = 3 Moffat: the Moffat fit reads FWHM within 2 % and beta within 5 %; a Gaussian fit of
// the same star reads it wider (the 10-12 % bias the issue quotes, here checked as > 5 %).
TEST(PsfFit, MoffatReadsMoffatAndGaussianIsBiased) {
  for (double fwhm : {2.0, 3.0, 4.0}) {
    ImageD im(61, 61, kSky);
    test::add_moffat(im, 50000.0, 30.3, 29.6, fwhm, 3.0);
    const ImageF f = test::to_float_image(im);
    const Cutout c = cutout_of(f, 30, 30, int(std::ceil(3 * fwhm)) + 2);
    const auto m = fit_psf(c, PsfModel::kMoffat, {to_fits(30), to_fits(30), 3.0}, {});
    const auto g = fit_psf(c, PsfModel::kGaussian, {to_fits(30), to_fits(30), 3.0}, {});
    ASSERT_TRUE(m.usable()) << m.message;
    ASSERT_TRUE(g.usable()) << g.message;
    EXPECT_NEAR(m.fwhm_px / fwhm, 1.0, 0.02) << fwhm;
    EXPECT_NEAR(m.beta / 3.0, 1.0, 0.05) << fwhm;
    EXPECT_NEAR(m.x_px, to_fits(30.3), 2e-3);
    EXPECT_GT(g.fwhm_px / fwhm, 1.05) << fwhm;
    EXPECT_LT(m.chi2, g.chi2);
  }
}

// Cramer-Rao: RMS centroid error over seeded noise realisations within 1.15x the bound of
// test::gaussian_crb (pixel-integrated Gaussian, Poisson + read noise, free x, y, flux, sky,
// sigma), for SNR 20, 100, 1000 (SNR = flux / its own Cramer-Rao error). 300 realisations give
// the RMS to ~3 % (1/sqrt(2 * 600) over x and y).
TEST(PsfFit, CentroidWithinCramerRaoBound) {
  const double fwhm = 3.0, sigma = fwhm * kSigmaPerFwhm;
  const int half = 6, n_real = 300;
  std::mt19937_64 rng(20240601);
  std::uniform_real_distribution<double> phase(-0.5, 0.5);
  for (double snr : {20.0, 100.0, 1000.0}) {
    // Flux for this SNR (bisection on the flux Cramer-Rao error).
    double lo = 1, hi = 1e9;
    for (int it = 0; it < 100; ++it) {
      const double mid = std::sqrt(lo * hi);
      const auto crb = test::gaussian_crb(mid, 20, 20, sigma, kSky, kGain, kReadNoise, half);
      (mid / crb[2] < snr ? lo : hi) = mid;
    }
    const double flux = lo;
    double se = 0, crb2 = 0;
    int used = 0;
    for (int r = 0; r < n_real; ++r) {
      const double x0 = 20 + phase(rng), y0 = 20 + phase(rng);
      ImageD im(41, 41, kSky);
      test::add_gaussian(im, flux, x0, y0, sigma);
      const ImageF f = test::add_noise(im, kGain, kReadNoise, rng);
      const auto fit = fit_psf(cutout_of(f, 20, 20, half), PsfModel::kGaussian,
                               {to_fits(20), to_fits(20), fwhm}, {});
      if (!fit.usable()) continue;
      ++used;
      se += std::pow(fit.x_px - to_fits(x0), 2) + std::pow(fit.y_px - to_fits(y0), 2);
      const auto crb = test::gaussian_crb(flux, x0, y0, sigma, kSky, kGain, kReadNoise, half);
      crb2 += crb[0] * crb[0] + crb[1] * crb[1];
    }
    EXPECT_GE(used, n_real * 99 / 100) << snr;
    const double ratio = std::sqrt(se / crb2);
    EXPECT_LT(ratio, 1.15) << "SNR " << snr;
    EXPECT_GT(ratio, 0.85) << "SNR " << snr;  // an RMS far below the bound means a broken test
    std::printf("SNR %6.0f: flux %.0f ADU, centroid RMS / CRB = %.3f\n", snr, flux, ratio);
  }
}

// Bad input: empty cutout, all masked, all-NaN data, invalid options: a failed status, no throw.
TEST(PsfFit, BadInputFailsCleanly) {
  EXPECT_EQ(fit_psf(Cutout{}, PsfModel::kGaussian, {}, {}).status, FitStatus::kFailed);
  ImageF flat(11, 11, 100.0f);
  Cutout c = cutout_of(flat, 5, 5, 5);
  std::fill(c.good.begin(), c.good.end(), 0);
  EXPECT_EQ(fit_psf(c, PsfModel::kMoffat, {6, 6, 3}, {}).status, FitStatus::kFailed);
  ImageF nan(11, 11, std::nanf(""));
  EXPECT_EQ(fit_psf(cutout_of(nan, 5, 5, 5), PsfModel::kGaussian, {6, 6, 3}, {}).status,
            FitStatus::kFailed);
  PsfFitOptions o;
  o.gain_e_per_adu = -1;
  const auto bad = fit_psf(cutout_of(flat, 5, 5, 5), PsfModel::kGaussian, {6, 6, 3}, o);
  EXPECT_EQ(bad.status, FitStatus::kFailed);
  EXPECT_NE(bad.message.find("gain_e_per_adu"), std::string::npos);
  // A flat frame has no star: the fit must not claim a converged, finite-width star.
  const auto f = fit_psf(cutout_of(flat, 5, 5, 5), PsfModel::kGaussian, {6, 6, 3}, {});
  EXPECT_NE(f.status, FitStatus::kConverged) << f.brief();
  EXPECT_TRUE(PsfFitOptions{}.validate().has_value());
}

}  // namespace
}  // namespace lvmagp::image
