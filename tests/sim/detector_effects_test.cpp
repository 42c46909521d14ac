// The renderer's detector and sky effects (issue 16, item 7): cosmic rays, satellite trails, warm
// columns, the flat field and vignetting, and nebulosity fixed on the sky. Each is checked
// against what the test derives itself (rates, the profile integral, the squared-distance law,
// a shifted pointing), not against the renderer's own bookkeeping alone.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "rendered_field.hpp"
#include "sim/nebula.hpp"
#include "sim/renderer.hpp"

namespace lvmagp::sim {
namespace {

using namespace rendered;

RenderedFrame render_or_die(const Renderer& r, const astrometry::Catalog& cat, const Pointing& p,
                            const RenderOptions& o, std::uint64_t seed = 1) {
  Rng rng(seed);
  auto frame = r.render(cat, p, o, std::nullopt, rng);
  EXPECT_TRUE(frame) << (frame ? "" : frame.error().brief());
  return frame ? std::move(*frame) : RenderedFrame{};
}

Renderer renderer_for(const CameraModel& cam) {
  auto r = Renderer::create(cam);
  EXPECT_TRUE(r) << (r ? "" : r.error().brief());
  return std::move(*r);
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Over many frames the number of tracks is Poisson(rate x chip area x exposure), the area from
// the pixel pitch (1600 x 1100 px of 9 um: 1.4256 cm^2); every pixel far above the sky is a
// recorded hit and holds its charge.
TEST(DetectorEffects, CosmicRaysArriveAtTheirRateAndLandWhereRecorded) {
  CameraModel cam;
  const Renderer r = renderer_for(cam);
  const ListCatalog empty({});
  RenderOptions o;
  o.hot_pixels = false;
  o.exposure_s = 5.0;
  o.cosmic_ray_rate_per_cm2_s = 2.0;
  const double expected_per_frame = 2.0 * (1600 * 9e-4) * (1100 * 9e-4) * 5.0;  // 14.26
  int events = 0;
  const int frames = 20;
  for (int k = 0; k < frames; ++k) {
    const RenderedFrame f = render_or_die(r, empty, pointing(), o, 100 + k);
    events += f.cosmic_ray_events;
    const double sky = f.background_e;
    const double sigma_adu =
        std::sqrt(sky + cam.read_noise_e * cam.read_noise_e) / cam.gain_e_per_adu;
    std::vector<char> hit(static_cast<std::size_t>(cam.width_px) * cam.height_px, 0);
    for (const CosmicRayHit& h : f.cosmic_rays) {
      hit[static_cast<std::size_t>(h.iy) * cam.width_px + h.ix] = 1;
      const double want = cam.bias_adu + (sky + h.e) / cam.gain_e_per_adu;
      const double noise = std::sqrt(sky + h.e + 31.4) / cam.gain_e_per_adu;
      EXPECT_NEAR(f.image.at(h.ix, h.iy), want, 6 * noise + 1);
    }
    int stray = 0;
    for (int iy = 0; iy < cam.height_px; ++iy)
      for (int ix = 0; ix < cam.width_px; ++ix)
        if (f.image.at(ix, iy) > cam.bias_adu + sky / cam.gain_e_per_adu + 8 * sigma_adu &&
            !hit[static_cast<std::size_t>(iy) * cam.width_px + ix])
          ++stray;
    EXPECT_EQ(stray, 0) << "frame " << k;
  }
  const double mean = frames * expected_per_frame;
  EXPECT_NEAR(events, mean, 4.0 * std::sqrt(mean));
}

// A trail's light per unit length: across any column the excess over the sky sums to
// e_per_px / |cos(angle)| (the length of line per column) times the illumination.
TEST(DetectorEffects, SatelliteTrailCarriesItsLightPerUnitLength) {
  CameraModel cam;
  const Renderer r = renderer_for(cam);
  const ListCatalog empty({});
  RenderOptions o;
  o.hot_pixels = false;
  o.seeing_fwhm_arcsec = 2.0;
  o.satellite_trails_per_hour = 3600.0 / 5.0 * 1.5;  // 1.5 trails per frame
  int checked = 0;
  for (std::uint64_t seed = 1; seed < 12 && checked < 6; ++seed) {
    const RenderedFrame f = render_or_die(r, empty, pointing(), o, seed);
    if (f.satellite_trails.size() != 1) continue;
    const SatelliteTrail& t = f.satellite_trails[0];
    const double a = t.angle_deg * std::numbers::pi / 180.0;
    if (std::fabs(std::cos(a)) < 0.5) continue;  // mostly along x: sum over a column
    EXPECT_NEAR(t.sigma_px, 2.0 / cam.plate_scale_arcsec_per_px() / 2.3548, 1e-3);
    const double sky_adu = cam.bias_adu + f.background_e / cam.gain_e_per_adu;
    double sum_e = 0.0, want_e = 0.0;
    int columns = 0;
    for (int ix = 100; ix < cam.width_px - 100; ix += 50) {
      const double yc = t.y_px + (ix + 1 - t.x_px) * std::tan(a) - 1.0;  // 0-based
      if (yc < 20 || yc > cam.height_px - 21) continue;
      for (int iy = static_cast<int>(yc) - 15; iy <= static_cast<int>(yc) + 15; ++iy)
        sum_e += (f.image.at(ix, iy) - sky_adu) * cam.gain_e_per_adu;
      want_e += t.e_per_px / std::fabs(std::cos(a));
      ++columns;
    }
    if (columns < 5) continue;
    const double noise_e = std::sqrt(columns * 31.0 * (f.background_e + 31.4) + want_e);
    EXPECT_NEAR(sum_e, want_e, 5 * noise_e) << "trail at " << t.angle_deg << " deg";
    EXPECT_GT(want_e, 10 * noise_e);
    ++checked;
  }
  EXPECT_GE(checked, 2);
}

// Warm columns: the same columns in every frame of a camera, each the frame's dark plus its
// extra rate x exposure; another camera name has others.
TEST(DetectorEffects, WarmColumnsAreFixedColumnsOfExtraDark) {
  CameraModel cam;
  cam.warm_column_count = 4;
  const Renderer r = renderer_for(cam);
  ASSERT_EQ(r.warm_columns().size(), 4u);
  const ListCatalog empty({});
  RenderOptions o;
  o.image_type = ImageType::kDark;
  o.exposure_s = 10.0;
  o.hot_pixels = false;
  const RenderedFrame f = render_or_die(r, empty, pointing(), o, 3);
  std::vector<double> plain;
  for (int iy = 0; iy < cam.height_px; ++iy) plain.push_back(f.image.at(0, iy));
  const double base = median(plain);
  for (const WarmColumn& c : r.warm_columns()) {
    std::vector<double> col;
    for (int iy = 0; iy < cam.height_px; ++iy) col.push_back(f.image.at(c.x_px - 1, iy));
    const double excess_adu = median(col) - base;
    EXPECT_NEAR(excess_adu, c.extra_e_per_s * o.exposure_s / cam.gain_e_per_adu,
                0.05 * c.extra_e_per_s * o.exposure_s / cam.gain_e_per_adu + 1.5)
        << "column " << c.x_px;
  }
  CameraModel other = cam;
  other.name = "lvm.skye.agcam.west";
  const auto a = warm_column_map(cam), b = warm_column_map(other);
  EXPECT_EQ(warm_column_map(cam).front().x_px, a.front().x_px);
  EXPECT_FALSE(a.front().x_px == b.front().x_px && a.back().x_px == b.back().x_px);
}

// Vignetting: a noiseless sky falls as 1 - v (r / r_far)^2 from the optical axis, r_far the
// distance to the farthest chip corner; stars lose the same fraction of their flux.
TEST(DetectorEffects, VignettingFollowsTheSquaredDistanceFromTheAxis) {
  CameraModel cam;
  cam.vignetting_at_far_corner = 0.2;
  cam.optical_axis_px = std::array<double, 2>{-400.0, 550.5};  // off the chip, to the left
  const Renderer r = renderer_for(cam);
  const astrometry::Wcs wcs = field_wcs(cam);
  const ListCatalog stars(
      {star_at(wcs, 1, 100.3, 550.2, 10.0), star_at(wcs, 2, 1500.6, 550.4, 10.0)});
  RenderOptions o;
  o.noiseless = true;
  const RenderedFrame f = render_or_die(r, stars, pointing(), o);
  const double dark_adu = cam.bias_adu + cam.dark_e_per_s * o.exposure_s / cam.gain_e_per_adu;
  const double sky_adu =
      cam.sky_e_per_px_s(o.sky_mag_per_arcsec2) * o.exposure_s / cam.gain_e_per_adu;
  const double far2 = std::pow(1600.5 + 400.0, 2) + std::pow(550.5 - 0.5, 2);
  auto want = [&](double x, double y) {
    return 1.0 - 0.2 * ((x + 400.0) * (x + 400.0) + (y - 550.5) * (y - 550.5)) / far2;
  };
  for (auto [x, y] :
       {std::pair{1, 1}, std::pair{800, 300}, std::pair{1600, 1100}, std::pair{1, 1100}}) {
    const double got = (f.expected_adu.at(x - 1, y - 1) - dark_adu) / sky_adu;
    EXPECT_NEAR(got, want(x, y), 2e-3) << x << "," << y;
  }
  // Each star's flux over its box, against the unvignetted truth flux.
  for (const TruthStar& t : f.truth) {
    double sum = 0.0;
    for (int iy = static_cast<int>(t.y_px) - 15; iy <= static_cast<int>(t.y_px) + 15; ++iy)
      for (int ix = static_cast<int>(t.x_px) - 15; ix <= static_cast<int>(t.x_px) + 15; ++ix)
        sum += f.expected_adu.at(ix - 1, iy - 1) - dark_adu - sky_adu * want(ix, iy);
    EXPECT_NEAR(sum * cam.gain_e_per_adu / t.flux_e, want(t.x_px, t.y_px), 0.01) << t.id;
  }
}

// The flat field's pixel response: its rms is prnu_rms, it is the same in every frame of a
// camera and another camera's differs.
TEST(DetectorEffects, PixelResponseHasItsRmsAndIsFixedPerCamera) {
  CameraModel cam;
  cam.prnu_rms = 0.01;
  const Renderer r = renderer_for(cam);
  const ListCatalog empty({});
  RenderOptions o;
  o.noiseless = true;
  o.sky_e_per_px_s = 2000.0;
  const RenderedFrame f = render_or_die(r, empty, pointing(), o);
  const double dark_adu = cam.bias_adu + cam.dark_e_per_s * o.exposure_s / cam.gain_e_per_adu;
  const double sky_adu = 2000.0 * o.exposure_s / cam.gain_e_per_adu;
  double s2 = 0.0, s1 = 0.0;
  const int n = cam.width_px * cam.height_px;
  for (int iy = 0; iy < cam.height_px; ++iy)
    for (int ix = 0; ix < cam.width_px; ++ix) {
      const double g = (f.expected_adu.at(ix, iy) - dark_adu) / sky_adu - 1.0;
      s1 += g;
      s2 += g * g;
    }
  EXPECT_NEAR(s1 / n, 0.0, 1e-4);
  EXPECT_NEAR(std::sqrt(s2 / n), 0.01, 2e-4);
  const RenderedFrame again = render_or_die(r, empty, pointing(), o, 9);
  EXPECT_EQ(again.expected_adu.at(123, 456), f.expected_adu.at(123, 456));
  CameraModel other = cam;
  other.name = "lvm.spec.agcam.east";
  const RenderedFrame g = render_or_die(renderer_for(other), empty, pointing(), o);
  int same = 0;
  for (int ix = 0; ix < 100; ++ix) same += g.expected_adu.at(ix, 7) == f.expected_adu.at(ix, 7);
  EXPECT_LT(same, 10);
}

// Nebulosity belongs to the sky: a pointing 100 px further along +x shows the same structure 100 px
// to the side, and a cloud's peak is its surface brightness in electrons.
TEST(DetectorEffects, NebulosityIsFixedOnTheSky) {
  CameraModel cam;
  const Renderer r = renderer_for(cam);
  const ListCatalog empty({});
  const astrometry::Wcs wcs = field_wcs(cam);
  auto sky = wcs.pixel_to_sky(600.0, 500.0);
  ASSERT_TRUE(sky);
  RenderOptions o;
  o.noiseless = true;
  o.nebula = {{sky->ra.deg(), sky->dec.deg(), 120.0, 19.0}};
  const RenderedFrame f = render_or_die(r, empty, pointing(), o);
  const double base_adu = cam.bias_adu + f.background_e / cam.gain_e_per_adu;
  const double peak_adu = cam.sky_e_per_px_s(19.0) * o.exposure_s / cam.gain_e_per_adu;
  EXPECT_NEAR(f.expected_adu.at(599, 499) - base_adu, peak_adu, 0.01 * peak_adu);
  const double r1 = 119.0 / cam.plate_scale_arcsec_per_px();  // 1 sigma in px (0.9917 "/px)
  EXPECT_NEAR(f.expected_adu.at(599 + static_cast<int>(std::lround(r1)), 499) - base_adu,
              peak_adu * std::exp(-0.5), 0.02 * peak_adu);
  // The field centre (800.5, 550.5) moved to what was pixel (900.5, 550.5).
  auto moved = wcs.pixel_to_sky(900.5, 550.5);
  ASSERT_TRUE(moved);
  const Pointing p2{*moved, core::Angle::from_deg(0.0), 1};
  const RenderedFrame g = render_or_die(r, empty, p2, o);
  for (auto [x, y] : {std::pair{600, 500}, std::pair{700, 450}, std::pair{400, 600}})
    EXPECT_NEAR(g.expected_adu.at(x - 1 - 100, y - 1), f.expected_adu.at(x - 1, y - 1),
                0.02 * peak_adu + 0.2)
        << x << "," << y;
}

// The clouds near a place are the same whatever the query's radius (a smaller query's are among
// a larger one's), thick in the Galactic plane and rare far from it.
TEST(DetectorEffects, NebulaCloudsDoNotDependOnTheQuery) {
  NebulaOptions o;
  o.clouds_per_deg2 = 60.0;
  // (l, b) = (300, 0) and (300, 60) in ICRS, from ERFA eraG2icrs.
  const core::SkyPosition plane{core::Angle::from_deg(186.4508), core::Angle::from_deg(-62.7257)};
  const auto small = nebula_near(plane, 0.3, o, 7), large = nebula_near(plane, 1.0, o, 7);
  ASSERT_GT(small.size(), 5u);
  for (const NebulaCloud& c : small)
    EXPECT_TRUE(std::any_of(large.begin(), large.end(), [&](const NebulaCloud& d) {
      return d.ra_deg == c.ra_deg && d.dec_deg == c.dec_deg && d.sigma_arcsec == c.sigma_arcsec;
    }));
  const auto other_seed = nebula_near(plane, 0.3, o, 8);
  EXPECT_FALSE(other_seed.size() == small.size() &&
               other_seed.front().ra_deg == small.front().ra_deg);
  const core::SkyPosition high{core::Angle::from_deg(191.3922), core::Angle::from_deg(-2.8383)};
  EXPECT_LT(nebula_near(high, 1.0, o, 7).size() * 20, large.size());
  o.clouds_per_deg2 = 0.0;
  EXPECT_TRUE(nebula_near(plane, 1.0, o, 7).empty());
}

TEST(DetectorEffects, BadOptionsAreErrorsNamingTheField) {
  CameraModel cam;
  cam.prnu_rms = 0.5;
  auto r = Renderer::create(cam);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("prnu_rms"), std::string::npos) << r.error().message;
  cam = CameraModel{};
  cam.warm_column_count = -1;
  ASSERT_FALSE(Renderer::create(cam));
  const Renderer ok = renderer_for(CameraModel{});
  const ListCatalog empty({});
  RenderOptions o;
  o.cosmic_ray_rate_per_cm2_s = -1.0;
  Rng rng(1);
  auto f = ok.render(empty, pointing(), o, std::nullopt, rng);
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("cosmic_ray_rate_per_cm2_s"), std::string::npos);
  o = RenderOptions{};
  o.nebula = {{10.0, 10.0, 0.0, 19.0}};
  EXPECT_FALSE(ok.render(empty, pointing(), o, std::nullopt, rng));
  NebulaOptions n;
  n.sigma_max_arcsec = 10.0;
  EXPECT_NE(n.validate().error().message.find("sigma_max_arcsec"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::sim
