#include "astrometry/catalog.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/catalog_tycho2.hpp"

namespace lvmagp::astrometry {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kMasToRad = kDegToRad / 3.6e6;

struct Moved {
  double ra_rad, dec_rad;
  double pmra_mas_yr, pmdec_mas_yr;  // on the new position's east/north axes
};

// The straight line in space p + t v (|p| = 1, v tangent at p) at t = years.
Moved move_along_line(const CatalogStar& star, double years) {
  const double ra = star.ra_deg * kDegToRad, dec = star.dec_deg * kDegToRad;
  const double ca = std::cos(ra), sa = std::sin(ra), cd = std::cos(dec), sd = std::sin(dec);
  // Unit vector, and the local east and north unit vectors of the tangent plane.
  const double p[3] = {cd * ca, cd * sa, sd};
  const double east[3] = {-sa, ca, 0.0};
  const double north[3] = {-sd * ca, -sd * sa, cd};
  const double de = star.pmra_mas_yr * kMasToRad * years;
  const double dn = star.pmdec_mas_yr * kMasToRad * years;
  double q[3], v[3];
  for (int i = 0; i < 3; ++i) {
    q[i] = p[i] + de * east[i] + dn * north[i];
    v[i] = star.pmra_mas_yr * east[i] + star.pmdec_mas_yr * north[i];  // mas/yr
  }
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  Moved m;
  m.ra_rad = std::atan2(q[1], q[0]);
  m.dec_rad = std::asin(std::clamp(q[2] / norm, -1.0, 1.0));
  // The angular velocity at the new place is the velocity over the new distance |q|; its
  // radial part is dropped (a catalog lists no radial velocity).
  const double ca2 = std::cos(m.ra_rad), sa2 = std::sin(m.ra_rad);
  const double cd2 = std::cos(m.dec_rad), sd2 = std::sin(m.dec_rad);
  const double east2[3] = {-sa2, ca2, 0.0};
  const double north2[3] = {-sd2 * ca2, -sd2 * sa2, cd2};
  double ve2 = 0.0, vn2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    ve2 += v[i] * east2[i];
    vn2 += v[i] * north2[i];
  }
  m.pmra_mas_yr = ve2 / norm;
  m.pmdec_mas_yr = vn2 / norm;
  return m;
}

bool at_rest(const CatalogStar& star, double years) {
  return years == 0.0 || (star.pmra_mas_yr == 0.0 && star.pmdec_mas_yr == 0.0);
}

}  // namespace

core::SkyPosition apply_proper_motion(const CatalogStar& star, double years) {
  if (at_rest(star, years))
    return {core::Angle::from_deg(star.ra_deg), core::Angle::from_deg(star.dec_deg)};
  const Moved m = move_along_line(star, years);
  return {core::Angle::from_rad(m.ra_rad).wrap_0_360(), core::Angle::from_rad(m.dec_rad)};
}

CatalogStar propagate_star(const CatalogStar& star, double years) {
  if (at_rest(star, years)) return star;
  const Moved m = move_along_line(star, years);
  CatalogStar out = star;
  out.ra_deg = core::Angle::from_rad(m.ra_rad).wrap_0_360().deg();
  // 360 - 1 ulp in radians can come back as 360.0 in degrees.
  if (out.ra_deg >= 360.0) out.ra_deg -= 360.0;
  out.dec_deg = m.dec_rad / kDegToRad;
  out.pmra_mas_yr = m.pmra_mas_yr;
  out.pmdec_mas_yr = m.pmdec_mas_yr;
  return out;
}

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

core::Result<SimulatedSky> simulated_sky(const CatalogOptions& options) {
  if (auto valid = validate(options); !valid) return tl::unexpected(valid.error());
  SyntheticCatalogOptions synthetic_options;
  synthetic_options.seed = options.synthetic_seed;
  synthetic_options.nside = options.synthetic_nside;
  synthetic_options.bright_mag = options.handover_mag;
  synthetic_options.faint_mag = options.faint_mag;
  auto synthetic = SyntheticCatalog::create(synthetic_options);
  if (!synthetic) return tl::unexpected(synthetic.error());

  SimulatedSky result;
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
