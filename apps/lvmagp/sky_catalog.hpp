// apps/lvmagp/sky_catalog.hpp: the catalog a guider solves with in the simulated observatory
// (`lvmagp demo`, `lvmagp pointing`): the simulated sky as a survey lists it (sim/sky_export.hpp)
// around the places the run will look at, written as a Gaia-style FITS table and read back
// through astrometry::open_catalog, as a user's extract is; or the config's own `catalogs:`.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"
#include "core/config.hpp"
#include "core/result.hpp"

namespace lvmagp::app {

// The sky exported around each target: the cameras' field, a blind pointing error and the
// acquisition's first offsets, deg.
inline constexpr double kSkyExportRadiusDeg = 1.5;

// The export of `sky` over `cones` (survey errors seeded by `seed`), kept as
// KEEP_DIR/sky_export.fits when keep_dir is not empty, else written to a private temporary
// directory removed once read.
core::Result<std::shared_ptr<const astrometry::Catalog>> exported_sky_catalog(
    const astrometry::Catalog& sky, const std::vector<astrometry::ConeQuery>& cones,
    std::uint64_t seed, const std::string& keep_dir);

// The guider's catalogs: the config's `catalogs:` when it names its own, else (the default
// Tycho-2 alone holds none of the simulated sky's faint stars) the sky export.
core::Result<std::vector<std::shared_ptr<const astrometry::Catalog>>> guider_catalogs(
    const astrometry::Catalog& sky, const std::vector<astrometry::ConeQuery>& cones,
    std::uint64_t seed, const std::string& keep_dir, const core::ObservatoryConfig& config);

}  // namespace lvmagp::app
