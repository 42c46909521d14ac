#include "sim/nebula.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <erfa.h>
#include <fmt/format.h>

#include <chealpix.h>

#include "astrometry/healpix_cells.hpp"
#include "sim/rng.hpp"

namespace lvmagp::sim {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr long kNside = 64;
// Every point of a nside-64 cell lies within this of its centre (the largest cell radius is
// ~0.6 deg); points are drawn in this cap and kept in their cell.
constexpr double kCellCapDeg = 1.0;

using Vec3 = std::array<double, 3>;

Vec3 unit(double ra_deg, double dec_deg) {
  const double ra = ra_deg * kDeg, dec = dec_deg * kDeg;
  return {std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra), std::sin(dec)};
}

std::int64_t cell_of(const Vec3& v) {
  std::int64_t cell = -1;
  vec2pix_nest64(kNside, v.data(), &cell);
  return cell;
}

// A point uniform in the cap of kCellCapDeg about the cell's centre that lies in the cell.
Vec3 point_in_cell(Rng& rng, std::int64_t cell, const Vec3& c) {
  // An orthonormal frame (e1, e2, c) about the cell centre.
  const Vec3 ref = std::fabs(c[2]) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
  Vec3 e1 = {ref[1] * c[2] - ref[2] * c[1], ref[2] * c[0] - ref[0] * c[2],
             ref[0] * c[1] - ref[1] * c[0]};
  const double n1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  for (double& e : e1) e /= n1;
  const Vec3 e2 = {c[1] * e1[2] - c[2] * e1[1], c[2] * e1[0] - c[0] * e1[2],
                   c[0] * e1[1] - c[1] * e1[0]};
  const double cos_cap = std::cos(kCellCapDeg * kDeg);
  for (int attempt = 0; attempt < 10000; ++attempt) {
    const double z = cos_cap + (1.0 - cos_cap) * rng.uniform();
    const double phi = 2.0 * std::numbers::pi * rng.uniform();
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Vec3 p = {s * std::cos(phi) * e1[0] + s * std::sin(phi) * e2[0] + z * c[0],
                    s * std::cos(phi) * e1[1] + s * std::sin(phi) * e2[1] + z * c[1],
                    s * std::cos(phi) * e1[2] + s * std::sin(phi) * e2[2] + z * c[2]};
    if (cell_of(p) == cell) return p;
  }
  return c;
}

double galactic_latitude_deg(const Vec3& v) {
  double ra = std::atan2(v[1], v[0]);
  if (ra < 0) ra += 2.0 * std::numbers::pi;
  const double dec = std::atan2(v[2], std::hypot(v[0], v[1]));
  double l = 0.0, b = 0.0;
  eraIcrs2g(ra, dec, &l, &b);
  return b / kDeg;
}

core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("nebula {} = {} is invalid: {}", field, value, rule));
}

}  // namespace

core::Status NebulaOptions::validate() const {
  if (!(clouds_per_deg2 >= 0.0 && clouds_per_deg2 <= 1000.0))
    return invalid("clouds_per_deg2", clouds_per_deg2, "must be in [0, 1000]");
  if (!(scale_height_deg > 0.0 && scale_height_deg <= 90.0))
    return invalid("scale_height_deg", scale_height_deg, "must be in (0, 90]");
  if (!(sigma_min_arcsec >= 1.0 && sigma_min_arcsec <= 3600.0))
    return invalid("sigma_min_arcsec", sigma_min_arcsec, "must be in [1, 3600]");
  if (!(sigma_max_arcsec >= sigma_min_arcsec && sigma_max_arcsec <= 3600.0))
    return invalid("sigma_max_arcsec", sigma_max_arcsec, "must be in [sigma_min_arcsec, 3600]");
  if (!(std::isfinite(brightest_mag_per_arcsec2) && brightest_mag_per_arcsec2 > 10.0))
    return invalid("brightest_mag_per_arcsec2", brightest_mag_per_arcsec2, "must be > 10");
  if (!(brightness_range_mag >= 0.0 && brightness_range_mag <= 10.0))
    return invalid("brightness_range_mag", brightness_range_mag, "must be in [0, 10]");
  return core::ok();
}

std::vector<NebulaCloud> nebula_near(const core::SkyPosition& centre, double radius_deg,
                                     const NebulaOptions& options, std::uint64_t seed) {
  std::vector<NebulaCloud> out;
  if (options.clouds_per_deg2 <= 0.0) return out;
  const double cell_area_deg2 = 41252.96124941928 / static_cast<double>(nside2npix64(kNside));
  const Vec3 c0 = unit(centre.ra.deg(), centre.dec.deg());
  // Every cell that can hold a cloud reaching the cone (its centre within 4 sigma), ascending.
  const astrometry::ConeQuery reach{
      centre.ra.deg(), centre.dec.deg(),
      std::min(180.0, radius_deg + 4.0 * options.sigma_max_arcsec / 3600.0), 0.0};
  for (long cell : astrometry::healpix_cells_in_cone(kNside, reach)) {
    Vec3 cc{};
    pix2vec_nest64(kNside, cell, cc.data());
    const double plane = std::exp(-std::fabs(galactic_latitude_deg(cc)) / options.scale_height_deg);
    Rng rng(seed_from_name("nebula",
                           seed ^ (static_cast<std::uint64_t>(cell) * 0x9e3779b97f4a7c15ull)));
    const std::int64_t count = rng.poisson(options.clouds_per_deg2 * plane * cell_area_deg2);
    for (std::int64_t k = 0; k < count; ++k) {
      // The same draws per cloud whether it is kept or not: the sky does not depend on the query.
      const Vec3 p = point_in_cell(rng, cell, cc);
      const double log_lo = std::log(options.sigma_min_arcsec);
      const double sigma =
          std::exp(log_lo + (std::log(options.sigma_max_arcsec) - log_lo) * rng.uniform());
      const double fainter = options.brightness_range_mag * rng.uniform();
      const double cos_sep = p[0] * c0[0] + p[1] * c0[1] + p[2] * c0[2];
      const double sep_deg = std::acos(std::clamp(cos_sep, -1.0, 1.0)) / kDeg;
      if (sep_deg > radius_deg + 4.0 * sigma / 3600.0) continue;
      double ra = std::atan2(p[1], p[0]) / kDeg;
      if (ra < 0.0) ra += 360.0;
      const double dec = std::atan2(p[2], std::hypot(p[0], p[1])) / kDeg;
      // Off the plane the clouds are fewer and fainter: the same factor in flux.
      const double mag = options.brightest_mag_per_arcsec2 + fainter - 2.5 * std::log10(plane);
      out.push_back({ra, dec, sigma, mag});
    }
  }
  return out;
}

}  // namespace lvmagp::sim
