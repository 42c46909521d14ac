#include "sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace lvmagp::sim {
namespace {

using astrometry::CatalogStar;
using core::Angle;

// A catalog of stars the test places itself: the truth for the renderer.
class TestCatalog final : public astrometry::Catalog {
 public:
  explicit TestCatalog(std::vector<CatalogStar> stars) : stars_(std::move(stars)) {}
  core::Result<std::vector<CatalogStar>> cone(const astrometry::ConeQuery& q) const override {
    std::vector<CatalogStar> out;
    for (const auto& s : stars_) {
      const double sep = core::separation(Angle::from_deg(q.ra_deg), Angle::from_deg(q.dec_deg),
                                          Angle::from_deg(s.ra_deg), Angle::from_deg(s.dec_deg))
                             .deg();
      if (sep <= q.radius_deg && s.mag <= q.mag_limit) out.push_back(s);
    }
    return out;
  }
  std::string name() const override { return "test"; }

 private:
  std::vector<CatalogStar> stars_;
};

constexpr double kRa = 150.0, kDec = -30.0;

Pointing pointing(double pa_deg = 0.0, int parity = 1) {
  return Pointing{{Angle::from_deg(kRa), Angle::from_deg(kDec)}, Angle::from_deg(pa_deg), parity};
}

// The frame's WCS built independently of the renderer, from the same pointing.
astrometry::Wcs truth_wcs(const CameraModel& cam, double pa_deg = 0.0, int parity = 1) {
  auto wcs = astrometry::Wcs::from_pointing(
      {Angle::from_deg(kRa), Angle::from_deg(kDec)}, 0.5 * (cam.width_px + 1),
      0.5 * (cam.height_px + 1), cam.plate_scale_arcsec_per_px(), Angle::from_deg(pa_deg), parity);
  EXPECT_TRUE(wcs);
  return *wcs;
}

// A grid of isolated stars (>= 120 px apart) at sub-pixel positions that avoid pixel centres,
// magnitudes 9..12, placed through the WCS.
std::vector<CatalogStar> star_grid(const CameraModel& cam) {
  const auto wcs = truth_wcs(cam);
  std::vector<CatalogStar> stars;
  std::uint64_t id = 1;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 6; ++i) {
      const double x = 150.0 + 250.0 * i + 0.137 * i + 0.05,
                   y = 150.0 + 260.0 * j + 0.291 * j + 0.4;
      auto sky = wcs.pixel_to_sky(x, y);
      EXPECT_TRUE(sky);
      stars.push_back({id, sky->ra.wrap_0_360().deg(), sky->dec.deg(), 0, 0, 9.0 + 0.13 * id});
      ++id;
    }
  return stars;
}

// Sum and flux-weighted centroid (FITS pixels) of an image minus a known background, in a box of
// half-width r around FITS (x, y).
struct BoxMoments {
  double sum = 0, x = 0, y = 0;
};
BoxMoments box_moments(const image::ImageF& img, double x, double y, int r, double background) {
  BoxMoments m;
  const int cx = static_cast<int>(std::lround(x - 1)), cy = static_cast<int>(std::lround(y - 1));
  double sx = 0, sy = 0;
  for (int iy = cy - r; iy <= cy + r; ++iy)
    for (int ix = cx - r; ix <= cx + r; ++ix) {
      if (!img.contains(ix, iy)) continue;
      const double v = img.at(ix, iy) - background;
      m.sum += v;
      sx += v * (ix + 1);
      sy += v * (iy + 1);
    }
  m.x = sx / m.sum;
  m.y = sy / m.sum;
  return m;
}

RenderedFrame render_or_die(const Renderer& r, const astrometry::Catalog& cat, const Pointing& p,
                            const RenderOptions& o, std::uint64_t seed = 1,
                            std::optional<core::Time> time = std::nullopt) {
  Rng rng(seed);
  auto frame = r.render(cat, p, o, time, rng);
  EXPECT_TRUE(frame) << (frame ? "" : frame.error().brief());
  return frame ? std::move(*frame) : RenderedFrame{};
}

// The acceptance test: in noiseless mode each isolated star's flux-weighted centroid
// is its truth position to < 0.01 px and its total flux the truth flux to < 0.5 %. The truth flux
// is computed here from the magnitude and the documented zero point, not taken from the renderer.
TEST(Renderer, NoiselessCentroidAndFluxOfIsolatedStars) {
  const CameraModel cam;
  const auto stars = star_grid(cam);
  const TestCatalog catalog(stars);
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions opt;
  opt.noiseless = true;
  opt.exposure_s = 5.0;
  opt.seeing_fwhm_arcsec = 2.2;
  const RenderedFrame frame = render_or_die(*renderer, catalog, pointing(), opt);
  ASSERT_TRUE(frame.noiseless);
  ASSERT_EQ(frame.expected_adu.width(), 1600);
  ASSERT_EQ(frame.expected_adu.height(), 1100);
  ASSERT_EQ(frame.truth.size(), stars.size());
  const double background_adu = cam.bias_adu + frame.background_e / cam.gain_e_per_adu;
  const double area_cm2 = std::numbers::pi * 8.05 * 8.05;  // 161 mm aperture
  for (const TruthStar& t : frame.truth) {
    const double want_flux_e = 1.6e6 * area_cm2 * std::pow(10.0, -0.4 * t.mag) * opt.exposure_s;
    const BoxMoments m = box_moments(frame.expected_adu, t.x_px, t.y_px, 40, background_adu);
    EXPECT_NEAR(m.x, t.x_px, 0.01) << "star " << t.id;
    EXPECT_NEAR(m.y, t.y_px, 0.01) << "star " << t.id;
    EXPECT_NEAR(m.sum * cam.gain_e_per_adu / want_flux_e, 1.0, 0.005) << "star " << t.id;
    EXPECT_NEAR(t.flux_e / want_flux_e, 1.0, 1e-9);
  }
}

// Stars land where the WCS says: truth (x, y) = sky_to_pixel of the catalog position through an
// independently built TAN WCS of the pointing (to 1e-6 px), and the header's WCS is that WCS.
TEST(Renderer, StarsLandWhereTheWcsSays) {
  const CameraModel cam;
  const auto stars = star_grid(cam);
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  for (double pa : {0.0, 37.0, 200.0}) {
    for (int parity : {1, -1}) {
      RenderOptions opt;
      opt.noiseless = true;
      const RenderedFrame frame =
          render_or_die(*renderer, TestCatalog(stars), pointing(pa, parity), opt);
      const auto wcs = truth_wcs(cam, pa, parity);
      auto from_header = astrometry::Wcs::from_header(frame.header);
      ASSERT_TRUE(from_header) << from_header.error().brief();
      ASSERT_FALSE(frame.truth.empty());
      for (const TruthStar& t : frame.truth) {
        const auto& s = stars[t.id - 1];
        auto xy = wcs.sky_to_pixel({Angle::from_deg(s.ra_deg), Angle::from_deg(s.dec_deg)});
        ASSERT_TRUE(xy);
        EXPECT_NEAR(t.x_px, (*xy)[0], 1e-6);
        EXPECT_NEAR(t.y_px, (*xy)[1], 1e-6);
        auto xy_h =
            from_header->sky_to_pixel({Angle::from_deg(t.ra_deg), Angle::from_deg(t.dec_deg)});
        ASSERT_TRUE(xy_h);
        EXPECT_NEAR(t.x_px, (*xy_h)[0], 1e-6);
        EXPECT_NEAR(t.y_px, (*xy_h)[1], 1e-6);
        EXPECT_NEAR(t.ra_deg, s.ra_deg, 1e-12);
        EXPECT_NEAR(t.dec_deg, s.dec_deg, 1e-12);
        EXPECT_GE(t.x_px, 0.5);
        EXPECT_LE(t.x_px, 1600.5);
        EXPECT_GE(t.y_px, 0.5);
        EXPECT_LE(t.y_px, 1100.5);
      }
      // At PA 0 every star is on the chip; rotated frames lose the corners.
      if (pa == 0.0) {
        EXPECT_EQ(frame.truth.size(), stars.size());
      }
    }
  }
}

// Hand-derived orientation: a star 5' due north of the centre lies 300 / 1.00899 = 297.33 px
// from the centre (800.5, 550.5), along +y at PA 0 (either parity); at PA 90 the +y axis points
// east, so north is along +x for parity +1 (east left of north) and -x for parity -1. A star due
// east goes to -x at PA 0 with parity +1 and +x with parity -1. Tolerance 0.05 px: the TAN
// projection shortens 5' by (1 - tan(5')/5') ~ 1e-6, and a small circle of RA is not a great
// circle.
TEST(Renderer, PositionAngleAndParityRotateAndMirror) {
  const CameraModel cam;
  const double d = 300.0 / cam.plate_scale_arcsec_per_px();
  const double dec_north = kDec + 5.0 / 60.0;
  // Due east along the great circle through the centre, to first order: RA + 5'/cos(Dec).
  const double ra_east = kRa + (5.0 / 60.0) / std::cos(kDec * std::numbers::pi / 180.0);
  const TestCatalog catalog({{1, kRa, dec_north, 0, 0, 10.0}, {2, ra_east, kDec, 0, 0, 10.0}});
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  struct Case {
    double pa;
    int parity;
    double north_dx, north_dy, east_dx, east_dy;
  };
  for (const Case& c : {Case{0, 1, 0, d, -d, 0}, Case{0, -1, 0, d, d, 0}, Case{90, 1, d, 0, 0, d},
                        Case{90, -1, -d, 0, 0, d}, Case{180, 1, 0, -d, d, 0}}) {
    RenderOptions opt;
    opt.noiseless = true;
    const RenderedFrame f = render_or_die(*renderer, catalog, pointing(c.pa, c.parity), opt);
    ASSERT_EQ(f.truth.size(), 2u);
    EXPECT_NEAR(f.truth[0].x_px - 800.5, c.north_dx, 0.05)
        << "PA " << c.pa << " parity " << c.parity;
    EXPECT_NEAR(f.truth[0].y_px - 550.5, c.north_dy, 0.05)
        << "PA " << c.pa << " parity " << c.parity;
    // The east star is offset along a small circle: 5' east at Dec -30 bends by ~0.01'.
    EXPECT_NEAR(f.truth[1].x_px - 800.5, c.east_dx, 0.5) << "PA " << c.pa << " parity " << c.parity;
    EXPECT_NEAR(f.truth[1].y_px - 550.5, c.east_dy, 0.5) << "PA " << c.pa << " parity " << c.parity;
    // And the light is where the truth says: the brightest pixel is the star's pixel.
    const auto& t = f.truth[0];
    const int ix = static_cast<int>(std::lround(t.x_px - 1)),
              iy = static_cast<int>(std::lround(t.y_px - 1));
    const float peak = f.expected_adu.at(ix, iy);
    for (int dy = -3; dy <= 3; ++dy)
      for (int dx = -3; dx <= 3; ++dx) EXPECT_LE(f.expected_adu.at(ix + dx, iy + dy), peak);
  }
}

// Blank sky (no stars, no hot pixels): the pixel mean is bias + (sky + dark) t / gain and the
// variance (sky + dark) t / gain^2 + RN^2 / gain^2 + 1/12 (sky and dark in e-/s, so the shot
// noise in ADU^2 is e- / gain^2; 1/12 ADU^2 is the rounding to whole ADU), within 3 %. Run in
// both noise regimes: 10 s (260 e-/px, Gaussian) and 0.5 s (10.5 e-/px, exact Poisson).
TEST(Renderer, BlankSkyMeanAndVariance) {
  CameraModel cam;
  cam.hot_pixel_count = 0;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  const TestCatalog empty({});
  for (double t : {10.0, 0.5}) {
    RenderOptions opt;
    opt.exposure_s = t;
    opt.sky_e_per_px_s = 5.0;
    const RenderedFrame f = render_or_die(*renderer, empty, pointing(), opt, 99);
    ASSERT_EQ(f.image.size(), 1600u * 1100u);
    double s = 0, ss = 0;
    for (std::uint16_t v : f.image.pixels()) {
      s += v;
      ss += static_cast<double>(v) * v;
    }
    const double n = static_cast<double>(f.image.size());
    const double mean = s / n, var = ss / n - mean * mean;
    const double g = cam.gain_e_per_adu, e = (5.0 + cam.dark_e_per_s) * t;
    const double want_mean = cam.bias_adu + e / g;
    const double want_var = e / (g * g) + cam.read_noise_e * cam.read_noise_e / (g * g) + 1.0 / 12;
    // Standard error of the mean sqrt(var / n) ~ 0.003 ADU; 0.02 ADU is ~7 sigma.
    EXPECT_NEAR(mean, want_mean, 0.02) << "t " << t;
    EXPECT_NEAR(var / want_var, 1.0, 0.03) << "t " << t;
  }
}

TEST(Renderer, SameSeedSameFrameOtherSeedOtherFrame) {
  const CameraModel cam;
  const TestCatalog catalog(star_grid(cam));
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  const RenderOptions opt;
  const auto a = render_or_die(*renderer, catalog, pointing(), opt, 123);
  const auto b = render_or_die(*renderer, catalog, pointing(), opt, 123);
  const auto c = render_or_die(*renderer, catalog, pointing(), opt, 124);
  ASSERT_EQ(a.image.size(), b.image.size());
  EXPECT_TRUE(
      std::equal(a.image.pixels().begin(), a.image.pixels().end(), b.image.pixels().begin()));
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.image.size(); ++i) differ += a.image.data()[i] != c.image.data()[i];
  EXPECT_GT(differ, a.image.size() / 2);
}

// A magnitude-2 star in 5 s delivers ~1.6e8 e-, far over 65535 ADU: its core clips at exactly
// 65535 (the noiseless frame, unclipped, confirms the expected value is above it).
TEST(Renderer, SaturationClipsAt65535) {
  const CameraModel cam;
  const TestCatalog catalog({{1, kRa, kDec, 0, 0, 2.0}});
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions opt;
  const auto noisy = render_or_die(*renderer, catalog, pointing(), opt);
  opt.noiseless = true;
  const auto clean = render_or_die(*renderer, catalog, pointing(), opt);
  int clipped = 0;
  for (int iy = 520; iy < 580; ++iy)
    for (int ix = 770; ix < 830; ++ix) {
      if (noisy.image.at(ix, iy) == 65535) {
        ++clipped;
        EXPECT_GT(clean.expected_adu.at(ix, iy),
                  65535.0f - 2000.0f);  // within ~6 sigma of the clip
      }
    }
  EXPECT_GT(clipped, 4);
  const int ix = 800 - 1 + 1, iy = 550 - 1 + 1;  // the centre pixel (800.5, 550.5) -> 0-based 799.5
  EXPECT_EQ(noisy.image.at(ix, iy), 65535);
  EXPECT_GT(clean.expected_adu.at(ix, iy), 65535.0f);
}

// Hot pixels sit at the camera's fixed places in every frame: in two dark frames of different
// seeds each pixel of the map hotter than 5000 e-/s reads bias + rate t / gain within 5 sigma of
// its own Poisson + read noise, while the noiseless frame has none of them.
TEST(Renderer, HotPixelsAtFixedPlacesInEveryFrame) {
  const CameraModel cam;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  const TestCatalog empty({});
  RenderOptions opt;
  opt.image_type = ImageType::kDark;
  opt.exposure_s = 1.0;
  const auto& map = renderer->hot_pixels();
  ASSERT_EQ(map.size(), 40u);
  for (std::uint64_t seed : {1u, 2u}) {
    const auto f = render_or_die(*renderer, empty, pointing(), opt, seed);
    int checked = 0;
    for (const HotPixel& hot : map) {
      if (hot.dark_e_per_s < 5000) continue;
      const double e = hot.dark_e_per_s * opt.exposure_s;
      const double want = std::min(cam.bias_adu + e / cam.gain_e_per_adu, 65535.0);
      const double sigma = std::sqrt(e + cam.read_noise_e * cam.read_noise_e) / cam.gain_e_per_adu;
      EXPECT_NEAR(f.image.at(hot.x_px - 1, hot.y_px - 1), want, 5 * sigma + 1);
      ++checked;
    }
    EXPECT_GT(checked, 5);
  }
  opt.noiseless = true;
  const auto clean = render_or_die(*renderer, empty, pointing(), opt);
  const float flat = clean.expected_adu.at(0, 0);
  for (const HotPixel& hot : map)
    EXPECT_EQ(clean.expected_adu.at(hot.x_px - 1, hot.y_px - 1), flat);
}

// Focus offsets broaden the rendered star monotonically (half-flux diameter of a noiseless star),
// and a large defocus through an obstructed pupil gives a central dip (a donut): 4 DT = 2 mm,
// a 19.4 px disc with a 7.8 px hole for obstruction 0.4, while without obstruction the centre
// stays at the plateau.
TEST(Renderer, DefocusBroadensAndMakesADonutWithObstruction) {
  CameraModel cam;
  // Off the pixel grid's symmetry points (0.37" east, 0.21" north of the centre), so that pixel
  // radii from the star are all distinct and the half-flux radius interpolates smoothly.
  const double cos_dec = std::cos(kDec * std::numbers::pi / 180.0);
  const TestCatalog catalog({{1, kRa + 0.37 / 3600 / cos_dec, kDec + 0.21 / 3600, 0, 0, 8.0}});
  auto hfd = [](const RenderedFrame& f, double bg) {
    const auto& t = f.truth.at(0);
    std::vector<std::pair<double, double>> r_v;
    double total = 0;
    for (int iy = 500; iy < 600; ++iy)
      for (int ix = 750; ix < 850; ++ix) {
        const double v = f.expected_adu.at(ix, iy) - bg;
        r_v.push_back({std::hypot(ix + 1 - t.x_px, iy + 1 - t.y_px), v});
        total += v;
      }
    std::sort(r_v.begin(), r_v.end());
    // Interpolated between successive pixel radii, so small changes of width are resolved.
    double cum = 0, last_r = 0;
    for (const auto& [r, v] : r_v) {
      if (cum + v >= 0.5 * total) return 2 * (last_r + (r - last_r) * (0.5 * total - cum) / v);
      cum += v;
      last_r = r;
    }
    return 0.0;
  };
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions opt;
  opt.noiseless = true;
  double last = 0;
  for (double dt : {0.0, 0.3, 0.6, 1.0, 2.0, 4.0}) {
    opt.focus_offset_dt = dt;
    const auto f = render_or_die(*renderer, catalog, pointing(), opt);
    const double bg = cam.bias_adu + f.background_e / cam.gain_e_per_adu;
    const double d = hfd(f, bg);
    EXPECT_GT(d, last) << "focus offset " << dt << " DT";
    last = d;
    // Negative offsets blur the same (the geometric disc depends on |dz|).
    opt.focus_offset_dt = -dt;
    EXPECT_NEAR(hfd(render_or_die(*renderer, catalog, pointing(), opt), bg), d, 1e-6);
  }
  auto centre_over_peak = [&](double obstruction) {
    CameraModel c = cam;
    c.central_obstruction = obstruction;
    auto r = Renderer::create(c);
    EXPECT_TRUE(r);
    RenderOptions o;
    o.noiseless = true;
    o.focus_offset_dt = 4.0;
    const auto f = render_or_die(*r, catalog, pointing(), o);
    const double bg = c.bias_adu + f.background_e / c.gain_e_per_adu;
    double peak = 0;
    for (int iy = 520; iy < 580; ++iy)
      for (int ix = 770; ix < 830; ++ix) peak = std::max(peak, f.expected_adu.at(ix, iy) - bg);
    return (f.expected_adu.at(799, 549) - bg) / peak;  // pixel (800, 550), next to the star
  };
  EXPECT_LT(centre_over_peak(0.4), 0.5);
  EXPECT_GT(centre_over_peak(0.0), 0.85);
}

// Proper motion to the observation epoch: +1000 mas/yr in Dec from J2000.0 (2000-01-01T12:00 TT) to
// 2030-01-01T12:00 TT, 10958 days (8 leap days) = 30.0014 Julian years, moves the star 30.0014"
// north, 29.73 px along +y at PA 0. Also fills DATE-OBS.
TEST(Renderer, ProperMotionToTheObservationTime) {
  const CameraModel cam;
  const TestCatalog catalog({{1, kRa, kDec, 0, 1000.0, 10.0}});
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions opt;
  opt.noiseless = true;
  auto time = core::Time::from_calendar(2030, 1, 1, 12, 0, 0.0, core::TimeScale::kTt);
  ASSERT_TRUE(time);
  const auto then = render_or_die(*renderer, catalog, pointing(), opt, 1, *time);
  const auto j2000 = render_or_die(*renderer, catalog, pointing(), opt);
  ASSERT_EQ(then.truth.size(), 1u);
  ASSERT_EQ(j2000.truth.size(), 1u);
  const double years = 10958.0 / 365.25;
  EXPECT_NEAR(then.truth[0].dec_deg - kDec, years / 3600.0, 1e-9);
  EXPECT_NEAR(then.truth[0].y_px - j2000.truth[0].y_px, years / cam.plate_scale_arcsec_per_px(),
              0.01);
  EXPECT_NEAR(then.truth[0].x_px, j2000.truth[0].x_px, 0.01);
  auto date = then.header.get_string("DATE-OBS");
  ASSERT_TRUE(date);
  EXPECT_EQ(date->substr(0, 16), "2030-01-01T11:58");  // TT - UTC = 69.184 s (leap seconds to 2017)
  EXPECT_FALSE(j2000.header.contains("DATE-OBS"));
}

TEST(Renderer, HeaderCarriesCameraCards) {
  const CameraModel cam;
  auto renderer = Renderer::create(cam);
  ASSERT_TRUE(renderer);
  RenderOptions opt;
  opt.exposure_s = 7.5;
  const auto f = render_or_die(*renderer, TestCatalog({}), pointing(), opt);
  EXPECT_EQ(f.header.get_double("EXPTIME").value_or(-1), 7.5);
  EXPECT_EQ(f.header.get_double("GAIN").value_or(-1), 5.0);
  EXPECT_NEAR(f.header.get_double("PIXSCALE").value_or(-1), 1.009, 5e-4);
  EXPECT_EQ(f.header.get_string("CAMNAME").value_or(""), cam.name);
  EXPECT_EQ(f.header.get_string("IMAGETYP").value_or(""), "object");
  EXPECT_TRUE(f.header.contains("CRVAL1"));
  EXPECT_NE(f.brief().find("1600x1100 noisy"), std::string::npos);
}

TEST(Renderer, BadInputsAreErrorsNamingTheField) {
  auto renderer = Renderer::create(CameraModel{});
  ASSERT_TRUE(renderer);
  const TestCatalog empty({});
  Rng rng(1);
  auto expect_bad = [&](const Pointing& p, const RenderOptions& o, const char* field) {
    auto f = renderer->render(empty, p, o, std::nullopt, rng);
    ASSERT_FALSE(f) << field;
    EXPECT_EQ(f.error().code, core::ErrorCode::kInvalidArgument);
    EXPECT_NE(f.error().message.find(field), std::string::npos) << f.error().message;
  };
  RenderOptions o;
  o.exposure_s = -1;
  expect_bad(pointing(), o, "exposure_s");
  o = {};
  o.seeing_fwhm_arcsec = 0;
  expect_bad(pointing(), o, "seeing_fwhm_arcsec");
  o = {};
  o.sky_e_per_px_s = -3.0;
  expect_bad(pointing(), o, "sky_e_per_px_s");
  Pointing p = pointing();
  p.centre.dec = Angle::from_deg(95);
  expect_bad(p, {}, "dec");
  p = pointing(0, 0);
  expect_bad(p, {}, "parity");
  CameraModel cam;
  cam.read_noise_e = -1;
  EXPECT_FALSE(Renderer::create(cam));
}

TEST(Renderer, TruthCsvHasOneLinePerStar) {
  const std::vector<TruthStar> truth{{7, 1.5, 2.25, 1000, 12.5, 150.0, -30.0},
                                     {8, 3, 4, 5, 6, 7, 8}};
  const std::string csv = truth_to_csv(truth);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "id,x,y,flux_e,mag,ra_deg,dec_deg");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);
  EXPECT_NE(csv.find("7,1.5,2.25,1000,12.5,150,-30\n"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::sim
