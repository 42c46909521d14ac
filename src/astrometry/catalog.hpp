// astrometry/catalog.hpp: star catalogs behind one interface, shared by the renderer and solver.
//
// A Catalog answers cone searches with stars at ICRS J2000 positions (epoch J2000.0) with proper
// motions and a magnitude in the guide band (V for Tycho-2, G-like for the synthetic stars).
// Implementations (catalog_tycho2.hpp, catalog_synthetic.hpp, CombinedCatalog below) are
// immutable after construction: cone() is const and safe to call from many threads. Results are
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
  std::uint64_t id = 0;      // unique within its catalog; the source catalog sets the high bits
  double ra_deg = 0.0;       // ICRS right ascension [0, 360)
  double dec_deg = 0.0;      // ICRS declination [-90, 90]
  double pmra_mas_yr = 0.0;  // proper motion in RA, mu_alpha * cos(Dec), mas/yr
  double pmdec_mas_yr = 0.0; // proper motion in Dec, mas/yr
  double mag = 0.0;          // guide-band magnitude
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

class Catalog {
 public:
  virtual ~Catalog() = default;
  // Stars inside the cone, sorted by id.
  virtual core::Result<std::vector<CatalogStar>> cone(const ConeQuery& query) const = 0;
  // A short name for logs and headers ("tycho2", "synthetic", "tycho2+synthetic").
  virtual std::string name() const = 0;
};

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

}  // namespace lvmagp::astrometry
