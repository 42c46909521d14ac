// Star lists for the solver tests, made from the catalog through a known true WCS (wcslib's
// Wcs::from_pointing/sky_to_pixel, an independent truth for the solver's own TAN maths), with a
// detector's faults: centroid noise, missing stars, blends, spurious detections, hot pixels.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/catalog_tycho2.hpp"
#include "astrometry/solver.hpp"
#include "astrometry/wcs.hpp"
#include "core/angle.hpp"

namespace lvmagp::astrometry::testing {

struct FrameSpec {
  double ra_deg = 0.0, dec_deg = 0.0, pa_deg = 0.0;
  int parity = 1;
  double scale_arcsec_per_px = 1.009;
  int width_px = 1600, height_px = 1100;
  double seeing_arcsec = 2.0;      // blends closer than 1.5 FWHM merge
  double centroid_sigma_px = 0.1;  // 0.05-0.2 px
  double mag_limit = 15.5;         // detection depth
  double missing_fraction = 0.1;
  int spurious = 8;    // random detections (cosmic rays, noise peaks)
  int hot_pixels = 6;  // fixed, some as bright as a bright star
  int max_stars = 300;
  std::optional<Sip> sip;  // a distortion of the true WCS
};

struct SyntheticFrame {
  Wcs truth;
  std::vector<ImageStar> stars;
  int n_true = 0;  // stars from the catalog in the list
};

inline SyntheticFrame make_frame(const Catalog& catalog, const FrameSpec& spec,
                                 std::uint64_t seed) {
  using core::Angle;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  SyntheticFrame out;
  const double cx = (spec.width_px + 1) / 2.0, cy = (spec.height_px + 1) / 2.0;
  auto wcs =
      Wcs::from_pointing({Angle::from_deg(spec.ra_deg), Angle::from_deg(spec.dec_deg)}, cx, cy,
                         spec.scale_arcsec_per_px, Angle::from_deg(spec.pa_deg), spec.parity);
  out.truth = *wcs;
  if (spec.sip) {
    auto t = Wcs::tan(out.truth.tan_parameters(), spec.sip);
    out.truth = *t;
  }
  const double radius =
      0.5 * std::hypot(spec.width_px, spec.height_px) * spec.scale_arcsec_per_px / 3600.0 * 1.05;
  auto stars = catalog.cone({spec.ra_deg, spec.dec_deg, radius, spec.mag_limit});
  struct Det {
    double x, y, flux;
  };
  std::vector<Det> dets;
  for (const auto& s : *stars) {
    auto p = out.truth.sky_to_pixel({Angle::from_deg(s.ra_deg), Angle::from_deg(s.dec_deg)});
    if (!p) continue;
    const double x = (*p)[0], y = (*p)[1];
    if (x < 0.5 || y < 0.5 || x > spec.width_px + 0.5 || y > spec.height_px + 0.5) continue;
    dets.push_back({x, y, std::pow(10.0, -0.4 * (s.mag - 20.0)) * (1.0 + 0.1 * gauss(rng))});
  }
  // Blends: the fainter of two stars closer than 1.5 FWHM is lost in the brighter one.
  std::sort(dets.begin(), dets.end(), [](const Det& a, const Det& b) { return a.flux > b.flux; });
  const double blend_px = 1.5 * spec.seeing_arcsec / spec.scale_arcsec_per_px;
  std::vector<Det> kept;
  for (const auto& d : dets) {
    bool blended = false;
    for (const auto& k : kept)
      if (std::hypot(k.x - d.x, k.y - d.y) < blend_px) blended = true;
    if (blended || uni(rng) < spec.missing_fraction) continue;
    kept.push_back(d);
  }
  for (const auto& d : kept)
    out.stars.push_back({d.x + spec.centroid_sigma_px * gauss(rng),
                         d.y + spec.centroid_sigma_px * gauss(rng), d.flux});
  out.n_true = static_cast<int>(out.stars.size());
  const double bright = kept.empty() ? 1e4 : kept.front().flux;
  for (int i = 0; i < spec.spurious; ++i)
    out.stars.push_back({0.5 + uni(rng) * spec.width_px, 0.5 + uni(rng) * spec.height_px,
                         bright * std::pow(10.0, -3.0 * uni(rng))});
  // Hot pixels at fixed places (the same for every frame of a camera), bright ones included.
  std::mt19937_64 hot(12345);
  for (int i = 0; i < spec.hot_pixels; ++i)
    out.stars.push_back(
        {1.0 + std::floor(std::uniform_real_distribution<double>(0, 1)(hot) * spec.width_px),
         1.0 + std::floor(std::uniform_real_distribution<double>(0, 1)(hot) * spec.height_px),
         bright * (i < 2 ? 2.0 : 0.1)});
  std::sort(out.stars.begin(), out.stars.end(),
            [](const ImageStar& a, const ImageStar& b) { return a.flux > b.flux; });
  if (static_cast<int>(out.stars.size()) > spec.max_stars) out.stars.resize(spec.max_stars);
  // Detector order is not flux order.
  std::shuffle(out.stars.begin(), out.stars.end(), rng);
  return out;
}

// A position `offset_deg` away from (ra, dec) towards position angle `pa_deg`.
inline core::SkyPosition offset_position(double ra_deg, double dec_deg, double offset_deg,
                                         double pa_deg) {
  constexpr double k = 3.14159265358979323846 / 180.0;
  const double d = dec_deg * k, r = offset_deg * k, p = pa_deg * k;
  const double dec2 =
      std::asin(std::sin(d) * std::cos(r) + std::cos(d) * std::sin(r) * std::cos(p));
  const double dra = std::atan2(std::sin(p) * std::sin(r) * std::cos(d),
                                std::cos(r) - std::sin(d) * std::sin(dec2));
  double ra2 = std::fmod(ra_deg + dra / k, 360.0);
  if (ra2 < 0) ra2 += 360.0;
  return {core::Angle::from_deg(ra2), core::Angle::from_deg(dec2 / k)};
}

inline double separation_arcsec(core::SkyPosition a, core::SkyPosition b) {
  return core::separation(a.ra, a.dec, b.ra, b.dec).arcsec();
}

// A sky lvmagp's catalogs do not hold: the full Tycho-2 index plus faint synthetic stars (from
// 11.5) of a seed no solver is given, and two catalogs to solve it with: Tycho-2 alone, and a
// stale deep one (Tycho-2 + another seed's faint stars). All null without the Tycho-2 index.
// The true sky as a deep survey lists it (the role of a Gaia extract): every star of `truth` but
// 1 % (by id), its position off by N(0, 20 mas) per axis (Gaia DR3's catalogue errors carried
// from 2016 by the proper-motion errors are a few mas; 20 is pessimistic), its magnitude in
// another band (+0.2, 0.1 scatter), so the brightness order differs from the frame's.
class SurveyCatalog final : public Catalog {
 public:
  explicit SurveyCatalog(std::shared_ptr<const Catalog> truth) : truth_(std::move(truth)) {}
  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override {
    ConeQuery q = query;
    q.mag_limit += 0.5;  // band offset and scatter move stars across the limit both ways
    auto stars = truth_->cone(q);
    if (!stars) return stars;
    std::vector<CatalogStar> out;
    for (CatalogStar c : *stars) {
      std::mt19937_64 rng(c.id * 0x9E3779B97F4A7C15ull + 17);
      std::normal_distribution<double> g(0.0, 1.0);
      if (std::uniform_real_distribution<double>(0.0, 1.0)(rng) < 0.01) continue;
      const double cos_dec = std::max(std::cos(c.dec_deg * 3.141592653589793 / 180.0), 1e-6);
      c.ra_deg += g(rng) * 20e-3 / 3600.0 / cos_dec;
      c.dec_deg = std::clamp(c.dec_deg + g(rng) * 20e-3 / 3600.0, -90.0, 90.0);
      c.ra_deg = std::fmod(c.ra_deg + 360.0, 360.0);
      c.mag += 0.2 + 0.1 * g(rng);
      if (c.mag <= query.mag_limit) out.push_back(c);
    }
    return out;
  }
  std::string name() const override { return "survey(" + truth_->name() + ")"; }

 private:
  std::shared_ptr<const Catalog> truth_;
};

struct RealSky {
  std::shared_ptr<const Catalog> truth;   // what the frames show
  std::shared_ptr<const Catalog> tycho2;  // the real catalog alone
  std::shared_ptr<const Catalog> stale;   // Tycho-2 + another seed's faint stars
  std::shared_ptr<const Catalog> survey;  // the truth as a deep survey lists it (SurveyCatalog)
};
inline RealSky real_sky() {
  RealSky s;
  auto tycho = Tycho2Catalog::open(CatalogOptions{}.tycho2_path);
  if (!tycho) return s;
  auto faint = [](std::uint64_t seed) {
    SyntheticCatalogOptions o;
    o.seed = seed;
    o.bright_mag = 11.5;
    return *SyntheticCatalog::create(o);
  };
  s.tycho2 = *tycho;
  s.truth = std::make_shared<CombinedCatalog>(
      std::vector<std::shared_ptr<const Catalog>>{*tycho, faint(1001)});
  s.stale = std::make_shared<CombinedCatalog>(
      std::vector<std::shared_ptr<const Catalog>>{*tycho, faint(7)});
  s.survey = std::make_shared<SurveyCatalog>(s.truth);
  return s;
}

// Shared catalog of the tests (Tycho-2 + synthetic; synthetic only if the index is absent).
inline std::shared_ptr<const Catalog> test_catalog() {
  auto c = simulated_sky(CatalogOptions{});
  return c ? c->catalog : nullptr;
}

}  // namespace lvmagp::astrometry::testing
