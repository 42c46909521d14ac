#include "astrometry/catalog_synthetic.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <erfa.h>
#include <fmt/format.h>

#include <chealpix.h>

#include "core/rng.hpp"

namespace lvmagp::astrometry {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kSkyDeg2 = 4.0 * kPi / (kDegToRad * kDegToRad);  // 41252.96 deg^2

// Mean sky density of stars brighter than m = 0..16, per deg^2: Tycho-2 + UCAC4 counts of
// HNSKY (hnsky.com/star_count.htm, Table 1), all-sky total / 41253 deg^2.
constexpr std::array<double, 17> kMeanDensity = {
    0.000072722, 0.000339369, 0.001333236, 0.004629966, 0.013526289, 0.042275713,
    0.129105762, 0.400043633, 1.177102271, 3.378542167, 9.282355223, 25.40624924,
    71.65420697, 178.0897147, 417.2815553, 954.7861974, 2154.900589};
constexpr double kMaxMag = 18.0;

double log10_mean_density(double mag) {
  const double m = std::clamp(mag, 0.0, kMaxMag);
  const int last = static_cast<int>(kMeanDensity.size()) - 1;
  const int i = std::min(static_cast<int>(std::floor(m)), last - 1);
  const double lo = std::log10(kMeanDensity[i]);
  const double hi = std::log10(kMeanDensity[i + 1]);
  // Beyond 16 the 15-16 slope continues (Note 1 of the header).
  return lo + (hi - lo) * (m - i);
}

// log10 of the Galactic plane/pole density ratio for stars brighter than mag (Note 2).
double log10_plane_to_pole(double mag) {
  return std::max(0.1, 0.6 + (1.7 - 0.6) * (mag - 10.0) / 7.0);
}

// ---- deterministic random numbers, identical on every platform --------------------------------

// The seed of one (seed, nside, cell, magnitude bin) generator: the keys mixed through splitmix64.
std::uint64_t keyed_seed(std::initializer_list<std::uint64_t> keys) {
  std::uint64_t h = 0x6C766D616770ull;  // "lvmagp"
  for (std::uint64_t k : keys) {
    h ^= k;
    h = core::splitmix64(h);
  }
  return h;
}

// Standard normal from two uniforms u1, u2 in [0, 1) (Box-Muller).
double box_muller(double u1, double u2) {
  return std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(2.0 * kPi * u2);
}

// log(k!) without std::lgamma (which writes the global signgam).
double log_factorial(std::int64_t k) {
  if (k < 16) {
    double sum = 0.0;
    for (std::int64_t i = 2; i <= k; ++i) sum += std::log(static_cast<double>(i));
    return sum;
  }
  const double x = static_cast<double>(k) + 1.0;  // Stirling series of lgamma(x)
  const double inv = 1.0 / x;
  const double inv2 = inv * inv;
  return (x - 0.5) * std::log(x) - x + 0.5 * std::log(2.0 * kPi) +
         inv * (1.0 / 12.0 - inv2 * (1.0 / 360.0 - inv2 / 1260.0));
}

// Poisson deviate: multiplication method below 30, else PTRS (Hoermann 1993, "The transformed
// rejection method for generating Poisson random variables").
std::int64_t poisson(core::Rng& rng, double mean) {
  if (mean <= 0.0) return 0;
  if (mean < 30.0) {
    const double limit = std::exp(-mean);
    std::int64_t k = 0;
    double product = rng.uniform();
    while (product > limit) {
      ++k;
      product *= rng.uniform();
    }
    return k;
  }
  const double slam = std::sqrt(mean);
  const double loglam = std::log(mean);
  const double b = 0.931 + 2.53 * slam;
  const double a = -0.059 + 0.02483 * b;
  const double invalpha = 1.1239 + 1.1328 / (b - 3.4);
  const double vr = 0.9277 - 3.6224 / (b - 2.0);
  for (;;) {
    const double u = rng.uniform() - 0.5;
    const double v = rng.uniform();
    const double us = 0.5 - std::fabs(u);
    const auto k = static_cast<std::int64_t>(std::floor((2.0 * a / us + b) * u + mean + 0.43));
    if (us >= 0.07 && v <= vr) return k;
    if (k < 0 || (us < 0.013 && v > us)) continue;
    if (std::log(v) + std::log(invalpha) - std::log(a / (us * us) + b) <=
        -mean + static_cast<double>(k) * loglam - log_factorial(k)) {
      return k;
    }
  }
}

// ---- HEALPix geometry ---------------------------------------------------------------------------

using Vec3 = std::array<double, 3>;

double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// Angle between unit vectors, accurate at all angles.
double angle_between(const Vec3& a, const Vec3& b) {
  const Vec3 c = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  return std::atan2(std::sqrt(dot(c, c)), dot(a, b));
}

// Largest centre-to-corner angle of any pixel at this nside (Healpix_Base::max_pixrad, HEALPix
// C++), with a 1% margin.
double max_pixel_radius(std::int64_t nside) {
  const double n = static_cast<double>(nside);
  const double za = 2.0 / 3.0;
  const double phia = kPi / (4.0 * n);
  double t1 = 1.0 - 1.0 / n;
  t1 *= t1;
  const double zb = 1.0 - t1 / 3.0;
  const double sa = std::sqrt(1.0 - za * za);
  const double sb = std::sqrt(1.0 - zb * zb);
  const Vec3 va = {sa * std::cos(phia), sa * std::sin(phia), za};
  const Vec3 vb = {sb, 0.0, zb};
  return 1.01 * angle_between(va, vb);
}

Vec3 pixel_centre(std::int64_t nside, std::int64_t pixel) {
  Vec3 v{};
  pix2vec_nest64(nside, pixel, v.data());
  return v;
}

// NESTED cells at nside whose bounding cap can meet the cone: descends from the 12 base pixels.
void cells_in_cone(const Vec3& centre, double radius_rad, std::int64_t nside,
                   std::vector<std::int64_t>& cells) {
  std::vector<std::int64_t> level(12);
  for (int i = 0; i < 12; ++i) level[i] = i;
  for (std::int64_t n = 1;; n *= 2) {
    const double reach = radius_rad + max_pixel_radius(n);
    std::vector<std::int64_t> kept;
    for (std::int64_t p : level) {
      if (angle_between(pixel_centre(n, p), centre) <= reach) kept.push_back(p);
    }
    if (n == nside) {
      cells = std::move(kept);
      return;
    }
    level.clear();
    for (std::int64_t p : kept) {
      for (std::int64_t c = 0; c < 4; ++c) level.push_back(4 * p + c);
    }
  }
}

// Tangent basis (e1, e2) of a cell centre c, for sampling around it.
struct CellFrame {
  Vec3 c;
  Vec3 e1;
  Vec3 e2;
};

CellFrame cell_frame(const Vec3& c) {
  const Vec3 helper = std::fabs(c[2]) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
  Vec3 e1 = {helper[1] * c[2] - helper[2] * c[1], helper[2] * c[0] - helper[0] * c[2],
             helper[0] * c[1] - helper[1] * c[0]};
  const double norm = std::sqrt(dot(e1, e1));
  for (double& x : e1) x /= norm;
  const Vec3 e2 = {c[1] * e1[2] - c[2] * e1[1], c[2] * e1[0] - c[0] * e1[2],
                   c[0] * e1[1] - c[1] * e1[0]};
  return {c, e1, e2};
}

// A point uniform inside the cell: drawn uniformly in the cap cos(angle) >= cos_cap around the
// cell centre (z uniform, azimuth from a point uniform in the unit disc, which avoids sin/cos)
// and kept when it falls in the cell.
Vec3 point_in_cell(core::Rng& rng, std::int64_t nside, std::int64_t cell, const CellFrame& f,
                   double cos_cap) {
  for (;;) {
    const double z = 1.0 - rng.uniform() * (1.0 - cos_cap);
    double x = 0.0;
    double y = 0.0;
    double r2 = 0.0;
    do {
      x = 2.0 * rng.uniform() - 1.0;
      y = 2.0 * rng.uniform() - 1.0;
      r2 = x * x + y * y;
    } while (r2 > 1.0 || r2 < 1e-12);
    const double scale = std::sqrt(std::max(0.0, 1.0 - z * z) / r2);
    const double a = x * scale;
    const double b = y * scale;
    const Vec3 p = {a * f.e1[0] + b * f.e2[0] + z * f.c[0], a * f.e1[1] + b * f.e2[1] + z * f.c[1],
                    a * f.e1[2] + b * f.e2[2] + z * f.c[2]};
    std::int64_t got = -1;
    vec2pix_nest64(nside, p.data(), &got);
    if (got == cell) return p;
  }
}

double galactic_latitude_deg(const Vec3& v) {
  double ra = std::atan2(v[1], v[0]);
  if (ra < 0) ra += 2.0 * kPi;
  const double dec = std::atan2(v[2], std::hypot(v[0], v[1]));
  double l = 0.0;
  double b = 0.0;
  eraIcrs2g(ra, dec, &l, &b);
  return b / kDegToRad;
}

}  // namespace

double synthetic_cumulative_density_per_deg2(double b_deg, double mag) {
  const double ln_ratio = log10_plane_to_pole(mag) * std::numbers::ln10;
  const double h = 1.0 / ln_ratio;
  const double x = std::fabs(std::sin(b_deg * kDegToRad));
  // exp(-x/h) normalised so that its mean over the sphere (x uniform in [0, 1]) is 1.
  const double shape = std::exp(-x / h) / (h * (1.0 - std::exp(-1.0 / h)));
  return std::pow(10.0, log10_mean_density(mag)) * shape;
}

core::Status validate(const SyntheticCatalogOptions& o) {
  using core::ErrorCode;
  const bool power_of_two = o.nside > 0 && (o.nside & (o.nside - 1)) == 0;
  if (!power_of_two || o.nside < 16 || o.nside > 8192) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("synthetic nside {} must be a power of two in [16, 8192]", o.nside));
  }
  if (!(o.bright_mag >= 0.0 && o.bright_mag <= kMaxMag)) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("synthetic bright_mag {} must be in [0, {}]", o.bright_mag, kMaxMag));
  }
  if (!(o.faint_mag >= o.bright_mag && o.faint_mag <= kMaxMag)) {
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("synthetic faint_mag {} must be in [bright_mag = {}, {}]",
                                  o.faint_mag, o.bright_mag, kMaxMag));
  }
  if (!(o.pm_sigma_mas_yr >= 0.0 && std::isfinite(o.pm_sigma_mas_yr))) {
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("synthetic pm_sigma_mas_yr {} must be finite and >= 0", o.pm_sigma_mas_yr));
  }
  return core::ok();
}

core::Result<std::shared_ptr<SyntheticCatalog>> SyntheticCatalog::create(
    const SyntheticCatalogOptions& options) {
  if (auto valid = validate(options); !valid) return tl::unexpected(valid.error());
  return std::shared_ptr<SyntheticCatalog>(new SyntheticCatalog(options));
}

double SyntheticCatalog::density_per_deg2(double b_deg, double mag) const {
  const double hi = std::clamp(mag, options_.bright_mag, options_.faint_mag);
  return synthetic_cumulative_density_per_deg2(b_deg, hi) -
         synthetic_cumulative_density_per_deg2(b_deg, options_.bright_mag);
}

core::Result<std::vector<CatalogStar>> SyntheticCatalog::cone(const ConeQuery& query) const {
  if (auto valid = validate(query); !valid) return tl::unexpected(valid.error());

  const std::int64_t nside = options_.nside;
  const double ra = query.ra_deg * kDegToRad;
  const double dec = query.dec_deg * kDegToRad;
  const Vec3 centre = {std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra), std::sin(dec)};
  const double radius = query.radius_deg * kDegToRad;
  const double half_chord = std::sin(0.5 * radius);
  const double chord2 = 4.0 * half_chord * half_chord;
  const double cell_area_deg2 = kSkyDeg2 / static_cast<double>(nside2npix64(nside));
  const double cos_cap = std::cos(max_pixel_radius(nside));

  std::vector<std::int64_t> cells;
  cells_in_cone(centre, radius, nside, cells);

  std::vector<CatalogStar> stars;
  for (std::int64_t cell : cells) {
    const Vec3 cell_centre = pixel_centre(nside, cell);
    const CellFrame frame = cell_frame(cell_centre);
    const double b_deg = galactic_latitude_deg(cell_centre);
    // Magnitude bins [lo, hi) at integer edges, each with its own generator, so a bright query
    // does not generate the faint stars.
    for (double lo = options_.bright_mag; lo < options_.faint_mag && lo <= query.mag_limit;) {
      const double hi = std::min(std::floor(lo) + 1.0, options_.faint_mag);
      const auto bin = static_cast<std::uint64_t>(std::floor(lo));
      const double n_lo = synthetic_cumulative_density_per_deg2(b_deg, lo);
      const double n_hi = synthetic_cumulative_density_per_deg2(b_deg, hi);
      core::Rng rng(keyed_seed({options_.seed, static_cast<std::uint64_t>(nside),
                                static_cast<std::uint64_t>(cell), bin}));
      const std::int64_t count = poisson(rng, std::max(0.0, n_hi - n_lo) * cell_area_deg2);
      // Within the bin N(<m) grows as 10^(slope m): inverse-CDF sampling of that.
      const double width = hi - lo;
      const double slope = std::log10(std::max(n_hi, 1e-300) / std::max(n_lo, 1e-300)) / width;
      const double growth = std::pow(10.0, slope * width) - 1.0;
      for (std::int64_t k = 0; k < count; ++k) {
        // Every star consumes the same draws whether or not it is kept, so the stream (and the
        // sky) does not depend on the query; the costly transforms run only for kept stars.
        const Vec3 p = point_in_cell(rng, nside, cell, frame, cos_cap);
        const double u_mag = rng.uniform();
        const std::array<double, 4> u_pm = {rng.uniform(), rng.uniform(), rng.uniform(),
                                            rng.uniform()};
        const Vec3 d = {p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]};
        if (dot(d, d) > chord2) continue;
        const double mag = slope * width > 1e-9 ? lo + std::log10(1.0 + u_mag * growth) / slope
                                                : lo + u_mag * width;
        if (mag > query.mag_limit) continue;
        double star_ra = std::atan2(p[1], p[0]) / kDegToRad;
        if (star_ra < 0.0) star_ra += 360.0;
        if (star_ra >= 360.0) star_ra -= 360.0;
        CatalogStar star;
        // cell < 12 * 8192^2 < 2^30; bin < 32; k < 2^19 (the densest cell at nside 16 holds
        // ~1.6e5 stars per bin).
        star.id = make_star_id(CatalogSource::kSynthetic, (static_cast<std::uint64_t>(cell) << 24) |
                                                              (bin << 19) |
                                                              static_cast<std::uint64_t>(k));
        star.ra_deg = star_ra;
        star.dec_deg = std::atan2(p[2], std::hypot(p[0], p[1])) / kDegToRad;
        star.pmra_mas_yr = options_.pm_sigma_mas_yr * box_muller(u_pm[0], u_pm[1]);
        star.pmdec_mas_yr = options_.pm_sigma_mas_yr * box_muller(u_pm[2], u_pm[3]);
        star.mag = mag;
        stars.push_back(star);
      }
      lo = hi;
    }
  }
  std::sort(stars.begin(), stars.end(),
            [](const CatalogStar& a, const CatalogStar& b) { return a.id < b.id; });
  return stars;
}

}  // namespace lvmagp::astrometry
