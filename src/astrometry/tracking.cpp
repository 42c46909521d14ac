#include "astrometry/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include <fmt/format.h>

#include "astrometry/fit_tan.hpp"
#include "astrometry/pattern_match.hpp"

namespace lvmagp::astrometry {
namespace {

using core::ErrorCode;
// Distractor fraction of the log-odds (as HintedSolverOptions::distractor_fraction).
constexpr double kDistractor = 0.25;

struct Pair {
  int star = 0;  // index into the sorted frame stars
  int ref = 0;   // index into reference.stars
  double d2 = 0.0;
};

TanModel model_of(const Wcs& wcs) {
  const auto& t = wcs.tan_parameters();
  TanModel m;
  m.plane = TangentPlane(t.crval_ra_deg, t.crval_dec_deg);
  m.crpix_x = t.crpix_x;
  m.crpix_y = t.crpix_y;
  m.cd = t.cd;
  return m;
}

}  // namespace

core::Status TrackingOptions::validate() const {
  auto bad = [](std::string m) { return core::fail(ErrorCode::kInvalidArgument, std::move(m)); };
  if (!(match_radius_px > 0.0))
    return bad(fmt::format("match_radius_px {} must be > 0", match_radius_px));
  if (min_matched < 4) return bad(fmt::format("min_matched {} must be >= 4", min_matched));
  if (max_stars < 4) return bad(fmt::format("max_stars {} must be >= 4", max_stars));
  if (!(max_rms_arcsec > 0.0))
    return bad(fmt::format("max_rms_arcsec {} must be > 0", max_rms_arcsec));
  if (!(reference_per_star >= 1.0))
    return bad(fmt::format("reference_per_star {} must be >= 1", reference_per_star));
  return core::ok();
}

core::Result<TrackingReference> make_tracking_reference(const Catalog& catalog,
                                                        core::SkyPosition centre, double radius_deg,
                                                        double mag_limit) {
  auto cone = catalog.cone({centre.ra.deg(), centre.dec.deg(), radius_deg, mag_limit});
  if (!cone) return tl::unexpected(cone.error());
  TrackingReference ref{centre, radius_deg, std::move(*cone)};
  std::stable_sort(ref.stars.begin(), ref.stars.end(),
                   [](const CatalogStar& a, const CatalogStar& b) { return a.mag < b.mag; });
  return ref;
}

core::Result<TrackingReference> make_tracking_reference(const Catalog& catalog, const Wcs& previous,
                                                        const SolveOptions& options,
                                                        double mag_limit) {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  auto centre = previous.pixel_to_sky((options.width_px + 1) / 2.0, (options.height_px + 1) / 2.0);
  if (!centre) return tl::unexpected(centre.error());
  const double radius = 0.5 * std::hypot(options.width_px, options.height_px) *
                        previous.scale_arcsec_per_px() / 3600.0 * 1.2;
  auto ref = make_tracking_reference(catalog, *centre, radius, mag_limit);
  if (ref && options.epoch_jyear)
    for (auto& s : ref->stars) s = propagate_star(s, *options.epoch_jyear - 2000.0);
  return ref;
}

core::Result<SolveResult> track(const TrackingReference& reference, const Wcs& previous,
                                std::span<const ImageStar> stars, const SolveOptions& options,
                                const TrackingOptions& tracking, const ElapsedSeconds& elapsed) {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  if (auto v = tracking.validate(); !v) return tl::unexpected(v.error());
  if (auto v = validate_stars(stars, options); !v) return tl::unexpected(v.error());

  // Frame stars, brightest first, in a k-d tree.
  std::vector<int> order(stars.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return stars[a].flux > stars[b].flux; });
  order.resize(std::min<std::size_t>(order.size(), static_cast<std::size_t>(tracking.max_stars)));
  detail::PointCloud<2> cloud;
  for (int i : order) cloud.pts.push_back({stars[i].x_px, stars[i].y_px});
  detail::KdTree<2> tree(2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();

  const double w = options.width_px, h = options.height_px;
  const std::size_t max_refs = std::max<std::size_t>(
      30,
      static_cast<std::size_t>(tracking.reference_per_star * static_cast<double>(order.size())));
  // Projects the reference through a model and pairs mutual nearest neighbours within radius.
  std::vector<double> rx, ry;
  std::vector<int> rid;
  auto match = [&](const TanModel& model, double radius) {
    rx.clear();
    ry.clear();
    rid.clear();
    for (std::size_t k = 0; k < reference.stars.size() && rid.size() < max_refs; ++k) {
      double x = 0.0, y = 0.0;
      if (!model.sky_to_pixel(reference.stars[k].ra_deg, reference.stars[k].dec_deg, x, y))
        continue;
      if (x < 0.5 - radius || y < 0.5 - radius || x > w + 0.5 + radius || y > h + 0.5 + radius)
        continue;
      rx.push_back(x);
      ry.push_back(y);
      rid.push_back(static_cast<int>(k));
    }
    std::vector<Pair> best_for_star(order.size(), Pair{-1, -1, radius * radius});
    for (std::size_t r = 0; r < rid.size(); ++r) {
      std::uint32_t idx = 0;
      double d2 = 0.0;
      const std::array<double, 2> q{rx[r], ry[r]};
      if (tree.knnSearch(q.data(), 1, &idx, &d2) == 0 || d2 > radius * radius) continue;
      if (d2 < best_for_star[idx].d2) best_for_star[idx] = {static_cast<int>(idx), rid[r], d2};
    }
    std::vector<Pair> pairs;
    for (const auto& p : best_for_star)
      if (p.ref >= 0) pairs.push_back(p);
    return pairs;
  };
  auto points_of = [&](const std::vector<Pair>& pairs) {
    std::vector<FitPoint> pts;
    for (const auto& p : pairs) {
      const auto& s = stars[order[p.star]];
      const auto& c = reference.stars[p.ref];
      pts.push_back({s.x_px, s.y_px, c.ra_deg, c.dec_deg});
    }
    return pts;
  };

  SolveResult result;
  auto now = [&] { return elapsed ? elapsed() : 0.0; };
  TanFitOptions fo;
  fo.crpix_x = (options.width_px + 1) / 2.0;
  fo.crpix_y = (options.height_px + 1) / 2.0;
  fo.width_px = options.width_px;
  fo.height_px = options.height_px;
  TanModel model = model_of(previous);
  double radius = tracking.match_radius_px;
  std::vector<Pair> pairs;
  TanFit fit;
  for (int pass = 0; pass < 2; ++pass) {
    pairs = match(model, radius);
    if (static_cast<int>(pairs.size()) < tracking.min_matched) {
      result.reason = fmt::format("tracking lost: {} stars matched within {:.1f} px (need {})",
                                  pairs.size(), radius, tracking.min_matched);
      result.time_s = now();
      return result;
    }
    const auto pts = points_of(pairs);
    double ra = 0.0, dec = 0.0;
    model.pixel_to_sky(fo.crpix_x, fo.crpix_y, ra, dec);
    fo.crval_guess = core::SkyPosition{core::Angle::from_deg(ra), core::Angle::from_deg(dec)};
    auto r = fit_tan(pts, fo);
    if (!r) {
      result.reason = "tracking refit failed: " + r.error().message;
      result.time_s = now();
      return result;
    }
    fit = std::move(*r);
    model = fit.model;
    const double scale_arcsec =
        3600.0 * std::sqrt(std::abs(model.cd[0] * model.cd[3] - model.cd[1] * model.cd[2]));
    radius = std::max(4.0 * fit.rms_arcsec / scale_arcsec, 1.5);
  }
  const auto pts = points_of(pairs);
  auto wcs = fit.wcs();
  if (!wcs) return tl::unexpected(wcs.error());
  const double scale = wcs->scale_arcsec_per_px();
  const double lo = options.scale_arcsec_per_px * (1.0 - options.scale_tolerance);
  const double hi = options.scale_arcsec_per_px * (1.0 + options.scale_tolerance);
  if (fit.n_inliers < tracking.min_matched || scale < lo || scale > hi ||
      fit.rms_arcsec > tracking.max_rms_arcsec) {
    result.reason =
        fmt::format("tracking lost: refit rejected ({} inliers, scale {:.4f}\"/px, rms {:.2f}\")",
                    fit.n_inliers, scale, fit.rms_arcsec);
    result.time_s = now();
    return result;
  }
  // Log-odds as in the hinted solver's verification, with sigma from the fit.
  // Sigma from the fit, floored at 0.3 px, never from a loose match radius.
  const double sigma_px = std::max(fit.rms_arcsec / scale, 0.3);
  const double area = w * h;
  double log_odds = 0.0;
  for (std::size_t k = 0; k < pts.size(); ++k) {
    if (!fit.inlier[k]) continue;
    const double r_px = fit.residual_arcsec[k] / scale;
    const double g = std::exp(-r_px * r_px / (2 * sigma_px * sigma_px)) /
                     (2 * std::numbers::pi * sigma_px * sigma_px);
    log_odds += std::log((1 - kDistractor) * g + kDistractor / area) + std::log(area);
  }
  const std::size_t n_test = std::min(order.size(), std::max<std::size_t>(10, 2 * rid.size()));
  log_odds += std::log(kDistractor) *
              static_cast<double>(
                  n_test > static_cast<std::size_t>(fit.n_inliers) ? n_test - fit.n_inliers : 0);
  if (log_odds < options.min_log_odds) {
    result.reason =
        fmt::format("tracking refit has log-odds {:.1f} < {:.1f}", log_odds, options.min_log_odds);
    result.time_s = now();
    return result;
  }
  result.solved = true;
  result.centre = {core::Angle::from_deg(fit.model.plane.ra0_deg()),
                   core::Angle::from_deg(fit.model.plane.dec0_deg())};
  result.pa = wcs->position_angle();
  result.scale_arcsec_per_px = scale;
  result.parity = wcs->parity();
  result.wcs = std::move(*wcs);
  result.rms_arcsec = fit.rms_arcsec;
  result.log_odds = log_odds;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    if (!fit.inlier[k]) continue;
    StarMatch m;
    m.image_index = order[pairs[k].star];
    m.catalog_id = reference.stars[pairs[k].ref].id;
    m.x_px = pts[k].x_px;
    m.y_px = pts[k].y_px;
    m.ra_deg = pts[k].ra_deg;
    m.dec_deg = pts[k].dec_deg;
    m.residual_arcsec = fit.residual_arcsec[k];
    result.matches.push_back(m);
  }
  result.time_s = now();
  return result;
}

core::Result<SolveResult> track_or_solve(const Solver& solver, const TrackingReference& reference,
                                         const Wcs& previous, std::span<const ImageStar> stars,
                                         const SolveOptions& options,
                                         const TrackingOptions& tracking,
                                         const ElapsedSeconds& elapsed, bool* fell_back) {
  if (fell_back) *fell_back = false;
  auto tracked = track(reference, previous, stars, options, tracking, elapsed);
  if (!tracked || tracked->solved) return tracked;
  if (fell_back) *fell_back = true;
  SolveOptions full = options;
  auto centre = previous.pixel_to_sky((options.width_px + 1) / 2.0, (options.height_px + 1) / 2.0);
  if (!centre) return tl::unexpected(centre.error());
  full.hint = *centre;
  return solver.solve(stars, full, elapsed);
}

}  // namespace lvmagp::astrometry
