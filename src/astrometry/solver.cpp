#include "astrometry/solver.hpp"

#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "astrometry/astrometry_net.hpp"
#include "astrometry/hinted_solver.hpp"

namespace lvmagp::astrometry {

using core::ErrorCode;

ElapsedSeconds elapsed_seconds(const core::Clock& clock) {
  const core::TimePoint start = clock.now();
  return [&clock, start] { return std::chrono::duration<double>(clock.now() - start).count(); };
}

std::string_view to_string(SolverBackend backend) {
  switch (backend) {
    case SolverBackend::kBuiltin:
      return "builtin";
    case SolverBackend::kAstrometryNet:
      return "astrometry.net";
  }
  return "unknown";
}

core::Result<SolverBackend> parse_solver_backend(std::string_view name) {
  if (name == "builtin") return SolverBackend::kBuiltin;
  if (name == "astrometry.net") return SolverBackend::kAstrometryNet;
  return core::fail(ErrorCode::kInvalidArgument,
                    fmt::format("solver backend '{}' is not 'builtin' or 'astrometry.net'", name));
}

core::Status SolveOptions::validate() const {
  auto bad = [](std::string m) { return core::fail(ErrorCode::kInvalidArgument, std::move(m)); };
  if (width_px < 16 || height_px < 16)
    return bad(fmt::format("width_px x height_px {} x {} must both be >= 16", width_px, height_px));
  if (!std::isfinite(scale_arcsec_per_px) || scale_arcsec_per_px <= 0.0)
    return bad(fmt::format("scale_arcsec_per_px {} must be > 0", scale_arcsec_per_px));
  if (!std::isfinite(scale_tolerance) || scale_tolerance < 0.0 || scale_tolerance > 0.5)
    return bad(fmt::format("scale_tolerance {} must be in [0, 0.5]", scale_tolerance));
  if (hint) {
    const double ra = hint->ra.deg(), dec = hint->dec.deg();
    if (!std::isfinite(ra)) return bad(fmt::format("hint RA {} deg is not finite", ra));
    if (!std::isfinite(dec) || dec < -90.0 || dec > 90.0)
      return bad(fmt::format("hint Dec {} deg is outside [-90, 90]", dec));
  }
  if (!std::isfinite(search_radius_deg) || search_radius_deg <= 0.0 || search_radius_deg > 10.0)
    return bad(fmt::format("search_radius_deg {} must be in (0, 10]", search_radius_deg));
  if (max_pattern_stars < 4)
    return bad(fmt::format("max_pattern_stars {} must be >= 4", max_pattern_stars));
  if (max_verify_stars < 4)
    return bad(fmt::format("max_verify_stars {} must be >= 4", max_verify_stars));
  if (!std::isfinite(min_log_odds))
    return bad(fmt::format("min_log_odds {} must be finite", min_log_odds));
  if (!std::isfinite(min_hypothesis_log_odds))
    return bad(fmt::format("min_hypothesis_log_odds {} must be finite", min_hypothesis_log_odds));
  if (min_matched < 4) return bad(fmt::format("min_matched {} must be >= 4", min_matched));
  if (!(max_rms_px > 0.0) || !std::isfinite(max_rms_px))
    return bad(fmt::format("max_rms_px {} must be > 0", max_rms_px));
  if (max_sip_order != 0 && max_sip_order != 2 && max_sip_order != 3)
    return bad(fmt::format("max_sip_order {} must be 0, 2 or 3", max_sip_order));
  if (epoch_jyear && !(*epoch_jyear >= 1900.0 && *epoch_jyear <= 2200.0))
    return bad(fmt::format("epoch_jyear {} must be in [1900, 2200]", *epoch_jyear));
  if (!std::isfinite(time_limit_s) || time_limit_s <= 0.0)
    return bad(fmt::format("time_limit_s {} must be > 0", time_limit_s));
  return core::ok();
}

core::Status validate_stars(std::span<const ImageStar> stars, const SolveOptions& options) {
  auto bad = [](std::string m) { return core::fail(ErrorCode::kInvalidArgument, std::move(m)); };
  if (stars.size() < 4)
    return bad(fmt::format("{} stars given; a solve needs at least 4", stars.size()));
  for (std::size_t i = 0; i < stars.size(); ++i) {
    const auto& s = stars[i];
    if (!std::isfinite(s.x_px) || !std::isfinite(s.y_px) || !std::isfinite(s.flux))
      return bad(fmt::format("star {} has a non-finite position or flux ({}, {}, {})", i, s.x_px,
                             s.y_px, s.flux));
  }
  // Collinearity: the smaller eigenvalue of the positions' scatter matrix, as an RMS distance
  // from the best line, must exceed a pixel.
  double mx = 0, my = 0;
  for (const auto& s : stars) {
    mx += s.x_px;
    my += s.y_px;
  }
  const double n = static_cast<double>(stars.size());
  mx /= n;
  my /= n;
  double sxx = 0, syy = 0, sxy = 0;
  for (const auto& s : stars) {
    sxx += (s.x_px - mx) * (s.x_px - mx);
    syy += (s.y_px - my) * (s.y_px - my);
    sxy += (s.x_px - mx) * (s.y_px - my);
  }
  sxx /= n;
  syy /= n;
  sxy /= n;
  const double tr = sxx + syy, det = sxx * syy - sxy * sxy;
  const double lmin = 0.5 * tr - std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  if (std::sqrt(std::max(0.0, lmin)) < 1.0)
    return bad(fmt::format(
        "the {} stars lie on a line (RMS distance from it {:.3g} px < 1 px): no 2-D pattern",
        stars.size(), std::sqrt(std::max(0.0, lmin))));
  (void)options;
  return core::ok();
}

std::string SolveResult::brief() const {
  if (!solved) return "not solved: " + reason;
  return fmt::format(
      "solved: RA {:.6f} Dec {:+.6f} PA {:.4f} scale {:.4f} parity {:+d}, {} stars, rms {:.3f}\", "
      "log-odds {:.0f}, {:.1f} ms",
      centre.ra.deg(), centre.dec.deg(), pa.deg(), scale_arcsec_per_px, parity, n_matched(),
      rms_arcsec, log_odds, time_s * 1e3);
}

core::Result<std::shared_ptr<const Solver>> make_solver(SolverBackend backend,
                                                        std::shared_ptr<const Catalog> catalog,
                                                        const MakeSolverOptions& options) {
  return make_solver(backend, std::span(&catalog, 1), options);
}

core::Result<std::shared_ptr<const Solver>> make_solver(
    SolverBackend backend, std::span<const std::shared_ptr<const Catalog>> catalogs,
    const MakeSolverOptions& options) {
  if (catalogs.empty() || !catalogs.front())
    return core::fail(ErrorCode::kInvalidArgument, "make_solver: no catalog given");
  AstrometryNetOptions anet_options;
  anet_options.index.cache_dir = options.astrometry_net_index_dir;
  switch (backend) {
    case SolverBackend::kBuiltin: {
      HintedSolverOptions ho;
      if (options.astrometry_net_fallback) {
        auto fallback = AstrometryNetSolver::create(catalogs.front(), anet_options);
        if (!fallback) return tl::unexpected(fallback.error());
        ho.fallback = std::move(*fallback);
      }
      return make_chained_solver(catalogs, ho);
    }
    case SolverBackend::kAstrometryNet: {
      auto s = AstrometryNetSolver::create(catalogs.front(), anet_options);
      if (!s) return tl::unexpected(s.error());
      return std::shared_ptr<const Solver>(*s);
    }
  }
  return core::fail(ErrorCode::kInvalidArgument, "unknown solver backend");
}

}  // namespace lvmagp::astrometry
