#include "sim/psf.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "sim/rng.hpp"

namespace lvmagp::sim {
namespace {

struct Moments {
  double flux = 0, x = 0, y = 0, rms_radius = 0;
};

// Flux, flux-weighted centroid and rms radius of everything in an image (0-based pixels).
Moments moments(const image::ImageF& img) {
  Moments m;
  double sx = 0, sy = 0, sxx = 0;
  for (int iy = 0; iy < img.height(); ++iy)
    for (int ix = 0; ix < img.width(); ++ix) {
      const double v = img.at(ix, iy);
      m.flux += v;
      sx += v * ix;
      sy += v * iy;
    }
  m.x = sx / m.flux;
  m.y = sy / m.flux;
  for (int iy = 0; iy < img.height(); ++iy)
    for (int ix = 0; ix < img.width(); ++ix) {
      const double dx = ix - m.x, dy = iy - m.y;
      sxx += img.at(ix, iy) * (dx * dx + dy * dy);
    }
  m.rms_radius = std::sqrt(sxx / m.flux);
  return m;
}

// The half-flux diameter of a star at (x, y): the diameter of the circle (of pixel centres)
// holding half the light, interpolated between pixel radii.
double half_flux_diameter(const image::ImageF& img, double x, double y) {
  std::vector<std::pair<double, double>> r_v;
  double total = 0;
  for (int iy = 0; iy < img.height(); ++iy)
    for (int ix = 0; ix < img.width(); ++ix) {
      r_v.push_back({std::hypot(ix - x, iy - y), img.at(ix, iy)});
      total += img.at(ix, iy);
    }
  std::sort(r_v.begin(), r_v.end());
  double cum = 0;
  for (const auto& [r, v] : r_v) {
    cum += v;
    if (cum >= 0.5 * total) return 2.0 * r;
  }
  return 0;
}

// Hand-derived truth, the definition of the FWHM: a focused Moffat profile falls to half its
// peak at r = FWHM / 2. Tolerance 0.5 %: the radial table is linearly interpolated.
TEST(PixelPsf, FocusedProfileHasItsFwhm) {
  for (double fwhm : {1.0, 2.0, 3.5}) {
    auto psf = PixelPsf::build({fwhm, 3.0, 0.0, 0.0});
    ASSERT_TRUE(psf) << psf.error().brief();
    EXPECT_NEAR(psf->profile(fwhm / 2) / psf->profile(0.0), 0.5, 0.005) << "FWHM " << fwhm;
    // And the profile integrates to 1 over the plane (2 pi r dr, trapezoid to the table edge;
    // the Moffat's light beyond it is < 1e-4).
    double sum = 0, dr = 0.01;
    for (double r = dr / 2; r < psf->radius_px(); r += dr)
      sum += psf->profile(r) * 2 * std::numbers::pi * r * dr;
    EXPECT_NEAR(sum, 1.0, 2e-3);
  }
}

// Stars at random sub-pixel positions: the pixels hold all the flux (< 1e-4 missing, tolerance
// 5e-4) and, for well-sampled stars (FWHM >= 2 px), the flux-weighted centroid is the position to
// < 2e-3 px (the requirement is 1e-2 px), focused and defocused. A 1 px FWHM star is undersampled:
// its pixel centroid is truly biased towards the pixel centre (pixel phase error, ~0.01 px for a
// Moffat), so there the test compares with a brute-force integration instead (below).
TEST(PixelPsf, CentroidAndFluxOfPlacedStars) {
  Rng rng(7);
  for (double fwhm : {1.0, 2.0, 4.0}) {
    for (double defocus : {0.0, 3.0, 12.0}) {
      auto psf = PixelPsf::build({fwhm, 3.0, defocus, 0.0});
      ASSERT_TRUE(psf) << psf.error().brief();
      const bool well_sampled = fwhm >= 2.0 || defocus >= 3.0;
      for (int trial = 0; trial < 5; ++trial) {
        const int size = 2 * psf->radius_px() + 21;
        image::ImageF img(size, size, 0.0f);
        const double x = size / 2 + rng.uniform() - 0.5, y = size / 2 + rng.uniform() - 0.5;
        psf->add_star(img, x, y, 1.0e5);
        const Moments m = moments(img);
        EXPECT_NEAR(m.flux, 1.0e5, 50.0) << "fwhm " << fwhm << " defocus " << defocus;
        if (!well_sampled) continue;
        EXPECT_NEAR(m.x, x, 2e-3) << "fwhm " << fwhm << " defocus " << defocus;
        EXPECT_NEAR(m.y, y, 2e-3) << "fwhm " << fwhm << " defocus " << defocus;
      }
    }
  }
}

// Independent truth for the pixel integration: the analytic Moffat (normalised, beta = 3)
// integrated over each pixel by a 64 x 64 midpoint rule. Pixel values agree to 0.5 % of the peak
// (the table is bilinearly interpolated on a grid of FWHM/16: error ~ h^2/8 P'' ~ 0.3 %) and the
// centroids to 1e-3 px, also for an undersampled 1 px FWHM star. The star's flux (1e4 e-) makes
// the stamp reach past the 31 px box, as for the reference.
TEST(PixelPsf, PixelValuesMatchBruteForceIntegration) {
  for (double fwhm : {1.0, 2.0}) {
    auto psf = PixelPsf::build({fwhm, 3.0, 0.0, 0.0});
    ASSERT_TRUE(psf);
    const double alpha = fwhm / (2 * std::sqrt(std::pow(2.0, 1.0 / 3) - 1));
    const double norm = 2.0 / (std::numbers::pi * alpha * alpha);
    const int size = 31;
    const double x = 15.23, y = 14.71;
    image::ImageF img(size, size, 0.0f), ref(size, size, 0.0f);
    psf->add_star(img, x, y, 1.0e4);
    const int n = 64;
    double peak = 0;
    for (int iy = 0; iy < size; ++iy)
      for (int ix = 0; ix < size; ++ix) {
        double sum = 0;
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) {
            const double dx = ix - 0.5 + (i + 0.5) / n - x, dy = iy - 0.5 + (j + 0.5) / n - y;
            const double q = 1 + (dx * dx + dy * dy) / (alpha * alpha);
            sum += norm / (q * q * q);
          }
        ref.at(ix, iy) = static_cast<float>(sum / (n * n));
        peak = std::max(peak, sum / (n * n));
      }
    double worst = 0;
    for (int iy = 0; iy < size; ++iy)
      for (int ix = 0; ix < size; ++ix)
        worst = std::max(worst, std::fabs(img.at(ix, iy) / 1.0e4 - ref.at(ix, iy)) / peak);
    EXPECT_LT(worst, 0.005) << "fwhm " << fwhm;
    const Moments a = moments(img), b = moments(ref);
    EXPECT_NEAR(a.x, b.x, 1e-3) << "fwhm " << fwhm;
    EXPECT_NEAR(a.y, b.y, 1e-3) << "fwhm " << fwhm;
  }
}

// Hand-derived geometry of a strongly defocused star: a uniform disc of radius a = 10 px blurred
// by 2 px seeing. Its centre has the disc's surface brightness 1 / (pi a^2) (within 2 %: the
// seeing wings spill a little light out of the disc), and its edge, where it falls to half the
// plateau, lies at r = a (within 0.3 px: the edge of a disc convolved with a symmetric blur).
TEST(PixelPsf, DefocusedStarIsAFlatDisc) {
  const double a = 10.0;
  auto psf = PixelPsf::build({2.0, 3.0, 2 * a, 0.0});
  ASSERT_TRUE(psf) << psf.error().brief();
  const double plateau = 1.0 / (std::numbers::pi * a * a);
  EXPECT_NEAR(psf->profile(0.0) / plateau, 1.0, 0.02);
  EXPECT_NEAR(psf->profile(a / 2) / plateau, 1.0, 0.02);
  double r_half = 0;
  for (double r = 0; r < 2 * a; r += 0.01)
    if (psf->profile(r) >= 0.5 * psf->profile(0.0)) r_half = r;
  EXPECT_NEAR(r_half, a, 0.3);
}

// With a central obstruction of 0.4 the pupil image is an annulus from b = 4 to a = 10 px: the
// centre is dark (well below the ring: < 20 % of the peak, since the 2 px seeing barely fills a
// hole of 8 px diameter) and the ring's peak lies between b and a.
TEST(PixelPsf, DefocusedStarWithObstructionIsADonut) {
  const double a = 10.0, eps = 0.4;
  auto psf = PixelPsf::build({2.0, 3.0, 2 * a, eps});
  ASSERT_TRUE(psf) << psf.error().brief();
  double peak = 0, r_peak = 0;
  for (double r = 0; r < 2 * a; r += 0.01)
    if (psf->profile(r) > peak) peak = psf->profile(r), r_peak = r;
  EXPECT_LT(psf->profile(0.0), 0.2 * peak);
  EXPECT_GT(r_peak, eps * a);
  EXPECT_LT(r_peak, a);
  // Surface brightness of the annulus: 1 / (pi (a^2 - b^2)), reached mid-ring within 5 %.
  const double plateau = 1.0 / (std::numbers::pi * a * a * (1 - eps * eps));
  EXPECT_NEAR(psf->profile(0.5 * (a + eps * a)) / plateau, 1.0, 0.05);
}

// Defocus only ever broadens: half-flux diameter and rms radius grow strictly with the disc.
TEST(PixelPsf, DefocusBroadensMonotonically) {
  double last_hfd = 0, last_rms = 0;
  for (double d : {0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0}) {
    auto psf = PixelPsf::build({2.0, 3.0, d, 0.0});
    ASSERT_TRUE(psf) << psf.error().brief();
    const int size = 2 * psf->radius_px() + 11;
    image::ImageF img(size, size, 0.0f);
    psf->add_star(img, size / 2 + 0.3, size / 2 - 0.2, 1e6);
    const double hfd = half_flux_diameter(img, size / 2 + 0.3, size / 2 - 0.2);
    const double rms = moments(img).rms_radius;
    EXPECT_GT(rms, last_rms) << "disc " << d;
    EXPECT_GE(hfd, last_hfd) << "disc " << d;  // HFD moves in whole-pixel-radius steps
    last_hfd = hfd;
    last_rms = rms;
  }
  EXPECT_GT(last_hfd, 10.0);  // a 16 px disc has an HFD of 16/sqrt(2) = 11.3 px
}

TEST(PixelPsf, StarsAtTheEdgeAreClippedNotLost) {
  auto psf = PixelPsf::build({2.0, 3.0, 0.0, 0.0});
  ASSERT_TRUE(psf);
  image::ImageF img(20, 20, 0.0f);
  // On the centre of the first column: the light with x > -0.5 px lands, half the star plus
  // half of the marginal within |x| < 0.5 (~0.36 for a 2 px FWHM Moffat): ~68 %.
  psf->add_star(img, 0.0, 10.0, 1000.0);
  const double sum = moments(img).flux;
  EXPECT_GT(sum, 620.0);
  EXPECT_LT(sum, 740.0);
  psf->add_star(img, -1e9, 10.0, 1000.0);  // far away: nothing, no crash
  psf->add_star(img, 1e300, 1e300, 1000.0);
  EXPECT_NEAR(moments(img).flux, sum, 1e-9);
}

TEST(PixelPsf, BadOptionsNameTheField) {
  auto bad = PixelPsf::build({0.0, 3.0, 0.0, 0.0});
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("fwhm_px"), std::string::npos);
  EXPECT_FALSE(PixelPsf::build({2.0, 1.0, 0.0, 0.0}));
  EXPECT_FALSE(PixelPsf::build({2.0, 3.0, -1.0, 0.0}));
  EXPECT_FALSE(PixelPsf::build({2.0, 3.0, 0.0, 1.0}));
  auto huge = PixelPsf::build({2.0, 3.0, 5000.0, 0.0});
  ASSERT_FALSE(huge);
  EXPECT_EQ(huge.error().code, core::ErrorCode::kOutOfRange);
}

}  // namespace
}  // namespace lvmagp::sim
