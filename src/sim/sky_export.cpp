#include "sim/sky_export.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "sim/rng.hpp"

namespace lvmagp::sim {

core::Status validate(const SkyExportOptions& o) {
  auto bad = [](std::string m) {
    return core::fail(core::ErrorCode::kInvalidArgument, "sky export: " + std::move(m));
  };
  for (auto [name, v] :
       {std::pair{"position_sigma_mas", o.position_sigma_mas},
        std::pair{"pm_sigma_mas_yr", o.pm_sigma_mas_yr}, std::pair{"mag_sigma", o.mag_sigma}})
    if (!(v >= 0.0) || !std::isfinite(v)) return bad(fmt::format("{} {} must be >= 0", name, v));
  if (!std::isfinite(o.faint_mag) || !std::isfinite(o.band_offset_mag))
    return bad(fmt::format("faint_mag {} and band_offset_mag {} must be finite", o.faint_mag,
                           o.band_offset_mag));
  if (!(o.missing_fraction >= 0.0 && o.missing_fraction < 1.0))
    return bad(fmt::format("missing_fraction {} must be in [0, 1)", o.missing_fraction));
  return core::ok();
}

core::Result<std::vector<astrometry::CatalogStar>> export_sky(
    const astrometry::Catalog& sky, std::span<const astrometry::ConeQuery> cones,
    const SkyExportOptions& o) {
  if (auto v = validate(o); !v) return tl::unexpected(v.error());
  std::vector<astrometry::CatalogStar> stars;
  for (astrometry::ConeQuery q : cones) {
    q.mag_limit = o.faint_mag;
    auto cone = sky.cone(q);
    if (!cone) return tl::unexpected(cone.error());
    stars.insert(stars.end(), cone->begin(), cone->end());
  }
  std::sort(stars.begin(), stars.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  stars.erase(std::unique(stars.begin(), stars.end(),
                          [](const auto& a, const auto& b) { return a.id == b.id; }),
              stars.end());
  constexpr double kMasToDeg = 1.0 / 3.6e6;
  std::vector<astrometry::CatalogStar> out;
  out.reserve(stars.size());
  for (const auto& s : stars) {
    // One stream per star: the errors of a star do not depend on which cones were asked for.
    Rng rng(s.id ^ (o.seed * 0x9E3779B97F4A7C15ull));
    if (rng.uniform() < o.missing_fraction) continue;
    const double scale = std::pow(10.0, 0.2 * std::min(s.mag - o.faint_mag, 0.0));
    astrometry::CatalogStar e = s;
    const double cos_dec = std::max(std::cos(s.dec_deg * std::numbers::pi / 180.0), 1e-6);
    e.ra_deg += o.position_sigma_mas * scale * rng.normal() * kMasToDeg / cos_dec;
    e.ra_deg = std::fmod(e.ra_deg + 360.0, 360.0);
    e.dec_deg = std::clamp(e.dec_deg + o.position_sigma_mas * scale * rng.normal() * kMasToDeg,
                           -90.0, 90.0);
    e.pmra_mas_yr += o.pm_sigma_mas_yr * scale * rng.normal();
    e.pmdec_mas_yr += o.pm_sigma_mas_yr * scale * rng.normal();
    e.mag += o.band_offset_mag + o.mag_sigma * rng.normal();
    out.push_back(e);
  }
  return out;
}

}  // namespace lvmagp::sim
