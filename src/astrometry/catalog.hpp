// astrometry/catalog.hpp: star catalogs behind one interface, shared by the renderer and solver.
//
// A Catalog answers cone searches with stars at ICRS J2000 positions (epoch J2000.0) with proper
// motions and a magnitude in the guide band (V for Tycho-2, G-like for the synthetic stars).
// Implementations (catalog_tycho2.hpp, catalog_synthetic.hpp, catalog_table.hpp,
// catalog_healpix.hpp, catalog_index.hpp, CombinedCatalog below; catalog_spec.hpp opens one from a
// spec string) answer the same cone the same way for their lifetime: cone() is const and safe to
// call from many threads (a lazy cache, where there is one, is guarded inside). Results are
// deterministic: the same query gives the same stars in the same order (sorted by id).
// Failures (a missing or corrupt catalog file, a bad query) come back as core::Error.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::astrometry {

// One catalog star. Positions are ICRS at epoch J2000.0.
struct CatalogStar {
  std::uint64_t id = 0;       // unique within its catalog; the source catalog sets the high bits
  double ra_deg = 0.0;        // ICRS right ascension [0, 360)
  double dec_deg = 0.0;       // ICRS declination [-90, 90]
  double pmra_mas_yr = 0.0;   // proper motion in RA, mu_alpha * cos(Dec), mas/yr
  double pmdec_mas_yr = 0.0;  // proper motion in Dec, mas/yr
  double mag = 0.0;           // guide-band magnitude
};

// A cone search: every star within radius_deg of (ra_deg, dec_deg) and brighter than (or equal
// to) mag_limit. radius_deg in (0, 180]; dec_deg in [-90, 90]; invalid values are an error.
struct ConeQuery {
  double ra_deg = 0.0;
  double dec_deg = 0.0;
  double radius_deg = 0.5;
  double mag_limit = 17.0;
};

// Checks a query: a message names the field, its value and the rule it breaks.
core::Status validate(const ConeQuery& query);

// The Julian epoch of every CatalogStar position (J2000.0 = JD 2451545.0 TT).
inline constexpr double kCatalogEpochYr = 2000.0;

// A star's ICRS position moved by its proper motion over `years` Julian years (negative: back in
// time). The star moves on a straight line in space with its velocity tangent at the catalog
// epoch (zero radial velocity, the parallax ignored): the tangent-plane step renormalised, as
// ERFA's eraStarpm does for a distant star; valid at the poles.
core::SkyPosition apply_proper_motion(const CatalogStar& star, double years);

// The star as a catalog of epoch +years would list it: position moved as apply_proper_motion
// does and the proper motion turned to the new position's east/north axes (the same straight
// line in space, no radial velocity), so propagating by -years comes back to the star's position
// to third order in the displacement (0.1 mas for Barnard's star over 16 years) and to its proper
// motion to second order (0.013 mas/yr of Barnard's 10362). Other fields are copied;
// with years == 0 or no proper motion the star comes back bit for bit.
CatalogStar propagate_star(const CatalogStar& star, double years);

class Catalog {
 public:
  virtual ~Catalog() = default;
  // Stars inside the cone, sorted by id.
  virtual core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const = 0;
  // A short name for logs and headers ("tycho2", "synthetic", "tycho2+synthetic").
  virtual std::string name() const = 0;
};

// Which catalog a star came from: the top 8 bits of CatalogStar::id.
// kTable: a user's table file or a HEALPix directory built from such files (catalog_table.hpp,
// catalog_healpix.hpp); kIndex: astrometry.net index files other than Tycho-2 (catalog_index.hpp).
enum class CatalogSource : std::uint8_t {
  kTycho2 = 1,
  kSynthetic = 2,
  kCsv = 3,
  kTable = 4,
  kIndex = 5,
};
constexpr std::uint64_t make_star_id(CatalogSource source, std::uint64_t local_id) {
  return (static_cast<std::uint64_t>(source) << 56) | (local_id & ((std::uint64_t{1} << 56) - 1));
}
constexpr CatalogSource source_of(std::uint64_t id) {
  return static_cast<CatalogSource>(id >> 56);
}

// Several catalogs as one: cone() concatenates the members' answers (ids stay unique because
// each member catalog sets its own high bits). Does not de-duplicate stars between members:
// members are meant to be disjoint in magnitude (Tycho-2 bright end, synthetic faint end).
class CombinedCatalog final : public Catalog {
 public:
  explicit CombinedCatalog(std::vector<std::shared_ptr<const Catalog>> members);
  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const override;
  std::string name() const override;

 private:
  std::vector<std::shared_ptr<const Catalog>> members_;
};

// The simulator's sky: real Tycho-2 stars brighter than handover_mag plus synthetic stars from
// handover_mag to faint_mag (see catalog_tycho2.hpp for why 10.0 is where the index stops being
// complete). The synthetic stars exist only in the simulation, so this is never a solver's
// catalog: the guider and `lvmagp solve` take real catalogs (catalog_spec.hpp), and in
// simulation a survey-like export of this sky (sim/sky_export.hpp).
struct CatalogOptions {
  // The astrometry.net Tycho-2 index (Debian astrometry-data-tycho2-07-littleendian).
  std::string tycho2_path = "/usr/share/astrometry/index-tycho2-07.littleendian.fits";
  // Tycho-2 gives the stars with mag < handover_mag, the synthetic catalog those with
  // mag >= handover_mag: no gap, no double counting. Must lie in [4, faint_mag].
  double handover_mag = 10.0;
  // Faintest synthetic star (G-like); the paper's guide stars reach G ~ 17.
  double faint_mag = 17.0;
  // Seed of the synthetic sky: the same seed gives the same stars everywhere.
  std::uint64_t synthetic_seed = 1;
  // HEALPix NESTED resolution of the synthetic cells; a power of two in [16, 8192].
  int synthetic_nside = 512;
  // When true, a missing Tycho-2 index is an error instead of a synthetic-only sky.
  bool require_tycho2 = false;
};

// Checks the options: a message names the field, its value and the rule it breaks.
core::Status validate(const CatalogOptions& options);

// What simulated_sky built; warning is empty when Tycho-2 was loaded.
struct SimulatedSky {
  std::shared_ptr<const Catalog> catalog;
  bool has_tycho2 = false;
  // Warning-level note for the log, e.g. "Tycho-2 index /usr/... not found: synthetic stars only
  // (no stars brighter than 10.0)". Empty when both members are present.
  std::string warning;
};

// Tycho-2 + synthetic as one CombinedCatalog ("tycho2+synthetic"), or synthetic only (full range
// handover_mag..faint_mag is NOT extended to the bright end) when the index file is absent and
// require_tycho2 is false. Errors: invalid options; a corrupt index; a missing one if required.
core::Result<SimulatedSky> simulated_sky(const CatalogOptions& options);

}  // namespace lvmagp::astrometry
