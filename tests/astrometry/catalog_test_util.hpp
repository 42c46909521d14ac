// Shared helpers of the catalog tests: independent geometry (core::separation, not the
// catalogs' chord test) and set operations on star lists.
#pragma once

#include <algorithm>
#include <map>
#include <vector>

#include "astrometry/catalog.hpp"
#include "core/angle.hpp"

namespace lvmagp::astrometry::testing {

inline double separation_deg(double ra1, double dec1, double ra2, double dec2) {
  using core::Angle;
  return core::separation(Angle::from_deg(ra1), Angle::from_deg(dec1), Angle::from_deg(ra2),
                          Angle::from_deg(dec2))
      .deg();
}

inline double separation_deg(const CatalogStar& s, const ConeQuery& q) {
  return separation_deg(s.ra_deg, s.dec_deg, q.ra_deg, q.dec_deg);
}

// Stars of `stars` inside query (by Vincenty separation), skipping any within margin_deg of the
// border where rounding of the two distance formulas may disagree; `ambiguous` counts those.
inline std::map<std::uint64_t, CatalogStar> inside(const std::vector<CatalogStar>& stars,
                                                   const ConeQuery& q, double margin_deg,
                                                   int* ambiguous) {
  std::map<std::uint64_t, CatalogStar> out;
  for (const auto& s : stars) {
    const double d = separation_deg(s, q);
    if (std::abs(d - q.radius_deg) < margin_deg) {
      if (ambiguous != nullptr) ++*ambiguous;
      continue;
    }
    if (d < q.radius_deg && s.mag <= q.mag_limit) out[s.id] = s;
  }
  return out;
}

inline bool same_star(const CatalogStar& a, const CatalogStar& b) {
  return a.id == b.id && a.ra_deg == b.ra_deg && a.dec_deg == b.dec_deg && a.mag == b.mag &&
         a.pmra_mas_yr == b.pmra_mas_yr && a.pmdec_mas_yr == b.pmdec_mas_yr;
}

// Checks that `cone`'s stars are exactly the stars of `covering` cones that fall inside `cone`.
// Returns a description of the first difference, or "" when they agree.
inline std::string compare_with_union(const Catalog& catalog, const ConeQuery& cone,
                                      const std::vector<ConeQuery>& covering) {
  // 1e-7 deg = 0.36 mas: far above double rounding of either distance formula (~1e-12 deg),
  // far below the typical star spacing, so only a star on the border itself is skipped.
  constexpr double kMarginDeg = 1e-7;
  auto direct = catalog.cone(cone);
  if (!direct) return "cone failed: " + direct.error().brief();
  std::vector<CatalogStar> pooled;
  for (const auto& q : covering) {
    auto part = catalog.cone(q);
    if (!part) return "covering cone failed: " + part.error().brief();
    pooled.insert(pooled.end(), part->begin(), part->end());
  }
  auto want = inside(pooled, cone, kMarginDeg, nullptr);
  auto got = inside(*direct, cone, kMarginDeg, nullptr);
  if (direct->size() < got.size()) return "duplicate ids in the cone";
  for (const auto& [id, s] : want) {
    auto it = got.find(id);
    if (it == got.end()) return "star " + std::to_string(id) + " missing from the cone";
    if (!same_star(it->second, s)) return "star " + std::to_string(id) + " differs";
  }
  for (const auto& [id, s] : got) {
    if (!want.contains(id)) return "star " + std::to_string(id) + " not in the covering cones";
  }
  return "";
}

}  // namespace lvmagp::astrometry::testing
