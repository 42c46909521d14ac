// Shared helpers of the catalog tests: independent geometry (core::separation, not the
// catalogs' chord test) and set operations on star lists.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "../support/temp_dir.hpp"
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

// The catalog tests' scratch directories (tests/support/temp_dir.hpp).
using lvmagp::testing::TempDir;

// n stars uniform on the sphere (or in the cone when given), seeded; ids 1..n (source kTable),
// mags uniform in [mag_lo, mag_hi), proper motions normal with sigma pm_sigma_mas_yr.
inline std::vector<CatalogStar> random_stars(std::size_t n, std::uint64_t seed, double mag_lo,
                                             double mag_hi, double pm_sigma_mas_yr,
                                             const ConeQuery* within = nullptr) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> pm(0.0, pm_sigma_mas_yr);
  std::vector<CatalogStar> stars;
  while (stars.size() < n) {
    CatalogStar s;
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    s.ra_deg = 360.0 * u(rng);
    s.dec_deg = std::asin(2.0 * u(rng) - 1.0) / kDeg;
    if (within != nullptr) {
      // Uniform on the cap: cos(r) uniform, then the spherical triangle from the centre.
      const double r = std::acos(1.0 - u(rng) * (1.0 - std::cos(within->radius_deg * kDeg)));
      const double az = 2.0 * 3.14159265358979323846 * u(rng);
      const double d0 = within->dec_deg * kDeg;
      const double sin_dec = std::sin(d0) * std::cos(r) + std::cos(d0) * std::sin(r) * std::cos(az);
      const double dec = std::asin(std::clamp(sin_dec, -1.0, 1.0));
      const double dra = std::atan2(std::sin(az) * std::sin(r) * std::cos(d0),
                                    std::cos(r) - std::sin(d0) * sin_dec);
      s.ra_deg = std::fmod(within->ra_deg + dra / kDeg + 720.0, 360.0);
      s.dec_deg = dec / kDeg;
      if (separation_deg(s, *within) > within->radius_deg) continue;  // rounding at the border
    }
    if (s.ra_deg >= 360.0) continue;
    s.id = make_star_id(CatalogSource::kTable, stars.size() + 1);
    s.mag = mag_lo + (mag_hi - mag_lo) * u(rng);
    s.pmra_mas_yr = pm(rng);
    s.pmdec_mas_yr = pm(rng);
    stars.push_back(s);
  }
  return stars;
}

// The stars of `stars` inside the cone, by Vincenty separation (brute force), sorted by id;
// `ambiguous` counts those within 1e-7 deg of the border (left out).
inline std::vector<CatalogStar> brute_force_cone(const std::vector<CatalogStar>& stars,
                                                 const ConeQuery& q, int* ambiguous) {
  std::vector<CatalogStar> out;
  for (const auto& [id, s] : inside(stars, q, 1e-7, ambiguous)) out.push_back(s);
  return out;
}

}  // namespace lvmagp::astrometry::testing
