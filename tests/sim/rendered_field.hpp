// Rendered test frames with known stars for the detection tests (tests/sim, tests/apps): a
// catalog of stars the test places itself in FITS pixels, the frame's true WCS, magnitudes for a
// wanted flux or PSF-fit SNR, and matching of detections to the truth table.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "astrometry/catalog.hpp"
#include "astrometry/wcs.hpp"
#include "core/angle.hpp"
#include "sim/camera_model.hpp"
#include "sim/psf.hpp"
#include "sim/renderer.hpp"

namespace lvmagp::sim::rendered {

// A catalog holding exactly the stars a test placed.
class ListCatalog final : public astrometry::Catalog {
 public:
  explicit ListCatalog(std::vector<astrometry::CatalogStar> stars) : stars_(std::move(stars)) {}
  core::Result<std::vector<astrometry::CatalogStar>> cone(
      const astrometry::ConeQuery& q) const override {
    std::vector<astrometry::CatalogStar> out;
    for (const auto& s : stars_) {
      const double sep =
          core::separation(core::Angle::from_deg(q.ra_deg), core::Angle::from_deg(q.dec_deg),
                           core::Angle::from_deg(s.ra_deg), core::Angle::from_deg(s.dec_deg))
              .deg();
      if (sep <= q.radius_deg && s.mag <= q.mag_limit) out.push_back(s);
    }
    return out;
  }
  std::string name() const override { return "placed"; }

 private:
  std::vector<astrometry::CatalogStar> stars_;
};

constexpr double kRaDeg = 150.0, kDecDeg = -30.0;

inline Pointing pointing() {
  return Pointing{{core::Angle::from_deg(kRaDeg), core::Angle::from_deg(kDecDeg)},
                  core::Angle::from_deg(0.0),
                  1};
}

// The true WCS of a frame at pointing(), built as the renderer documents it (CRPIX at the centre).
inline astrometry::Wcs field_wcs(const CameraModel& cam) {
  auto wcs = astrometry::Wcs::from_pointing(
      pointing().centre, 0.5 * (cam.width_px + 1), 0.5 * (cam.height_px + 1),
      cam.plate_scale_arcsec_per_px(), core::Angle::from_deg(0.0), 1);
  EXPECT_TRUE(wcs);
  return std::move(*wcs);
}

// Magnitude of a star collecting flux_e electrons in exposure_s (the camera's zero point).
inline double mag_for_flux(const CameraModel& cam, double flux_e, double exposure_s) {
  return -2.5 * std::log10(flux_e / (cam.star_e_per_s(0.0) * exposure_s));
}

// A catalog star at FITS pixel (x, y) of a frame with this WCS.
inline astrometry::CatalogStar star_at(const astrometry::Wcs& wcs, std::uint64_t id, double x,
                                       double y, double mag) {
  auto sky = wcs.pixel_to_sky(x, y);
  EXPECT_TRUE(sky);
  return {id, sky->ra.wrap_0_360().deg(), sky->dec.deg(), 0.0, 0.0, mag};
}

// PSF-fit SNR of a star of flux_e centred on a pixel: F / sigma_F, with sigma_F the Cramer-Rao
// error of the flux at known position and background, sigma_F^-2 = sum_i p_i^2 / (F p_i + b + r^2)
// (p_i the pixel fractions of the PSF, b the background e-/px, r the read noise e-).
inline double psf_snr(const PixelPsf& psf, double flux_e, double background_e,
                      double read_noise_e) {
  const int r = psf.radius_px();
  double info = 0.0;
  for (int j = -r; j <= r; ++j)
    for (int i = -r; i <= r; ++i) {
      const double p = psf.pixel_fraction(i, j);
      if (p > 0) info += p * p / (flux_e * p + background_e + read_noise_e * read_noise_e);
    }
  return flux_e * std::sqrt(info);
}

// The flux (e-) giving a PSF-fit SNR (bisection in log flux).
inline double flux_for_snr(const PixelPsf& psf, double snr, double background_e,
                           double read_noise_e) {
  double lo = 1.0, hi = 1e9;
  for (int it = 0; it < 80; ++it) {
    const double mid = std::sqrt(lo * hi);
    (psf_snr(psf, mid, background_e, read_noise_e) < snr ? lo : hi) = mid;
  }
  return std::sqrt(lo * hi);
}

// Index of the nearest point to (x, y) within radius_px in xs/ys, or -1.
template <class Points, class X, class Y>
int nearest(const Points& points, X x_of, Y y_of, double x, double y, double radius_px) {
  int best = -1;
  double best_d2 = radius_px * radius_px;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const double dx = x_of(points[k]) - x, dy = y_of(points[k]) - y, d2 = dx * dx + dy * dy;
    if (d2 <= best_d2) {
      best_d2 = d2;
      best = static_cast<int>(k);
    }
  }
  return best;
}

}  // namespace lvmagp::sim::rendered
