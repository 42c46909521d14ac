// sim/sky_export.hpp: the simulated sky as a survey would publish it, for the guider to solve with.
//
// The renderer draws the simulated sky exactly; the guider must not hold that list. As Gaia is
// for the real sky, export_sky lists the stars of some cones with a survey's errors: a position
// error per axis, a proper-motion error, a photometric error and band offset (a G-band catalog
// against the cameras' band) and a fraction of stars missing (crowding, the survey's own gaps).
// The result is written with astrometry::write_catalog_table and loaded back through
// astrometry::open_catalog, the path of a user's Gaia extract. Pure: the same sky, cones and
// options give the same list. Errors: the sky's cone errors; invalid options (named).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "astrometry/catalog.hpp"
#include "core/result.hpp"

namespace lvmagp::sim {

struct SkyExportOptions {
  // Per-axis position error at the faint limit, mas, shrinking by 10^(0.2 (mag - faint)) for
  // brighter stars: pessimistic against Gaia DR3 (~0.1 mas at G = 17, 0.02 mas at 15), and still
  // far below what a 1"/px frame can see. >= 0.
  double position_sigma_mas = 0.5;
  double pm_sigma_mas_yr = 0.5;    // per axis at the faint limit, scaled likewise. >= 0
  double faint_mag = 17.0;         // stars fainter than this are not listed
  double mag_sigma = 0.03;         // photometric error, mag. >= 0
  double band_offset_mag = 0.1;    // catalog band minus the cameras' band, mag
  double missing_fraction = 0.01;  // stars left out at random, [0, 1)
  std::uint64_t seed = 1;
};

core::Status validate(const SkyExportOptions& options);

// The stars of the sky within the cones (ConeQuery::mag_limit is ignored: options.faint_mag
// applies), each once, sorted by id, with the survey's errors.
core::Result<std::vector<astrometry::CatalogStar>> export_sky(
    const astrometry::Catalog& sky, std::span<const astrometry::ConeQuery> cones,
    const SkyExportOptions& options = {});

}  // namespace lvmagp::sim
