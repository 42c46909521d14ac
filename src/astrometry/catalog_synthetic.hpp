// astrometry/catalog_synthetic.hpp: deterministic synthetic faint stars over the whole sky.
//
// The sky is cut into HEALPix NESTED cells at a fixed nside. Each cell's stars come from a
// generator seeded by (seed, nside, cell, magnitude bin) alone, with positions uniform inside the
// cell (points drawn in the cell's bounding cap, kept when vec2pix_nest gives the cell), so a
// cone's answer does not depend on the cone: no seams at cell borders, RA 0/360 or the poles.
// Density follows Galactic latitude (Notes). Magnitudes are G-like, in [bright_mag, faint_mag).
// Proper motions: Gaussian, sigma pm_sigma_mas_yr per axis. Immutable after construction;
// cone() is const, lock-free and safe from many threads. Bad options/queries are core::Error.
//
// Notes
// 1. Counts N(<m) per deg^2 averaged over the sky: the Tycho-2 + UCAC4 table of HNSKY
//    (hnsky.com/star_count.htm, m = 0..16), extended to 17 with its 15-16 slope (0.35 dex/mag).
// 2. Latitude: N(<m, b) = Nmean(<m) * exp(-|sin b| / h(m)) / (h (1 - exp(-1/h))), whose sky
//    average is Nmean. h(m) sets the plane/pole ratio R = exp(1/h); log10 R rises linearly from
//    0.6 at m = 10 (fitted to the Tycho-2 index itself, complete there: 14.3 stars/deg^2 brighter
//    than 10 at |b| < 10 and 3.7 at |b| > 80, a ratio of 3.9; the model gives 15.2 and 4.3, the
//    HNSKY mean being ~15% above the index's) to 1.7 at m = 17, since faint counts concentrate
//    more to the plane (Bahcall & Soneira 1980, ApJS 44, 73). At G < 17 this
//    gives ~390 stars/deg^2 (~55 per 26.9' x 18.5' guide frame) at |b| = 90 and ~19000/deg^2
//    (~2700 per frame) at b = 0. No longitude dependence, no extinction patches, no clusters.
// 3. Density is evaluated at each cell's centre (a step of < 1% between cells at nside 512).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "astrometry/catalog.hpp"

namespace lvmagp::astrometry {

struct SyntheticCatalogOptions {
  // Seed of the sky; the same seed gives the same stars.
  std::uint64_t seed = 1;
  // HEALPix NESTED resolution; a power of two in [16, 8192]. 512 = 6.9' cells: a 0.5 deg cone
  // generates ~2x its area in cells.
  int nside = 512;
  // Brightest synthetic star: where the real catalog stops being complete (CatalogOptions).
  double bright_mag = 10.0;
  // Faintest synthetic star (exclusive), in [bright_mag, 21].
  double faint_mag = 17.0;
  // Proper motion spread per axis, mas/yr (faint field stars: a few mas/yr).
  double pm_sigma_mas_yr = 4.0;
};

// Checks the options: a message names the field, its value and the rule it breaks.
core::Status validate(const SyntheticCatalogOptions& options);

class SyntheticCatalog final : public Catalog {
 public:
  static core::Result<std::shared_ptr<SyntheticCatalog>> create(
      const SyntheticCatalogOptions& options);

  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override;
  std::string name() const override { return "synthetic"; }

  const SyntheticCatalogOptions& options() const { return options_; }

  // Model density: stars per deg^2 with bright_mag <= m < mag at Galactic latitude b_deg.
  double density_per_deg2(double b_deg, double mag) const;

 private:
  explicit SyntheticCatalog(const SyntheticCatalogOptions& options) : options_(options) {}
  SyntheticCatalogOptions options_;
};

// Stars per deg^2 brighter than mag at Galactic latitude b_deg (Notes 1-2), any mag in [0, 21].
double synthetic_cumulative_density_per_deg2(double b_deg, double mag);

}  // namespace lvmagp::astrometry
