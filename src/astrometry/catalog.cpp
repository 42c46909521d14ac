#include "astrometry/catalog.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/catalog_tycho2.hpp"

namespace lvmagp::astrometry {

core::Status validate(const ConeQuery& q) {
  using core::ErrorCode;
  if (!std::isfinite(q.ra_deg)) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("cone ra_deg {} must be finite", q.ra_deg));
  }
  if (!(q.dec_deg >= -90.0 && q.dec_deg <= 90.0)) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("cone dec_deg {} must be in [-90, 90]", q.dec_deg));
  }
  if (!(q.radius_deg > 0.0 && q.radius_deg <= 180.0)) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("cone radius_deg {} must be in (0, 180]", q.radius_deg));
  }
  if (std::isnan(q.mag_limit)) {
    return core::fail(ErrorCode::kInvalidArgument, "cone mag_limit is NaN");
  }
  return core::ok();
}

CombinedCatalog::CombinedCatalog(std::vector<std::shared_ptr<const Catalog>> members)
    : members_(std::move(members)) {}

core::Result<std::vector<CatalogStar>> CombinedCatalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());
  std::vector<CatalogStar> stars;
  for (const auto& member : members_) {
    auto part = member->cone(query);
    if (!part) return part;
    stars.insert(stars.end(), part->begin(), part->end());
  }
  // Each member is sorted by id and owns its own high bits; a merge keeps the order global.
  std::sort(stars.begin(), stars.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return stars;
}

std::string CombinedCatalog::name() const {
  std::string joined;
  for (const auto& member : members_) {
    if (!joined.empty()) joined += '+';
    joined += member->name();
  }
  return joined;
}

core::Status validate(const CatalogOptions& o) {
  using core::ErrorCode;
  if (!(o.handover_mag >= 4.0 && o.handover_mag <= o.faint_mag)) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("catalog handover_mag {} must be in [4, faint_mag = {}]",
                                  o.handover_mag, o.faint_mag));
  }
  SyntheticCatalogOptions synthetic;
  synthetic.seed = o.synthetic_seed;
  synthetic.nside = o.synthetic_nside;
  synthetic.bright_mag = o.handover_mag;
  synthetic.faint_mag = o.faint_mag;
  if (auto valid = validate(synthetic); !valid) {
    return core::fail(ErrorCode::kInvalidArgument, "catalog: " + valid.error().message);
  }
  return core::ok();
}

core::Result<DefaultCatalog> default_catalog(const CatalogOptions& options) {
  if (auto valid = validate(options); !valid) return tl::unexpected(valid.error());
  SyntheticCatalogOptions synthetic_options;
  synthetic_options.seed = options.synthetic_seed;
  synthetic_options.nside = options.synthetic_nside;
  synthetic_options.bright_mag = options.handover_mag;
  synthetic_options.faint_mag = options.faint_mag;
  auto synthetic = SyntheticCatalog::create(synthetic_options);
  if (!synthetic) return tl::unexpected(synthetic.error());

  DefaultCatalog result;
  auto tycho2 = Tycho2Catalog::open(options.tycho2_path, options.handover_mag);
  if (!tycho2) {
    if (tycho2.error().code != core::ErrorCode::kNotFound || options.require_tycho2) {
      return tl::unexpected(tycho2.error());
    }
    result.catalog = *synthetic;
    result.warning = fmt::format("{}: synthetic stars only, none brighter than {}",
                                 tycho2.error().message, options.handover_mag);
    return result;
  }
  result.has_tycho2 = true;
  result.catalog = std::make_shared<CombinedCatalog>(
      std::vector<std::shared_ptr<const Catalog>>{*tycho2, *synthetic});
  return result;
}

}  // namespace lvmagp::astrometry
