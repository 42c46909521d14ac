// Star detection, measurement and selection (image/) on frames of the sky renderer (sim/), whose
// truth table gives every star's position and flux: the acceptance tests of issue 3.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "astrometry/catalog.hpp"
#include "image/background.hpp"
#include "image/badpixel.hpp"
#include "image/select.hpp"
#include "rendered_field.hpp"
#include "sim/renderer.hpp"

namespace lvmagp::sim {
namespace {

using image::DetectorKind;
using image::FindStarsOptions;
using image::ImageF;
using namespace rendered;

constexpr DetectorKind kDetectors[] = {DetectorKind::kDaofind, DetectorKind::kSep};

RenderedFrame render_or_die(const Renderer& r, const astrometry::Catalog& cat, const Pointing& p,
                            const RenderOptions& o, std::uint64_t seed) {
  Rng rng(seed);
  auto frame = r.render(cat, p, o, std::nullopt, rng);
  EXPECT_TRUE(frame) << (frame ? "" : frame.error().brief());
  return frame ? std::move(*frame) : RenderedFrame{};
}

core::Result<image::DetectionList> detect(const ImageF& im, DetectorKind kind, double fwhm_px,
                                          const image::Mask* mask = nullptr,
                                          image::DaofindOptions shape = {}) {
  auto bkg = image::estimate_background(im, {}, mask);
  if (!bkg) return tl::unexpected(bkg.error());
  shape.fwhm_px = fwhm_px;
  if (kind == DetectorKind::kDaofind) return image::DaofindDetector(shape).detect(im, *bkg, mask);
  image::SepOptions sep;
  sep.shape = shape;
  return image::SepDetector(sep).detect(im, *bkg, mask);
}

FindStarsOptions find_options(DetectorKind kind, double fwhm_px) {
  FindStarsOptions o;
  o.detector = kind;
  o.daofind.fwhm_px = fwhm_px;
  o.sep.shape.fwhm_px = fwhm_px;
  o.measure.fwhm_guess_px = fwhm_px;
  return o;
}

// An uncrowded field: a 16 x 10 grid (~95 px apart, far beyond 5 FWHM) of stars at irregular
// sub-pixel positions whose PSF-fit SNR runs log-uniformly from 4 to 2000.
struct GridField {
  std::vector<astrometry::CatalogStar> stars;
};
GridField grid_field(const CameraModel& cam, const PixelPsf& psf, double background_e,
                     double exposure_s, double snr_lo, double snr_hi, int nx, int ny,
                     double phase) {
  const auto wcs = field_wcs(cam);
  GridField f;
  const int n = nx * ny;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int k = j * nx + i;
      const double x =
          60.0 + i * (cam.width_px - 120.0) / (nx - 1) + std::fmod(0.37 * k + phase, 1.0);
      const double y =
          60.0 + j * (cam.height_px - 120.0) / (ny - 1) + std::fmod(0.61 * k + phase, 1.0);
      // shuffle SNR over the grid (k * 37 mod n) so faint and bright stars mix across the frame
      const double u = double((k * 37) % n) / (n - 1);
      const double snr = snr_lo * std::pow(snr_hi / snr_lo, u);
      const double flux = flux_for_snr(psf, snr, background_e, cam.read_noise_e);
      f.stars.push_back(star_at(wcs, k + 1, x, y, mag_for_flux(cam, flux, exposure_s)));
    }
  return f;
}

// Completeness >= 99 % for truth SNR > 10 and < 1 % spurious detections, both detectors, two
// seeings and four noise seeds (the renderer's hot pixels included: they count as spurious). Both
// are rates, so they are checked over the 8 frames (1088 stars of SNR > 10, ~1200 detections per
// detector; measured: DAOFIND 1085 found, 3 spurious of 1196; SEP 1082, 0 of 1147). Per frame, 1 %
// is 1.4 stars and 1.5 detections, which a Poisson count of mean ~0.5 exceeds in one frame in
// ten. Each frame must still reach 97 % (at most 4 misses) and fewer than 3 % spurious, so no
// single frame hides a failure.
TEST(DetectOnRendered, CompletenessAndSpuriousOnAnUncrowdedField) {
  const CameraModel cam;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  struct Totals {
    int bright = 0, found = 0, spurious = 0, detections = 0;
  } totals[2];
  for (double seeing : {2.5, 3.0}) {
    RenderOptions opt;
    opt.mag_limit = 30.0;  // the placed stars go fainter than the survey's G 17
    opt.seeing_fwhm_arcsec = seeing;
    const auto psf = renderer->psf_for(opt);
    ASSERT_TRUE(psf);
    const double fwhm_px = psf->options().fwhm_px;
    // background electrons: sky + dark (the renderer's own figure, from a probe render)
    const ListCatalog empty({});
    const double bkg_e = render_or_die(*renderer, empty, pointing(), opt, 1).background_e;
    for (std::uint64_t seed : {11u, 12u, 13u, 14u}) {
      const auto field =
          grid_field(cam, *psf, bkg_e, opt.exposure_s, 4.0, 2000.0, 16, 10, 0.1 * double(seed));
      const ListCatalog catalog(field.stars);
      const RenderedFrame frame = render_or_die(*renderer, catalog, pointing(), opt, seed);
      ASSERT_EQ(frame.truth.size(), field.stars.size());
      const ImageF im = image::to_float(frame.image);
      for (DetectorKind kind : kDetectors) {
        auto det = detect(im, kind, fwhm_px);
        ASSERT_TRUE(det) << det.error().brief();
        const auto& stars = det->stars;
        Totals& total = totals[kind == DetectorKind::kDaofind ? 0 : 1];
        auto dx = [](const image::Detection& d) { return d.x_px; };
        auto dy = [](const image::Detection& d) { return d.y_px; };
        auto tx = [](const TruthStar& t) { return t.x_px; };
        auto ty = [](const TruthStar& t) { return t.y_px; };
        int n_bright = 0, n_found = 0, n_spurious = 0;
        for (const TruthStar& t : frame.truth) {
          if (psf_snr(*psf, t.flux_e, bkg_e, cam.read_noise_e) <= 10.0) continue;
          ++n_bright;
          // matched: a detection within 1 px (or half a FWHM) of the true centre
          const bool found =
              nearest(stars, dx, dy, t.x_px, t.y_px, std::max(1.0, 0.5 * fwhm_px)) >= 0;
          n_found += found;
          if (!found) {
            const int k = nearest(stars, dx, dy, t.x_px, t.y_px, 5.0 * fwhm_px);
            std::printf("%s missed star (%.2f, %.2f) SNR %.1f, flux %.0f e-%s\n",
                        std::string(image::to_string(kind)).c_str(), t.x_px, t.y_px,
                        psf_snr(*psf, t.flux_e, bkg_e, cam.read_noise_e), t.flux_e,
                        k < 0 ? "" : ", a detection nearby");
          }
        }
        for (const auto& d : stars)
          n_spurious += nearest(frame.truth, tx, ty, d.x_px, d.y_px, std::max(1.5, fwhm_px)) < 0;
        const std::string what = std::string(image::to_string(kind)) + " seeing " +
                                 std::to_string(seeing) + " seed " + std::to_string(seed);
        ASSERT_GT(n_bright, 100) << what;
        EXPECT_GE(n_found, 0.97 * n_bright) << what << ": " << n_found << " of " << n_bright;
        EXPECT_LT(n_spurious, 0.03 * double(stars.size()))
            << what << ": " << n_spurious << " of " << stars.size();
        total.bright += n_bright;
        total.found += n_found;
        total.spurious += n_spurious;
        total.detections += int(stars.size());
      }
    }
  }
  for (DetectorKind kind : kDetectors) {
    const Totals& t = totals[kind == DetectorKind::kDaofind ? 0 : 1];
    std::printf("%s: %d of %d stars of SNR > 10 found, %d spurious of %d detections\n",
                std::string(image::to_string(kind)).c_str(), t.found, t.bright, t.spurious,
                t.detections);
    EXPECT_GE(t.found, 0.99 * t.bright) << image::to_string(kind);
    EXPECT_LT(t.spurious, 0.01 * t.detections) << image::to_string(kind);
  }
}

// FWHM recovered within 2 % for Moffat (beta 3) seeing of 1.5-4": the frame FWHM and every
// selected star's, started from a guess 20 % off (the reported FWHM comes from the Moffat model).
TEST(DetectOnRendered, FwhmWithinTwoPercentForSeeing1p5To4) {
  const CameraModel cam;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  for (double seeing : {1.5, 2.0, 3.0, 4.0}) {
    RenderOptions opt;
    opt.mag_limit = 30.0;  // the placed stars go fainter than the survey's G 17
    opt.seeing_fwhm_arcsec = seeing;
    const auto psf = renderer->psf_for(opt);
    ASSERT_TRUE(psf);
    const double truth_fwhm = psf->options().fwhm_px;
    const ListCatalog empty({});
    const double bkg_e = render_or_die(*renderer, empty, pointing(), opt, 1).background_e;
    // 8 x 5 isolated stars of SNR 150-600, their peaks below the 60000 ADU cut
    const auto field = grid_field(cam, *psf, bkg_e, opt.exposure_s, 150.0, 600.0, 8, 5, 0.3);
    const ListCatalog catalog(field.stars);
    const RenderedFrame frame = render_or_die(*renderer, catalog, pointing(), opt, 21);
    const ImageF im = image::to_float(frame.image);
    for (DetectorKind kind : kDetectors) {
      auto o = find_options(kind, 1.2 * truth_fwhm);
      auto list = image::find_stars(im, o);
      ASSERT_TRUE(list) << list.error().brief();
      const auto& sel = list->selection;
      ASSERT_EQ(sel.selected.size(), 3u) << list->brief();
      EXPECT_NEAR(sel.frame_fwhm_px / truth_fwhm, 1.0, 0.02)
          << image::to_string(kind) << " seeing " << seeing << ": " << list->brief();
      for (int k : sel.selected) {
        const auto& s = list->stars[k];
        EXPECT_EQ(s.model, image::PsfModel::kMoffat)
            << seeing << ": Gaussian " << s.gaussian.brief() << "; Moffat " << s.moffat.brief();
        EXPECT_NEAR(s.fwhm_px / truth_fwhm, 1.0, 0.02) << seeing << " star at " << s.x_px;
      }
    }
  }
}

// ICRS direction of Galactic (l, b), degrees (IAU 1958 pole and node, J2000: Hipparcos vol. 1
// §1.5.3), written out here so the test does not lean on the library under test.
core::SkyPosition galactic_to_icrs(double l_deg, double b_deg) {
  constexpr double k = std::numbers::pi / 180.0;
  const double ra_p = 192.85948 * k, dec_p = 27.12825 * k, l_ncp = 122.93192 * k;
  const double l = l_deg * k, b = b_deg * k;
  const double sd =
      std::sin(dec_p) * std::sin(b) + std::cos(dec_p) * std::cos(b) * std::cos(l_ncp - l);
  const double dec = std::asin(sd);
  const double y = std::cos(b) * std::sin(l_ncp - l);
  const double x =
      std::cos(dec_p) * std::sin(b) - std::sin(dec_p) * std::cos(b) * std::cos(l_ncp - l);
  double ra = ra_p + std::atan2(y, x);
  ra = std::fmod(ra + 4 * std::numbers::pi, 2 * std::numbers::pi);
  return {core::Angle::from_rad(ra), core::Angle::from_rad(dec)};
}

// Crowded low-latitude fields of the default sky (Tycho-2 + synthetic to G 17, ~2000 stars per
// frame at b = 2 deg): no star the isolation rule lets through has a truth neighbour within
// 5 FWHM brighter than 1 % of its own flux. The best 10 per frame are selected (the paper's 3,
// widened so the rule meets more cases).
// A neighbour counts when it is one the issue requires the detectors to find (PSF SNR > 10, the
// completeness definition: a 1 % neighbour of a 30000 e- star has ~300 e-, SNR ~7, below any
// 5 sigma detection; two such, 270-338 e- at 10-11.5 px, read only 2.5-3.3 sigma in the blend
// test's residual on this noise realisation) and is a separate image, at least 0.5 FWHM away
// (a 2.7 % companion at 1.1 px = 0.44 FWHM makes one round image with its star, its centroid pulled
// by 0.03 px; no detector separates it). Without the blend test (SelectOptions::blend_sigma = 0)
// this fails: 9 counted neighbours of 1.5-2.7 % at 4.6-9.1 px beside 6 selected stars.
TEST(DetectOnRendered, IsolationRuleOnACrowdedLowLatitudeField) {
  auto catalog = astrometry::simulated_sky(astrometry::CatalogOptions{});
  ASSERT_TRUE(catalog) << catalog.error().brief();
  const CameraModel cam;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions opt;
  opt.seeing_fwhm_arcsec = 2.5;
  const auto psf = renderer->psf_for(opt);
  ASSERT_TRUE(psf);
  const double truth_fwhm = psf->options().fwhm_px;
  int n_selected = 0, n_violations = 0, n_undetectable = 0;
  for (double l_deg : {300.0, 330.0, 20.0}) {
    const Pointing p{galactic_to_icrs(l_deg, 2.0), core::Angle::from_deg(30.0), 1};
    const RenderedFrame frame = render_or_die(*renderer, *catalog->catalog, p, opt, 31);
    ASSERT_GT(frame.truth.size(), 1000u) << "not a crowded field at l = " << l_deg;
    const ImageF im = image::to_float(frame.image);
    for (DetectorKind kind : kDetectors) {
      auto o = find_options(kind, truth_fwhm);
      o.select.n_best = 10;
      o.max_measured = 40;
      auto list = image::find_stars(im, o);
      ASSERT_TRUE(list) << list.error().brief();
      auto tx = [](const TruthStar& t) { return t.x_px; };
      auto ty = [](const TruthStar& t) { return t.y_px; };
      for (int k : list->selection.selected) {
        const auto& s = list->stars[k];
        ++n_selected;
        const int m = nearest(frame.truth, tx, ty, s.x_px, s.y_px, 1.0);
        ASSERT_GE(m, 0) << "selected star at " << s.x_px << ", " << s.y_px << " is no truth star";
        const TruthStar& t = frame.truth[m];
        const double radius = 5.0 * truth_fwhm;
        for (const TruthStar& u : frame.truth) {
          const double sep = std::hypot(u.x_px - t.x_px, u.y_px - t.y_px);
          if (&u == &t || sep > radius) continue;
          if (u.flux_e <= 0.01 * t.flux_e) continue;
          if (sep < 0.5 * truth_fwhm ||
              psf_snr(*psf, u.flux_e, frame.background_e, cam.read_noise_e) <= 10.0) {
            ++n_undetectable;
            continue;
          }
          {
            ++n_violations;
            ADD_FAILURE() << image::to_string(kind) << " l " << l_deg << ": selected star at ("
                          << t.x_px << ", " << t.y_px << ") flux " << t.flux_e << " e- (blend_snr "
                          << s.blend_snr << ", fwhm " << list->selection.frame_fwhm_px
                          << ") has a neighbour at " << std::hypot(u.x_px - t.x_px, u.y_px - t.y_px)
                          << " px of flux " << u.flux_e << " e-";
          }
        }
      }
    }
  }
  std::printf("%d selected, %d neighbours not counted (SNR <= 10 or within 0.5 FWHM)\n", n_selected,
              n_undetectable);
  EXPECT_GE(n_selected, 40);  // the test met the rule, not an empty selection
  EXPECT_EQ(n_violations, 0);
}

// Cramer-Rao bound on the centroid of one star (the bound this test and psf_fit.hpp state):
// parameters theta = (x0, y0, F, B), pixel means mu_i = B + F p(x_i - x0, y_i - y0) in ADU with p
// the renderer's pixel-integrated PSF (its shape known), var_i = (g mu_i^e + r^2) / g^2 + 1/12
// (Poisson + read noise, plus the renderer's ADU rounding), Fisher F_kl = sum_i d_k mu_i d_l mu_i
// / var_i over the fit box, and var(x0) >= [F^-1]_00. Returns (sigma_x, sigma_y) in px. Knowing
// the shape makes the bound lower (stricter) than for the fit, which also fits the FWHM.
std::pair<double, double> centroid_crb(const PixelPsf& psf, double x0, double y0, double flux_e,
                                       double background_e, const CameraModel& cam, int cx, int cy,
                                       int half) {
  const double g = cam.gain_e_per_adu, r2 = cam.read_noise_e * cam.read_noise_e;
  const double h = 1.0 / 16;  // the renderer interpolates its 1/8 px table linearly
  Eigen::Matrix4d fisher = Eigen::Matrix4d::Zero();
  for (int iy = cy - half; iy <= cy + half; ++iy)
    for (int ix = cx - half; ix <= cx + half; ++ix) {
      const double du = ix - x0, dv = iy - y0;  // 0-based pixel centre minus star
      const double p = psf.pixel_fraction(du, dv);
      const double mu_e = flux_e * p + background_e;
      const double var = (mu_e + r2) / (g * g) + 1.0 / 12.0;
      Eigen::Vector4d d;
      d[0] =
          -flux_e / g * (psf.pixel_fraction(du + h, dv) - psf.pixel_fraction(du - h, dv)) / (2 * h);
      d[1] =
          -flux_e / g * (psf.pixel_fraction(du, dv + h) - psf.pixel_fraction(du, dv - h)) / (2 * h);
      d[2] = p / g;
      d[3] = 1.0;
      fisher += d * d.transpose() / var;
    }
  const Eigen::Matrix4d cov = fisher.inverse();
  return {std::sqrt(cov(0, 0)), std::sqrt(cov(1, 1))};
}

// Centroid RMS over noise realisations within 1.15x the Cramer-Rao bound for isolated stars of
// PSF-fit SNR 20 to 1000 (positions from the measured fit, not the detector).
TEST(DetectOnRendered, CentroidWithinCramerRaoBound) {
  CameraModel cam;
  cam.width_px = 31;  // a small stamp keeps each realisation cheap
  cam.height_px = 31;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions opt;
  opt.mag_limit = 30.0;  // the placed stars go fainter than the survey's G 17
  opt.seeing_fwhm_arcsec = 2.5;
  opt.hot_pixels = false;
  opt.sky_e_per_px_s = 20.0;
  const auto psf = renderer->psf_for(opt);
  ASSERT_TRUE(psf);
  const double fwhm = psf->options().fwhm_px;
  const auto wcs = field_wcs(cam);
  const double bkg_e = opt.exposure_s * (*opt.sky_e_per_px_s + cam.dark_e_per_s);
  const double g = cam.gain_e_per_adu;
  const auto bkg =
      image::Background::constant(cam.width_px, cam.height_px, cam.bias_adu + bkg_e / g,
                                  std::sqrt(bkg_e + cam.read_noise_e * cam.read_noise_e) / g);
  image::MeasureOptions mo;
  mo.fwhm_guess_px = fwhm;
  const int half = mo.cutout_half();
  Rng phase_rng(7);
  image::DaofindOptions dao;
  dao.fwhm_px = fwhm;
  const image::DaofindDetector detector(dao);
  constexpr int kRealisations = 120;  // x and y: 240 samples, RMS known to ~4.5 %
  for (double snr : {20.0, 50.0, 200.0, 1000.0}) {
    const double flux = flux_for_snr(*psf, snr, bkg_e, cam.read_noise_e);
    const double mag = mag_for_flux(cam, flux, opt.exposure_s);
    double se = 0, crb2 = 0;
    int used = 0;
    for (int r = 0; r < kRealisations; ++r) {
      const double x = 16.0 + phase_rng.uniform() - 0.5, y = 16.0 + phase_rng.uniform() - 0.5;
      const ListCatalog catalog({star_at(wcs, 1, x, y, mag)});
      const RenderedFrame frame =
          render_or_die(*renderer, catalog, pointing(), opt, 1000 + r + int(snr) * 7919);
      ASSERT_EQ(frame.truth.size(), 1u);
      const TruthStar& t = frame.truth[0];
      const ImageF im = image::to_float(frame.image);
      auto det = detector.detect(im, bkg);
      ASSERT_TRUE(det);
      if (det->stars.empty()) continue;
      const auto star = image::measure_star(im, bkg, nullptr, det->stars[0], mo);
      if (!star.measured()) continue;
      ++used;
      se += std::pow(star.x_px - t.x_px, 2) + std::pow(star.y_px - t.y_px, 2);
      const auto [sx, sy] = centroid_crb(*psf, t.x_px - 1, t.y_px - 1, t.flux_e, bkg_e, cam,
                                         det->stars[0].peak_ix, det->stars[0].peak_iy, half);
      crb2 += sx * sx + sy * sy;
    }
    EXPECT_GE(used, kRealisations * 98 / 100) << "SNR " << snr;
    const double ratio = std::sqrt(se / crb2);
    std::printf("SNR %6.0f: flux %.0f e-, centroid RMS / CRB = %.3f (%d realisations)\n", snr, flux,
                ratio, used);
    EXPECT_LT(ratio, 1.15) << "SNR " << snr;
    EXPECT_GT(ratio, 0.85) << "SNR " << snr;  // far below the bound means a broken bound
  }
}

// A 12 x 8 grid of stars of PSF SNR snr_lo-1000 at 2.5" seeing (magnitudes beyond the survey's
// G 17), placed with the renderer's own background.
struct SeeingGrid {
  RenderOptions opt;
  double fwhm_px = 0.0;
  std::vector<astrometry::CatalogStar> stars;
};
SeeingGrid seeing_grid(const Renderer& renderer, double snr_lo, double phase) {
  SeeingGrid g;
  g.opt.mag_limit = 30.0;
  g.opt.seeing_fwhm_arcsec = 2.5;
  const auto psf = renderer.psf_for(g.opt);
  EXPECT_TRUE(psf);
  if (!psf) return g;
  g.fwhm_px = psf->options().fwhm_px;
  const ListCatalog empty({});
  const double bkg_e = render_or_die(renderer, empty, pointing(), g.opt, 1).background_e;
  g.stars =
      grid_field(renderer.camera(), *psf, bkg_e, g.opt.exposure_s, snr_lo, 1000.0, 12, 8, phase)
          .stars;
  return g;
}

// The renderer's fixed hot pixels are never reported as stars: by the sharpness/hot-pixel test
// alone (no mask), and by a mask from darks alone (shape limits opened). SEP without either
// reports them, which shows the frame has hot pixels a detector would take.
TEST(DetectOnRendered, HotPixelsAreNeverStars) {
  const CameraModel cam;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  const SeeingGrid grid = seeing_grid(*renderer, 5.0, 0.7);
  const RenderOptions& opt = grid.opt;
  const double fwhm = grid.fwhm_px;
  const ListCatalog empty({});
  const ListCatalog catalog(grid.stars);
  const RenderedFrame frame = render_or_die(*renderer, catalog, pointing(), opt, 41);
  const ImageF im = image::to_float(frame.image);
  const auto& hot = renderer->hot_pixels();
  ASSERT_GE(hot.size(), 20u);
  // hot pixels away from every star (a star on a hot pixel is a star)
  std::vector<HotPixel> lone;
  for (const auto& h : hot) {
    bool near_star = false;
    for (const auto& t : frame.truth)
      near_star |= std::hypot(t.x_px - h.x_px, t.y_px - h.y_px) < 3 * fwhm;
    if (!near_star) lone.push_back(h);
  }
  ASSERT_GE(lone.size(), 15u);
  auto hot_detections = [&](const image::DetectionList& list) {
    int n = 0;
    for (const auto& d : list.stars)
      for (const auto& h : lone)
        if (std::hypot(d.x_px - h.x_px, d.y_px - h.y_px) < 1.5) {
          ++n;
          std::printf(
              "hot pixel (%d, %d) %g e-/s detected at (%.2f, %.2f): peak %.1f ADU above "
              "background, SNR %.1f, sharpness %.3f, roundness %.2f %.2f, flags %u\n",
              h.x_px, h.y_px, h.dark_e_per_s, d.x_px, d.y_px, d.peak_above_bkg_adu, d.snr,
              d.sharpness, d.roundness1, d.roundness2, d.flags);
        }
    return n;
  };
  // the mask: median of three rendered darks of the same exposure
  std::vector<ImageF> darks;
  RenderOptions dark_opt = opt;
  dark_opt.image_type = ImageType::kDark;
  for (std::uint64_t s : {51u, 52u, 53u})
    darks.push_back(
        image::to_float(render_or_die(*renderer, empty, pointing(), dark_opt, s).image));
  auto map = image::build_bad_pixel_mask(darks);
  ASSERT_TRUE(map) << map.error().brief();
  for (const auto& h : hot)
    EXPECT_NE(map->mask.at(h.x_px - 1, h.y_px - 1), 0)
        << "hot pixel " << h.x_px << ", " << h.y_px << " (" << h.dark_e_per_s << " e-/s)";
  EXPECT_LT(map->n_hot, int(hot.size()) + 5) << map->brief();  // few normal pixels flagged
  image::DaofindOptions open;  // shape limits that let hot pixels through
  open.hot_pixel_ratio = 0.0;
  open.sharp_hi = 100.0;
  for (DetectorKind kind : kDetectors) {
    auto plain = detect(im, kind, fwhm);
    ASSERT_TRUE(plain);
    EXPECT_EQ(hot_detections(*plain), 0) << image::to_string(kind) << " (sharpness test)";
    auto masked = detect(im, kind, fwhm, &map->mask, open);
    ASSERT_TRUE(masked);
    EXPECT_EQ(hot_detections(*masked), 0) << image::to_string(kind) << " (mask)";
    auto list = image::find_stars(im, find_options(kind, fwhm), &map->mask);
    ASSERT_TRUE(list);
    EXPECT_EQ(hot_detections(list->detections), 0) << image::to_string(kind) << " (find_stars)";
  }
  // SEP's own extraction, neither test: the hot pixels are there to be found
  auto bkg = image::estimate_background(im, {});
  ASSERT_TRUE(bkg);
  image::SepOptions raw;
  raw.reject_hot_pixels = false;
  raw.filter = false;
  raw.min_area = 1;
  auto naive = image::SepDetector(raw).detect(im, *bkg);
  ASSERT_TRUE(naive);
  EXPECT_GE(hot_detections(*naive), 5);
}

// Cosmic rays are never guide stars: on frames with ~40 tracks each (150x lco's rate) over a grid
// of 96 stars, every track that DAOFIND's sharpness test lets through fails the PSF fit (so no
// valid star lies off the truth), and the frame FWHM is that of the same frames without cosmic
// rays to 3 %.
TEST(DetectOnRendered, CosmicRaysAreNeverValidStars) {
  const CameraModel cam;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  const SeeingGrid grid = seeing_grid(*renderer, 8.0, 0.3);
  const RenderOptions& opt = grid.opt;
  const ListCatalog catalog(grid.stars);
  FindStarsOptions fo = find_options(DetectorKind::kDaofind, grid.fwhm_px);
  fo.max_measured = 200;
  int events = 0, tracks_detected = 0;
  for (std::uint64_t seed : {61u, 62u, 63u, 64u}) {
    const RenderedFrame clean = render_or_die(*renderer, catalog, pointing(), opt, seed);
    RenderOptions hit = opt;
    hit.cosmic_ray_rate_per_cm2_s = 6.0;
    const RenderedFrame frame = render_or_die(*renderer, catalog, pointing(), hit, seed);
    events += frame.cosmic_ray_events;
    auto off_truth = [&](const image::Star& s) {
      double nearest = 1e9;
      for (const TruthStar& t : frame.truth)
        nearest = std::min(nearest, std::hypot(t.x_px - s.x_px, t.y_px - s.y_px));
      return nearest > 2.0;
    };
    auto hit_list = image::find_stars(image::to_float(frame.image), fo);
    auto reference = image::find_stars(image::to_float(clean.image), fo);
    ASSERT_TRUE(hit_list && reference);
    for (const image::Star& s : hit_list->stars) tracks_detected += off_truth(s);
    for (std::size_t k = 0; k < hit_list->stars.size(); ++k) {
      if (hit_list->selection.reasons[k] != image::RejectReason::kNone) continue;
      EXPECT_FALSE(off_truth(hit_list->stars[k]))
          << "seed " << seed << ": a valid star at (" << hit_list->stars[k].x_px << ", "
          << hit_list->stars[k].y_px << ") is no star";
    }
    EXPECT_NEAR(hit_list->selection.frame_fwhm_px, reference->selection.frame_fwhm_px,
                0.03 * reference->selection.frame_fwhm_px)
        << "seed " << seed;
  }
  EXPECT_GT(events, 100);
  EXPECT_GT(tracks_detected, 10) << "tracks that reach the fit (what the test is about)";
}

// Bad input made from rendered frames: empty, all-zero, all-saturated (a long exposure under a
// bright sky), NaN-filled, 1x1, a mask of the wrong size: a clear result or error, never a crash.
TEST(DetectOnRendered, BadFramesGiveAClearAnswer) {
  CameraModel cam;
  cam.width_px = 120;
  cam.height_px = 80;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions bright;
  bright.exposure_s = 100.0;
  bright.sky_e_per_px_s = 1e5;
  const ListCatalog empty({});
  const RenderedFrame sat = render_or_die(*renderer, empty, pointing(), bright, 61);
  const ImageF saturated = image::to_float(sat.image);
  const auto sat_pixels = saturated.pixels();
  ASSERT_EQ(*std::min_element(sat_pixels.begin(), sat_pixels.end()), 65535.0f);
  RenderOptions normal;
  const ImageF frame =
      image::to_float(render_or_die(*renderer, empty, pointing(), normal, 62).image);
  ImageF nan_frame = frame;
  std::fill(nan_frame.pixels().begin(), nan_frame.pixels().end(), std::nanf(""));
  const ImageF one(1, 1, frame.at(0, 0));
  for (DetectorKind kind : kDetectors) {
    const auto o = find_options(kind, 2.5);
    const std::string what(image::to_string(kind));
    auto e = image::find_stars(ImageF(), o);
    ASSERT_FALSE(e) << what;
    EXPECT_FALSE(e.error().message.empty());
    auto n = image::find_stars(nan_frame, o);
    ASSERT_FALSE(n) << what;
    EXPECT_FALSE(n.error().message.empty());
    for (const ImageF* im : {&saturated, &one}) {
      auto r = image::find_stars(*im, o);
      ASSERT_TRUE(r) << what << ": " << r.error().brief();
      EXPECT_EQ(r->n_detected, 0) << what;
      EXPECT_TRUE(r->selection.selected.empty());
    }
    auto z = image::find_stars(ImageF(cam.width_px, cam.height_px, 0.0f), o);
    ASSERT_TRUE(z) << what;
    EXPECT_EQ(z->n_detected, 0);
    // a blank rendered sky: stars none, hot pixels rejected
    auto blank = image::find_stars(frame, o);
    ASSERT_TRUE(blank) << what;
    EXPECT_TRUE(blank->selection.selected.empty()) << blank->brief();
    const image::Mask wrong(3, 3, 0);
    EXPECT_FALSE(image::find_stars(frame, o, &wrong)) << what;
  }
}

}  // namespace
}  // namespace lvmagp::sim
