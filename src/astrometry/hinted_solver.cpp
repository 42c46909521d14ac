#include "astrometry/hinted_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <numeric>

#include <fmt/format.h>

#include "astrometry/fit_tan.hpp"
#include "astrometry/quad_hash.hpp"

namespace lvmagp::astrometry {
namespace {

using core::ErrorCode;
constexpr double kDeg = std::numbers::pi / 180.0;
// Test stars a verification tests at least (verify_lists), but for a triangle's
// (HintedSolverOptions::triangle_verify_stars).
constexpr int kMinTestStars = 10;

double separation_deg(double ra1, double dec1, double ra2, double dec2) {
  using core::Angle;
  return core::separation(Angle::from_deg(ra1), Angle::from_deg(dec1), Angle::from_deg(ra2),
                          Angle::from_deg(dec2))
      .deg();
}

struct Point {
  double x, y;
};

struct RefPoint {
  double x, y;
  std::uint32_t star;  // index into SkyIndex::stars() (or into Frame::stars)
  int rank;            // brightness order, 0 = brightest
};

// Per-frame set-up, done once: stars by decreasing flux, the frame geometry and the scale range.
struct Frame {
  std::vector<ImageStar> stars;      // brightest first, at most max_verify_stars
  std::vector<int> original;         // index into the caller's list
  std::vector<Point> points;         // the stars' positions, brightest first
  std::vector<RefPoint> image_refs;  // the stars as references, sorted by x
  double crpix_x = 0.0, crpix_y = 0.0;
  double width = 0.0, height = 0.0, area = 0.0;
  double half_diagonal_px = 0.0;
  double min_scale_deg = 0.0, max_scale_deg = 0.0;  // deg/px
  double min_ab_px = 0.0, max_ab_px = 0.0, max_wide_ab_px = 0.0;
  double max_triangle_px = 0.0, min_triangle_side_px = 0.0;
};

Frame make_frame(std::span<const ImageStar> stars, const SolveOptions& o,
                 const HintedSolverOptions& so) {
  Frame f;
  std::vector<int> idx(stars.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(),
                   [&](int a, int b) { return stars[a].flux > stars[b].flux; });
  idx.resize(std::min<std::size_t>(idx.size(), static_cast<std::size_t>(o.max_verify_stars)));
  for (int i : idx) {
    f.image_refs.push_back({stars[i].x_px, stars[i].y_px,
                            static_cast<std::uint32_t>(f.stars.size()),
                            static_cast<int>(f.stars.size())});
    f.points.push_back({stars[i].x_px, stars[i].y_px});
    f.stars.push_back(stars[i]);
    f.original.push_back(i);
  }
  std::sort(f.image_refs.begin(), f.image_refs.end(),
            [](const RefPoint& a, const RefPoint& b) { return a.x < b.x; });
  f.width = o.width_px;
  f.height = o.height_px;
  f.area = f.width * f.height;
  f.crpix_x = (o.width_px + 1) / 2.0;
  f.crpix_y = (o.height_px + 1) / 2.0;
  f.half_diagonal_px = 0.5 * std::hypot(f.width, f.height);
  f.min_scale_deg = o.scale_arcsec_per_px * (1.0 - o.scale_tolerance) / 3600.0;
  f.max_scale_deg = o.scale_arcsec_per_px * (1.0 + o.scale_tolerance) / 3600.0;
  f.min_ab_px = so.min_quad_fraction * f.height;
  f.max_ab_px = so.max_quad_fraction * f.height;
  f.max_wide_ab_px = so.wide_quad_fraction * f.height;
  f.max_triangle_px = so.triangle_fraction * f.height;
  f.min_triangle_side_px = so.triangle_min_side_fraction * f.height;
  return f;
}

SkyIndexOptions index_options(const SolveOptions& o, const HintedSolverOptions& so) {
  SkyIndexOptions io;
  const double h_deg = o.height_px * o.scale_arcsec_per_px / 3600.0;
  io.min_quad_deg = so.min_quad_fraction * h_deg * (1.0 - o.scale_tolerance);
  io.max_quad_deg = so.max_quad_fraction * h_deg * (1.0 + o.scale_tolerance);
  io.cell_deg = so.cell_fraction_of_height * h_deg;
  io.wide_max_quad_deg = so.wide_quad_fraction * h_deg * (1.0 + o.scale_tolerance);
  io.wide_cell_deg = 2.0 * io.cell_deg;
  io.triangle_max_deg = so.triangle_fraction * h_deg * (1.0 + o.scale_tolerance);
  io.triangle_min_side_deg = so.triangle_min_side_fraction * h_deg * (1.0 - o.scale_tolerance);
  if (o.epoch_jyear) io.epoch_jyear = *o.epoch_jyear;
  return io;
}

bool same_layout(const SkyIndexOptions& a, const SkyIndexOptions& b) {
  auto close = [](double x, double y) { return std::abs(x - y) <= 0.01 * std::abs(y); };
  return close(a.min_quad_deg, b.min_quad_deg) && close(a.max_quad_deg, b.max_quad_deg) &&
         close(a.cell_deg, b.cell_deg) && close(a.wide_max_quad_deg, b.wide_max_quad_deg) &&
         close(a.wide_cell_deg, b.wide_cell_deg) && close(a.triangle_max_deg, b.triangle_max_deg) &&
         close(a.triangle_min_side_deg, b.triangle_min_side_deg) &&
         // A tenth of a year moves a 1"/yr star by 0.1": a region is reused within it.
         (std::isnan(a.epoch_jyear) ? std::isnan(b.epoch_jyear)
                                    : std::abs(a.epoch_jyear - b.epoch_jyear) <= 0.1);
}

struct Verification {
  double log_odds = -1e300;
  std::vector<std::pair<int, std::uint32_t>> matches;  // (frame star, index star)
  // Both ways (verify()): the fewer of the matches found each way.
  int matched_both_ways = 0;
};

// Catalog stars of the index that fall on the frame under `model`, sorted by x, ranked by
// brightness (SkyIndex::stars() is sorted by magnitude).
std::vector<RefPoint> project_refs(const SkyIndex& index, const TanModel& model, const Frame& f) {
  double ra = 0.0, dec = 0.0;
  model.pixel_to_sky(f.crpix_x, f.crpix_y, ra, dec);
  const double scale = std::sqrt(std::abs(model.cd[0] * model.cd[3] - model.cd[1] * model.cd[2]));
  std::vector<RefPoint> refs;
  for (std::uint32_t i : index.stars_near(ra, dec, f.half_diagonal_px * scale * 1.02)) {
    const auto& s = index.stars()[i].star;
    double x = 0.0, y = 0.0;
    if (!model.sky_to_pixel(s.ra_deg, s.dec_deg, x, y)) continue;
    if (!(x >= 0.5 && y >= 0.5 && x <= f.width + 0.5 && y <= f.height + 0.5)) continue;
    refs.push_back({x, y, i, static_cast<int>(refs.size())});
  }
  std::sort(refs.begin(), refs.end(),
            [](const RefPoint& a, const RefPoint& b) { return a.x < b.x; });
  return refs;
}

// Stars that verification does not count: a hypothesis' own quad or triangle (a triangle repeats
// its last star), which matches by construction.
struct Excluded {
  std::array<int, 4> image{-1, -1, -1, -1};
  std::array<std::uint32_t, 4> catalog{};
  bool any = false;
  bool has_image(int i) const {
    return any && std::find(image.begin(), image.end(), i) != image.end();
  }
  bool has_catalog(std::uint32_t k) const {
    return any && std::find(catalog.begin(), catalog.end(), k) != catalog.end();
  }
};

// The nearest reference within rmax of (x, y) that `usable` accepts (refs sorted by x), its
// squared distance in r2; -1 when none.
template <class Usable>
int nearest_ref(const std::vector<RefPoint>& refs, double x, double y, double rmax, double& r2,
                Usable usable) {
  auto it = std::lower_bound(refs.begin(), refs.end(), x - rmax,
                             [](const RefPoint& r, double v) { return r.x < v; });
  int found = -1;
  r2 = rmax * rmax;
  for (; it != refs.end() && it->x <= x + rmax; ++it) {
    const double d2 = (it->x - x) * (it->x - x) + (it->y - y) * (it->y - y);
    if (d2 < r2 && usable(*it)) {
      r2 = d2;
      found = static_cast<int>(it - refs.begin());
    }
  }
  return found;
}

// Lang et al. (2010) Sec. 2.3: each test star (brightest first) is either one of the R reference
// stars seen with Gaussian position error (weight (1 - d) / R) or a distractor uniform over the
// frame (weight d); the null hypothesis puts every test star uniform over the frame. Nearest
// unused reference only. The two lists need not reach the same depth, so, as astrometry.net does,
// the odds are those of the best prefix of the test stars, against the brightest R references
// for R doubling from 8 to all of them, testing the brightest max(min_tests, 3 R) test stars.
// skip_test(i) and skip_ref(id) drop stars from the count.
template <class SigmaFn, class SkipTest, class SkipRef>
Verification verify_lists(const std::vector<Point>& tests, const std::vector<RefPoint>& refs,
                          double area, double distractor, int min_tests, SigmaFn sigma_px,
                          SkipTest skip_test, SkipRef skip_ref) {
  Verification best;
  std::vector<char> usable_rank(refs.size(), 0);
  int n_refs = 0;
  for (const auto& r : refs) {
    usable_rank[static_cast<std::size_t>(r.rank)] = !skip_ref(r.star);
    n_refs += !skip_ref(r.star);
  }
  if (n_refs == 0) return best;
  std::vector<char> used(refs.size(), 0);
  std::vector<std::pair<int, std::uint32_t>> matches;
  for (int cut = std::min(8, n_refs);; cut = std::min(2 * cut, n_refs)) {
    // The brightest `cut` usable references end before this rank.
    int rank_limit = 0;
    for (int usable = 0; usable < cut; ++rank_limit)
      usable += usable_rank[static_cast<std::size_t>(rank_limit)];
    const int n = static_cast<int>(std::min<std::size_t>(
        tests.size(), static_cast<std::size_t>(std::max(min_tests, 3 * cut))));
    std::fill(used.begin(), used.end(), 0);
    matches.clear();
    // At most `cut` of the n test stars can be references: the rest are distractors.
    const double d =
        std::clamp(1.0 - static_cast<double>(cut) / n, distractor, std::max(distractor, 0.98));
    const double log_distractor = std::log(d);
    const double gain = (1.0 - d) * area / cut;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
      if (skip_test(i)) continue;
      const double sx = tests[i].x, sy = tests[i].y;
      const double s = sigma_px(sx, sy);
      double best_r2 = 0.0;
      const int found = nearest_ref(refs, sx, sy, 3.0 * s, best_r2, [&](const RefPoint& r) {
        return !used[static_cast<std::size_t>(&r - refs.data())] && r.rank < rank_limit &&
               !skip_ref(r.star);
      });
      if (found >= 0) {
        used[static_cast<std::size_t>(found)] = 1;
        const double g = std::exp(-best_r2 / (2 * s * s)) / (2 * std::numbers::pi * s * s);
        sum += std::log(gain * g + d);
        matches.emplace_back(i, refs[static_cast<std::size_t>(found)].star);
      } else {
        sum += log_distractor;
      }
      if (sum > best.log_odds) {
        best.log_odds = sum;
        best.matches = matches;
      }
    }
    if (cut == n_refs) break;
  }
  return best;
}

// The image stars against the catalog's (matches: frame star, index star). With `both_ways` the
// odds are the lower of that and the catalog's brightest stars tested against the image's: a
// chance alignment of a deep catalog matches a few faint image stars but misses its own bright
// stars, which a true alignment finds in the frame.
// min_tests: image stars tested at least (verify_lists).
template <class SigmaFn>
Verification verify(const std::vector<RefPoint>& refs, const Frame& f, double distractor,
                    SigmaFn sigma_px, const Excluded& excluded = {}, bool both_ways = false,
                    int min_tests = kMinTestStars) {
  auto skip_image = [&](auto i) { return excluded.has_image(static_cast<int>(i)); };
  auto skip_catalog = [&](std::uint32_t k) { return excluded.has_catalog(k); };
  Verification v = verify_lists(f.points, refs, f.area, distractor, min_tests, sigma_px, skip_image,
                                skip_catalog);
  if (!both_ways || v.log_odds < -1e299) return v;
  std::vector<Point> tests(refs.size());
  std::vector<std::uint32_t> star_of_rank(refs.size());
  for (const auto& r : refs) {
    tests[static_cast<std::size_t>(r.rank)] = {r.x, r.y};
    star_of_rank[static_cast<std::size_t>(r.rank)] = r.star;
  }
  const Verification back = verify_lists(
      tests, f.image_refs, f.area, distractor, kMinTestStars, sigma_px,
      [&](int i) { return excluded.has_catalog(star_of_rank[static_cast<std::size_t>(i)]); },
      skip_image);
  v.log_odds = std::min(v.log_odds, back.log_odds);
  v.matched_both_ways = static_cast<int>(std::min(v.matches.size(), back.matches.size()));
  return v;
}

// Every image star's nearest unused reference within 3 sigma (a fitted model's matches, for the
// final fit: all the stars that agree, not only the best prefix's).
std::vector<std::pair<int, std::uint32_t>> match_all(const std::vector<RefPoint>& refs,
                                                     const Frame& f, double sigma_px) {
  std::vector<std::pair<int, std::uint32_t>> out;
  std::vector<char> used(refs.size(), 0);
  for (int i = 0; i < static_cast<int>(f.stars.size()); ++i) {
    double r2 = 0.0;
    const int found = nearest_ref(
        refs, f.stars[i].x_px, f.stars[i].y_px, 3.0 * sigma_px, r2,
        [&](const RefPoint& r) { return !used[static_cast<std::size_t>(&r - refs.data())]; });
    if (found < 0) continue;
    used[static_cast<std::size_t>(found)] = 1;
    out.emplace_back(i, refs[static_cast<std::size_t>(found)].star);
  }
  return out;
}

// The similarity (either parity) that maps n = 3 or 4 frame stars onto as many catalog stars, on
// the tangent plane at the first catalog star. s = +1 fits (u, v) directly, s = -1 fits (-u, v).
TanModel similarity(const Frame& f, std::span<const int> img,
                    std::span<const SkyIndex::Star* const> cat, int s) {
  TanModel m;
  m.plane = TangentPlane(cat[0]->star.ra_deg, cat[0]->star.dec_deg);
  m.crpix_x = f.crpix_x;
  m.crpix_y = f.crpix_y;
  const auto n = static_cast<int>(img.size());
  std::array<double, 4> zr{}, zi{}, wr{}, wi{};
  double mzr = 0, mzi = 0, mwr = 0, mwi = 0;
  for (int k = 0; k < n; ++k) {
    zr[k] = s * (f.stars[img[k]].x_px - f.crpix_x);
    zi[k] = f.stars[img[k]].y_px - f.crpix_y;
    m.plane.sky_to_plane(cat[k]->star.ra_deg, cat[k]->star.dec_deg, wr[k], wi[k]);
    mzr += zr[k] / n;
    mzi += zi[k] / n;
    mwr += wr[k] / n;
    mwi += wi[k] / n;
  }
  // a = sum (w - w0) conj(z - z0) / sum |z - z0|^2; b = w0 - a z0.
  double nr = 0, ni = 0, den = 0;
  for (int k = 0; k < n; ++k) {
    const double dzr = zr[k] - mzr, dzi = zi[k] - mzi, dwr = wr[k] - mwr, dwi = wi[k] - mwi;
    nr += dwr * dzr + dwi * dzi;
    ni += dwi * dzr - dwr * dzi;
    den += dzr * dzr + dzi * dzi;
  }
  const double ar = nr / den, ai = ni / den;
  m.cd = {s * ar, -ai, s * ai, ar};
  m.offset_xi_deg = mwr - (ar * mzr - ai * mzi);
  m.offset_eta_deg = mwi - (ai * mzr + ar * mzi);
  return m;
}

struct Candidate {
  TanFit fit;
  Verification verification;
  double scale_deg = 0.0;
};

std::vector<FitPoint> fit_points(const Frame& f, const SkyIndex& index, const Verification& v) {
  std::vector<FitPoint> pts;
  pts.reserve(v.matches.size());
  for (const auto& [i, k] : v.matches) {
    const auto& s = index.stars()[k].star;
    pts.push_back({f.stars[i].x_px, f.stars[i].y_px, s.ra_deg, s.dec_deg});
  }
  return pts;
}

// Chooses the SIP order by the Bayesian information criterion on the TAN fit's inliers, allowing
// an order only with 10 points per coefficient and axis.
TanFit choose_sip(const TanFit& tan, std::span<const FitPoint> pts, const SolveOptions& o,
                  const Frame& f) {
  std::vector<FitPoint> in;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (tan.inlier[i]) in.push_back(pts[i]);
  const double m = 2.0 * static_cast<double>(in.size());
  auto bic = [&](const TanFit& fit, int k) {
    double rss = 0.0;
    for (std::size_t i = 0; i < fit.residual_arcsec.size(); ++i)
      rss += fit.residual_arcsec[i] * fit.residual_arcsec[i];
    return m * std::log(std::max(rss, 1e-30) / m) + k * std::log(m);
  };
  TanFit best = tan;
  double best_bic = bic(tan, 6);
  for (int order : {2, 3}) {
    if (order > o.max_sip_order) break;
    const int per_axis = min_points_for_sip_order(order);
    if (static_cast<int>(in.size()) < 10 * per_axis) break;
    TanFitOptions fo;
    fo.crpix_x = f.crpix_x;
    fo.crpix_y = f.crpix_y;
    fo.width_px = static_cast<int>(f.width);
    fo.height_px = static_cast<int>(f.height);
    fo.sip_order = order;
    fo.clip_sigma = 0.0;
    fo.crval_guess = core::SkyPosition{core::Angle::from_deg(tan.model.plane.ra0_deg()),
                                       core::Angle::from_deg(tan.model.plane.dec0_deg())};
    auto fit = fit_tan(in, fo);
    if (!fit) continue;
    const double b = bic(*fit, 2 * per_axis + 2);
    if (b < best_bic) {
      best_bic = b;
      fit->inlier.assign(in.size(), true);
      best = std::move(*fit);
    }
  }
  if (best.sip) {
    // Report per input point: recompute the inlier mapping onto pts.
    TanFit mapped = best;
    mapped.residual_arcsec.assign(pts.size(), 0.0);
    mapped.inlier.assign(pts.size(), false);
    std::size_t j = 0;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (tan.inlier[i]) {
        mapped.residual_arcsec[i] = best.residual_arcsec[j++];
        mapped.inlier[i] = true;
      } else {
        mapped.residual_arcsec[i] = tan.residual_arcsec[i];
      }
    return mapped;
  }
  return best;
}

}  // namespace

core::Status HintedSolverOptions::validate() const {
  auto bad = [](std::string m) { return core::fail(ErrorCode::kInvalidArgument, std::move(m)); };
  if (cache_regions < 1) return bad(fmt::format("cache_regions {} must be >= 1", cache_regions));
  if (!(region_margin_deg >= 0.0))
    return bad(fmt::format("region_margin_deg {} must be >= 0", region_margin_deg));
  if (!(cell_fraction_of_height > 0.0 && cell_fraction_of_height <= 1.0))
    return bad(
        fmt::format("cell_fraction_of_height {} must be in (0, 1]", cell_fraction_of_height));
  if (!(min_quad_fraction > 0.0 && min_quad_fraction < max_quad_fraction &&
        max_quad_fraction <= 2.0))
    return bad(fmt::format("min/max_quad_fraction {}/{} must satisfy 0 < min < max <= 2",
                           min_quad_fraction, max_quad_fraction));
  if (!(wide_quad_fraction > 0.0 && wide_quad_fraction <= 3.0) || wide_pattern_stars < 4)
    return bad(fmt::format("wide_quad_fraction {} must be in (0, 3] and wide_pattern_stars {} >= 4",
                           wide_quad_fraction, wide_pattern_stars));
  if (!(triangle_fraction > 0.0 && triangle_fraction <= 2.0) ||
      !(triangle_min_side_fraction >= 0.0 && triangle_min_side_fraction < 1.0))
    return bad(fmt::format(
        "triangle_fraction {} must be in (0, 2] and triangle_min_side_fraction {} in [0, 1)",
        triangle_fraction, triangle_min_side_fraction));
  if (triangle_stars < 3 || triangle_verify_stars < 1 || triangle_min_extra_matches < 2 ||
      !(triangle_max_catalog_stars >= 0.0) || !(triangle_tolerance_px > 0.0))
    return bad(
        fmt::format("triangle_stars {} must be >= 3, triangle_verify_stars {} >= 1, "
                    "triangle_min_extra_matches {} >= 2, triangle_max_catalog_stars {} >= 0 and "
                    "triangle_tolerance_px {} > 0",
                    triangle_stars, triangle_verify_stars, triangle_min_extra_matches,
                    triangle_max_catalog_stars, triangle_tolerance_px));
  if (!(code_tolerance > 0.0 && code_tolerance < 0.2))
    return bad(fmt::format("code_tolerance {} must be in (0, 0.2)", code_tolerance));
  if (!(distractor_fraction > 0.0 && distractor_fraction < 1.0))
    return bad(fmt::format("distractor_fraction {} must be in (0, 1)", distractor_fraction));
  if (!(hypothesis_sigma_px > 0.0) || !(sigma_growth_px >= 0.0))
    return bad(fmt::format("hypothesis_sigma_px {} must be > 0 and sigma_growth_px {} >= 0",
                           hypothesis_sigma_px, sigma_growth_px));
  return core::ok();
}

core::Result<std::shared_ptr<HintedSolver>> HintedSolver::create(
    std::shared_ptr<const Catalog> catalog, const HintedSolverOptions& options) {
  if (!catalog) return core::fail(ErrorCode::kInvalidArgument, "HintedSolver: no catalog given");
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  return std::shared_ptr<HintedSolver>(new HintedSolver(std::move(catalog), options));
}

core::Result<std::shared_ptr<const SkyIndex>> HintedSolver::index_for(const SolveOptions& o) const {
  if (auto v = o.validate(); !v) return tl::unexpected(v.error());
  if (!o.hint)
    return core::fail(ErrorCode::kInvalidArgument,
                      "the built-in solver needs a position hint (SolveOptions::hint)");
  const SkyIndexOptions io = index_options(o, options_);
  const double half_diag_deg = 0.5 * std::hypot(o.width_px, o.height_px) * o.scale_arcsec_per_px *
                               (1.0 + o.scale_tolerance) / 3600.0;
  const double needed = o.search_radius_deg + half_diag_deg;
  const double ra = o.hint->ra.deg(), dec = o.hint->dec.deg();
  std::lock_guard lock(cache_mutex_);
  for (std::size_t i = 0; i < cache_.size(); ++i) {
    const auto& r = cache_[i];
    if (!same_layout(r->options(), io)) continue;
    if (separation_deg(ra, dec, r->centre().ra.deg(), r->centre().dec.deg()) + needed >
        r->radius_deg())
      continue;
    auto hit = r;
    cache_.erase(cache_.begin() + static_cast<long>(i));
    cache_.insert(cache_.begin(), hit);
    return hit;
  }
  // Built under the lock: two threads asking for one region build it once.
  auto built = SkyIndex::build(*catalog_, *o.hint, needed + options_.region_margin_deg, io);
  if (!built) return tl::unexpected(built.error());
  std::shared_ptr<const SkyIndex> index = std::move(*built);
  cache_.insert(cache_.begin(), index);
  if (static_cast<int>(cache_.size()) > options_.cache_regions) cache_.pop_back();
  return index;
}

core::Result<SolveResult> HintedSolver::solve(std::span<const ImageStar> stars,
                                              const SolveOptions& o,
                                              const ElapsedSeconds& elapsed) const {
  if (auto v = o.validate(); !v) return tl::unexpected(v.error());
  if (auto v = validate_stars(stars, o); !v) return tl::unexpected(v.error());
  if (!o.hint)
    return core::fail(ErrorCode::kInvalidArgument,
                      "the built-in solver needs a position hint (SolveOptions::hint)");
  auto now = [&] { return elapsed ? elapsed() : 0.0; };
  auto index_r = index_for(o);
  if (!index_r) return tl::unexpected(index_r.error());
  const SkyIndex& index = **index_r;
  const Frame f = make_frame(stars, o, options_);
  const double hint_ra = o.hint->ra.deg(), hint_dec = o.hint->dec.deg();

  SolveResult result;
  const int np = std::min<int>(o.max_pattern_stars, static_cast<int>(f.stars.size()));
  std::vector<std::pair<std::uint32_t, double>> hits;
  long quads_tried = 0;
  bool timed_out = false;

  // Refines a hypothesis that passed verification; returns true when it is accepted.
  // min_extra: matches its seed's stars left out must still find both ways (a triangle's);
  // min_tests: image stars each verification tests at least.
  auto refine = [&](Verification v, const Excluded& quad_stars, int min_extra,
                    int min_tests) -> bool {
    TanFitOptions fo;
    fo.crpix_x = f.crpix_x;
    fo.crpix_y = f.crpix_y;
    fo.width_px = o.width_px;
    fo.height_px = o.height_px;
    TanFit fit;
    std::vector<FitPoint> pts;
    std::vector<RefPoint> refs;
    double sigma = 1.0;
    for (int iter = 0; iter < 3; ++iter) {
      pts = fit_points(f, index, v);
      if (static_cast<int>(pts.size()) < 4) return false;
      auto r = fit_tan(pts, fo);
      if (!r) return false;
      fit = std::move(*r);
      fo.crval_guess = core::SkyPosition{core::Angle::from_deg(fit.model.plane.ra0_deg()),
                                         core::Angle::from_deg(fit.model.plane.dec0_deg())};
      const double scale_deg = std::sqrt(
          std::abs(fit.model.cd[0] * fit.model.cd[3] - fit.model.cd[1] * fit.model.cd[2]));
      sigma = std::clamp(2.0 * fit.rms_arcsec / 3600.0 / scale_deg, 0.5, 3.0);
      refs = project_refs(index, fit.model, f);
      v = verify(
          refs, f, options_.distractor_fraction, [&](double, double) { return sigma; }, {}, false,
          min_tests);
    }
    if (v.log_odds < o.min_log_odds) return false;
    // The fitted model, its quad left out, must still find the other stars both ways.
    const auto sigma_fn = [&](double, double) { return sigma; };
    const Verification others =
        verify(refs, f, options_.distractor_fraction, sigma_fn, quad_stars, true, min_tests);
    if (others.log_odds < o.min_hypothesis_log_odds || others.matched_both_ways < min_extra)
      return false;
    // The final fit uses every star that agrees with the model, not only the best prefix's.
    const double log_odds = v.log_odds;
    v.matches = match_all(refs, f, sigma);
    pts = fit_points(f, index, v);
    if (static_cast<int>(pts.size()) < o.min_matched) return false;
    auto r = fit_tan(pts, fo);
    if (!r) return false;
    TanFit final_fit = choose_sip(*r, pts, o, f);
    auto wcs = final_fit.wcs();
    if (!wcs) return false;
    const double scale = wcs->scale_arcsec_per_px();
    if (scale < f.min_scale_deg * 3600.0 || scale > f.max_scale_deg * 3600.0) return false;
    const double cra = final_fit.model.plane.ra0_deg(), cdec = final_fit.model.plane.dec0_deg();
    if (separation_deg(cra, cdec, hint_ra, hint_dec) > o.search_radius_deg * 1.001) return false;
    if (final_fit.n_inliers < o.min_matched) return false;
    if (final_fit.rms_arcsec > o.max_rms_px * scale) return false;
    result.solved = true;
    result.catalog = catalog_->name();
    result.reason.clear();
    result.centre = {core::Angle::from_deg(cra), core::Angle::from_deg(cdec)};
    result.pa = wcs->position_angle();
    result.scale_arcsec_per_px = scale;
    result.parity = wcs->parity();
    result.sip_order = final_fit.sip ? final_fit.sip->order : 0;
    result.wcs = std::move(*wcs);
    result.rms_arcsec = final_fit.rms_arcsec;
    result.log_odds = log_odds;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      if (!final_fit.inlier[k]) continue;
      const auto& [fi, si] = v.matches[k];
      StarMatch m;
      m.image_index = f.original[static_cast<std::size_t>(fi)];
      m.catalog_id = index.stars()[si].star.id;
      m.x_px = pts[k].x_px;
      m.y_px = pts[k].y_px;
      m.ra_deg = pts[k].ra_deg;
      m.dec_deg = pts[k].dec_deg;
      m.residual_arcsec = final_fit.residual_arcsec[k];
      result.matches.push_back(m);
    }
    return true;
  };

  // Tries one image quad (frame star indices) in parity s against the index.
  auto try_quad = [&](const std::array<int, 4>& q, int s) -> bool {
    std::array<QuadPoint, 4> p;
    for (int k = 0; k < 4; ++k) p[k] = {s * f.stars[q[k]].x_px, f.stars[q[k]].y_px};
    const QuadCode code = quad_code(p);
    const bool wide_ok = q[3] < options_.wide_pattern_stars && code.ab <= f.max_wide_ab_px;
    if (!code.c_and_d_inside || code.ab < f.min_ab_px || (code.ab > f.max_ab_px && !wide_ok))
      return false;
    // Near a canonicalisation boundary noise may flip the order: query the alternatives too.
    std::array<std::array<int, 4>, 4> orders;
    int no = 0;
    const auto& c = code.code;
    const double tol = options_.code_tolerance;
    orders[no++] = code.order;
    const bool flip_ab = std::abs(c[0] + c[2] - 1.0) < tol;
    const bool flip_cd = std::abs(c[0] - c[2]) < tol;
    const auto [a, b, cc, d] = code.order;
    if (flip_ab) orders[no++] = {b, a, cc, d};
    if (flip_cd) orders[no++] = {a, b, d, cc};
    if (flip_ab && flip_cd) orders[no++] = {b, a, d, cc};
    for (int oi = 0; oi < no; ++oi) {
      const auto& ord = orders[oi];
      const auto qc = quad_code_for(p[ord[0]], p[ord[1]], p[ord[2]], p[ord[3]]);
      index.find_quads(qc, tol, hits);
      ++quads_tried;
      for (const auto& [qi, d2] : hits) {
        const auto& quad = index.quads()[qi];
        const double scale = quad.ab_deg / code.ab;
        if (scale < f.min_scale_deg || scale > f.max_scale_deg) continue;
        const std::array<int, 4> img{q[ord[0]], q[ord[1]], q[ord[2]], q[ord[3]]};
        const std::array<const SkyIndex::Star*, 4> cat{
            &index.stars()[quad.star[0]], &index.stars()[quad.star[1]],
            &index.stars()[quad.star[2]], &index.stars()[quad.star[3]]};
        const TanModel model = similarity(f, img, cat, s);
        double cra = 0.0, cdec = 0.0;
        model.pixel_to_sky(f.crpix_x, f.crpix_y, cra, cdec);
        if (separation_deg(cra, cdec, hint_ra, hint_dec) > o.search_radius_deg) continue;
        ++result.hypotheses_tested;
        const double qx = 0.25 * (f.stars[img[0]].x_px + f.stars[img[1]].x_px +
                                  f.stars[img[2]].x_px + f.stars[img[3]].x_px);
        const double qy = 0.25 * (f.stars[img[0]].y_px + f.stars[img[1]].y_px +
                                  f.stars[img[2]].y_px + f.stars[img[3]].y_px);
        const auto refs = project_refs(index, model, f);
        // The quad's own stars match by construction: the odds are those of the other stars.
        Excluded quad_stars;
        quad_stars.any = true;
        for (int k = 0; k < 4; ++k) {
          quad_stars.image[k] = img[k];
          quad_stars.catalog[k] = quad.star[k];
        }
        Verification v = verify(
            refs, f, options_.distractor_fraction,
            [&](double x, double y) {
              return options_.hypothesis_sigma_px +
                     options_.sigma_growth_px * std::hypot(x - qx, y - qy) / code.ab;
            },
            quad_stars, true);
        if (v.log_odds < o.min_hypothesis_log_odds) continue;
        for (int k = 0; k < 4; ++k) v.matches.emplace_back(img[k], quad.star[k]);
        if (refine(std::move(v), quad_stars, 0, kMinTestStars)) return true;
      }
    }
    return false;
  };

  // The sparse case: few enough catalog stars around the hint that a frame may hold no quad of
  // them, and few enough triangles that trying them is cheap (a deep catalog's frames have quads).
  auto sparse_enough_for_triangles = [&] {
    if (f.max_triangle_px <= f.min_ab_px) return false;
    const double h_deg = o.height_px * o.scale_arcsec_per_px / 3600.0;
    const double cone_deg = o.search_radius_deg + f.half_diagonal_px * h_deg / f.height;
    const double cone_area_deg2 =
        2.0 * std::numbers::pi * (1.0 - std::cos(cone_deg * kDeg)) / (kDeg * kDeg);
    const double frame_area_deg2 = h_deg * h_deg * f.width / f.height;
    const auto n = static_cast<double>(index.stars_near(hint_ra, hint_dec, cone_deg).size());
    return n * frame_area_deg2 / cone_area_deg2 <= options_.triangle_max_catalog_stars;
  };

  // Tries one image triangle (frame star indices) against the index's, both parities.
  long triangles_tried = 0;
  std::vector<std::pair<std::uint32_t, double>> tri_hits;
  auto try_triangle = [&](const std::array<int, 3>& t) -> bool {
    const auto& p = f.points;
    auto dist = [&](int a, int b) { return std::hypot(p[a].x - p[b].x, p[a].y - p[b].y); };
    // side[v]: the side opposite vertex v; vertices ordered by it, longest first.
    std::array<double, 3> side{dist(t[1], t[2]), dist(t[0], t[2]), dist(t[0], t[1])};
    std::array<int, 3> by{0, 1, 2};
    std::sort(by.begin(), by.end(), [&](int x, int y) { return side[x] > side[y]; });
    const double longest = side[by[0]];
    if (longest < f.min_ab_px || longest > f.max_triangle_px ||
        side[by[2]] < f.min_triangle_side_px)
      return false;
    const double tol_px = options_.triangle_tolerance_px;
    index.find_triangles({side[by[1]] / longest, side[by[2]] / longest}, 2.0 * tol_px / longest,
                         tri_hits);
    ++triangles_tried;
    const std::array<int, 3> img_sorted{t[by[0]], t[by[1]], t[by[2]]};
    const std::array<double, 3> img_side{side[by[0]], side[by[1]], side[by[2]]};
    const double cx = (p[t[0]].x + p[t[1]].x + p[t[2]].x) / 3.0;
    const double cy = (p[t[0]].y + p[t[1]].y + p[t[2]].y) / 3.0;
    for (const auto& [ti, d2] : tri_hits) {
      const auto& tri = index.triangles()[ti];
      const double scale = tri.longest_deg / longest;
      if (scale < f.min_scale_deg || scale > f.max_scale_deg) continue;
      const std::array<const SkyIndex::Star*, 3> cat{
          &index.stars()[tri.star[0]], &index.stars()[tri.star[1]], &index.stars()[tri.star[2]]};
      std::array<double, 3> cat_side_px{};
      for (int v = 0; v < 3; ++v)
        cat_side_px[v] =
            separation_deg(cat[(v + 1) % 3]->star.ra_deg, cat[(v + 1) % 3]->star.dec_deg,
                           cat[(v + 2) % 3]->star.ra_deg, cat[(v + 2) % 3]->star.dec_deg) /
            scale;
      // Near-equal sides leave the vertex order open and a near-flat triangle the parity: every
      // assignment whose similarity puts the three stars within the tolerance is a hypothesis.
      std::array<int, 3> perm{0, 1, 2};
      do {
        bool sides_agree = true;
        for (int v = 0; v < 3; ++v)
          sides_agree = sides_agree && std::abs(img_side[perm[v]] - cat_side_px[v]) <= 2 * tol_px;
        if (!sides_agree) continue;
        const std::array<int, 3> img{img_sorted[perm[0]], img_sorted[perm[1]], img_sorted[perm[2]]};
        for (int s : {1, -1}) {
          const TanModel model = similarity(f, img, cat, s);
          bool fits = true;
          for (int v = 0; v < 3 && fits; ++v) {
            double x = 0.0, y = 0.0;
            fits = model.sky_to_pixel(cat[v]->star.ra_deg, cat[v]->star.dec_deg, x, y) &&
                   std::hypot(x - p[img[v]].x, y - p[img[v]].y) <= tol_px;
          }
          if (!fits) continue;
          double cra = 0.0, cdec = 0.0;
          model.pixel_to_sky(f.crpix_x, f.crpix_y, cra, cdec);
          if (separation_deg(cra, cdec, hint_ra, hint_dec) > o.search_radius_deg) continue;
          ++result.hypotheses_tested;
          const auto refs = project_refs(index, model, f);
          Excluded own;
          own.any = true;
          for (int v = 0; v < 4; ++v) {
            own.image[v] = img[std::min(v, 2)];
            own.catalog[v] = tri.star[std::min(v, 2)];
          }
          Verification v = verify(
              refs, f, options_.distractor_fraction,
              [&](double x, double y) {
                return options_.hypothesis_sigma_px +
                       options_.sigma_growth_px * std::hypot(x - cx, y - cy) / longest;
              },
              own, true, options_.triangle_verify_stars);
          if (v.log_odds < o.min_hypothesis_log_odds ||
              v.matched_both_ways < options_.triangle_min_extra_matches)
            continue;
          for (int k = 0; k < 3; ++k) v.matches.emplace_back(img[k], tri.star[k]);
          if (refine(std::move(v), own, options_.triangle_min_extra_matches,
                     options_.triangle_verify_stars))
            return true;
        }
      } while (std::next_permutation(perm.begin(), perm.end()));
    }
    return false;
  };

  // astrometry.net's order: add stars one by one (brightest first), trying every quad that
  // includes the newest star, so a frame solves with the fewest stars that can solve it.
  for (int k = 3; k < np && !result.solved && !timed_out; ++k) {
    for (int i = 0; i < k && !result.solved && !timed_out; ++i)
      for (int j = i + 1; j < k && !result.solved && !timed_out; ++j)
        for (int l = j + 1; l < k && !result.solved; ++l) {
          const std::array<int, 4> q{i, j, l, k};
          if (try_quad(q, 1) || try_quad(q, -1)) break;
          if ((quads_tried & 63) == 0 && now() > o.time_limit_s) {
            timed_out = true;
            break;
          }
        }
  }
  if (!result.solved && !timed_out && sparse_enough_for_triangles()) {
    const int nt = std::min<int>(options_.triangle_stars, static_cast<int>(f.stars.size()));
    for (int k = 2; k < nt && !result.solved && !timed_out; ++k)
      for (int i = 0; i < k && !result.solved && !timed_out; ++i)
        for (int j = i + 1; j < k; ++j) {
          if (try_triangle({i, j, k})) break;
          if ((triangles_tried & 63) == 0 && now() > o.time_limit_s) {
            timed_out = true;
            break;
          }
        }
  }
  result.time_s = now();
  if (!result.solved) {
    if (timed_out)
      result.reason =
          fmt::format("time limit {} s reached after {} quads, {} triangles, {} hypotheses",
                      o.time_limit_s, quads_tried, triangles_tried, result.hypotheses_tested);
    else
      result.reason = fmt::format(
          "no verified match within {} deg of RA {:.5f} Dec {:+.5f} at {:.4f}\"/px +- {:.0f}% "
          "({} stars, {} quads, {} triangles, {} hypotheses, {} catalog stars to mag {:.1f})",
          o.search_radius_deg, hint_ra, hint_dec, o.scale_arcsec_per_px, o.scale_tolerance * 100,
          f.stars.size(), quads_tried, triangles_tried, result.hypotheses_tested,
          index.stars().size(), index.mag_limit());
    if (options_.fallback) return solve_with_fallback(stars, o, elapsed, result);
  }
  return result;
}

core::Result<SolveResult> HintedSolver::solve_with_fallback(std::span<const ImageStar> stars,
                                                            const SolveOptions& o,
                                                            const ElapsedSeconds& elapsed,
                                                            const SolveResult& builtin) const {
  const std::string name{to_string(options_.fallback->backend())};
  // The fallback's time limit is its own: a deep catalog that used up its time must not leave the
  // shallow one none.
  const double handed_over_s = elapsed ? elapsed() : 0.0;
  ElapsedSeconds own;
  if (elapsed) own = [&elapsed, handed_over_s] { return elapsed() - handed_over_s; };
  auto r = options_.fallback->solve(stars, o, own);
  if (!r)
    return core::fail(r.error().code, fmt::format("built-in solver: {}; fallback {}: {}",
                                                  builtin.reason, name, r.error().message));
  r->used_fallback = true;
  r->hypotheses_tested += builtin.hypotheses_tested;
  if (elapsed) r->time_s = elapsed();
  if (!r->solved)
    r->reason =
        fmt::format("built-in solver: {}; fallback {}: {}", builtin.reason, name, r->reason);
  return r;
}

core::Result<std::shared_ptr<const Solver>> make_chained_solver(
    std::span<const std::shared_ptr<const Catalog>> catalogs, const HintedSolverOptions& options) {
  if (catalogs.empty())
    return core::fail(ErrorCode::kInvalidArgument, "make_chained_solver: no catalogs given");
  std::shared_ptr<const Solver> next = options.fallback;
  for (std::size_t i = catalogs.size(); i-- > 0;) {
    if (!catalogs[i])
      return core::fail(ErrorCode::kInvalidArgument,
                        fmt::format("make_chained_solver: catalog {} is null", i));
    HintedSolverOptions o = options;
    o.fallback = next;
    auto solver = HintedSolver::create(catalogs[i], o);
    if (!solver) return tl::unexpected(solver.error());
    next = std::move(*solver);
  }
  return next;
}

}  // namespace lvmagp::astrometry
