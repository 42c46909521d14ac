#include "agp/ifu_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <asio/experimental/awaitable_operators.hpp>

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

core::Status IfuCalibrationRequest::validate() const {
  if (!(std::abs(star.dec.deg()) <= 90.0) || !std::isfinite(star.ra.deg()))
    return fail(ErrorCode::kInvalidArgument, "calibrate-ifu: the star's RA/Dec is not on the sky");
  if (!(exptime_s > 0.0 && exptime_s <= 600.0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("calibrate-ifu: exposure time {} s must be in (0, 600]", exptime_s));
  if (ring_radii_px.empty())
    return fail(ErrorCode::kInvalidArgument, "calibrate-ifu: no raster rings");
  for (double r : ring_radii_px)
    if (!(r > 0.0 && r <= 100.0))
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("calibrate-ifu: ring radius {} px must be in (0, 100]", r));
  if (points_per_ring < 3 || points_per_ring > 64)
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("calibrate-ifu: {} points per ring must be in [3, 64]", points_per_ring));
  return core::ok();
}

namespace {

// One raster point's residuals (model - counts) / sigma; parameters (x, z, ln sigma) shared by
// all points, and the point's own flux: clouds and extinction change the star's light between
// exposures, and the cameras cannot see it on the IFU to say by how much.
struct IfuSampleResiduals {
  const IfuSample* sample;
  const std::map<std::string, optics::IfuFibre, std::less<>>* fibres;
  double radius_px;
  bool operator()(double const* const* p, double* residuals) const {
    const double x = p[0][0], z = p[0][1], sigma = std::exp(p[0][2]), flux = p[1][0];
    int k = 0;
    for (const devices::FibreCounts& c : sample->fibres) {
      auto it = fibres->find(c.fibre);
      if (it == fibres->end() || !(c.sigma_e > 0.0)) continue;
      const double rho = std::hypot(sample->star_px[0] - (x + it->second.dx_px),
                                    sample->star_px[1] - (z + it->second.dz_px));
      residuals[k++] =
          (flux * optics::gaussian_disc_fraction(rho, radius_px, sigma) - c.counts_e) / c.sigma_e;
    }
    return true;
  }
};

// The pixel's 1-sigma (px) from the fit's covariance, scaled by the reduced chi^2 when above 1;
// NaN when it cannot be computed. A raster point that put the star off every fibre leaves its own
// flux unconstrained: the Jacobian is rank deficient there and the default (sparse QR) covariance
// gives up. The pseudo-inverse drops those directions, which do not touch the pixel.
std::array<double, 2> pixel_sigma(ceres::Problem& problem, const double* pixel_block,
                                  double reduced_chi2) {
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks{{pixel_block, pixel_block}};
  std::array<double, 9> c{};
  if (!cov.Compute(blocks, &problem) || !cov.GetCovarianceBlock(pixel_block, pixel_block, c.data()))
    return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  const double k = std::max(1.0, reduced_chi2);
  return {std::sqrt(c[0] * k), std::sqrt(c[4] * k)};
}

}  // namespace

core::Result<IfuFit> fit_ifu_centre(std::span<const IfuSample> samples,
                                    const optics::IfuLayout& layout, std::array<double, 2> start) {
  if (samples.size() < 8)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("IFU fit: {} raster points, at least 8 needed", samples.size()));
  std::map<std::string, optics::IfuFibre, std::less<>> fibres;
  for (const auto& f : layout.fibres) fibres.emplace(f.name, f);
  // Each point's usable counts (a fibre of the layout, a positive sigma: what the residuals take).
  std::vector<int> usable(samples.size(), 0);
  int n = 0;
  double peak = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i)
    for (const auto& c : samples[i].fibres)
      if (fibres.count(c.fibre) && c.sigma_e > 0.0) {
        ++usable[i];
        ++n;
        peak = std::max(peak, c.counts_e);
      }
  if (n < 16 || !(peak > 0.0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("IFU fit: {} usable fibre counts (peak {:.0f} e-): no star in the "
                            "fibres",
                            n, peak));
  std::array<double, 3> p{start[0], start[1], std::log(1.0)};
  // First one flux for every point (the star's light when it is inside the core: the peak),
  // which pins the pattern; then each point's own, from there.
  std::vector<double> flux(samples.size(), peak);
  double shared = peak;
  auto solve = [&](bool one_flux, ceres::Problem& problem) {
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (usable[i] == 0) continue;
      auto* cost = new ceres::DynamicNumericDiffCostFunction<IfuSampleResiduals>(
          new IfuSampleResiduals{&samples[i], &fibres, layout.core_radius_px});
      cost->AddParameterBlock(3);
      cost->AddParameterBlock(1);
      cost->SetNumResiduals(usable[i]);
      problem.AddResidualBlock(cost, nullptr, p.data(), one_flux ? &shared : &flux[i]);
    }
    ceres::Solver::Options o;
    o.max_num_iterations = 200;
    o.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    return summary;
  };
  ceres::Problem first;
  const ceres::Solver::Summary s1 = solve(true, first);
  if (!s1.IsSolutionUsable() || s1.termination_type == ceres::NO_CONVERGENCE)
    return fail(ErrorCode::kInvalidArgument, "IFU fit did not converge: " + s1.BriefReport());
  std::fill(flux.begin(), flux.end(), shared);
  ceres::Problem problem;
  const ceres::Solver::Summary summary = solve(false, problem);
  if (!summary.IsSolutionUsable() || summary.termination_type == ceres::NO_CONVERGENCE)
    return fail(ErrorCode::kInvalidArgument, "IFU fit did not converge: " + summary.BriefReport());
  IfuFit fit;
  fit.pixel = {p[0], p[1]};
  fit.sigma_px = std::exp(p[2]);
  std::vector<double> sorted = flux;
  std::sort(sorted.begin(), sorted.end());
  fit.flux_e = sorted[sorted.size() / 2];
  fit.n_counts = n;
  const int dof = n - 3 - static_cast<int>(samples.size());
  fit.reduced_chi2 = 2.0 * summary.final_cost / std::max(1, dof);
  fit.pixel_sigma = pixel_sigma(problem, p.data(), fit.reduced_chi2);
  return fit;
}

asio::awaitable<core::Result<IfuCalibration>> calibrate_ifu(TelescopeUnit& unit,
                                                            IfuCalibrationRequest request) {
  using namespace asio::experimental::awaitable_operators;
  if (auto s = request.validate(); !s) co_return tl::unexpected(s.error());
  devices::TelescopeDevices& dev = unit.devices();
  if (!dev.spectrograph)
    co_return fail(
        ErrorCode::kUnavailable,
        fmt::format("telescope {} has no spectrograph fibres to calibrate against", unit.name()));
  IfuCalibration out;
  out.believed_pixel = request.believed_pixel.value_or(unit.telescope_config().ifu_pixel);
  AcquireRequest a;
  a.target = request.star;
  a.exptime_s = request.exptime_s;
  a.reference_pixel = out.believed_pixel;
  auto acq = co_await unit.acquire(a);
  if (!acq) co_return tl::unexpected(acq.error());
  // The raster measures where the star is at every point: it needs the star near the IFU, not
  // the acquisition's tolerance (nor its PA).
  if (!acq->converged && !(acq->final_error_arcsec < 5.0))
    co_return fail(ErrorCode::kUnavailable,
                   fmt::format("calibrate-ifu: the star was not acquired ({:.2f}\" after {} "
                               "corrections)",
                               acq->final_error_arcsec, acq->corrections));
  auto guard = unit.begin_sequence(kAcquiring);
  if (!guard) co_return tl::unexpected(guard.error());

  std::vector<std::array<double, 2>> points{out.believed_pixel};
  for (double r : request.ring_radii_px)
    for (int k = 0; k < request.points_per_ring; ++k) {
      const double a = 2.0 * std::numbers::pi * k / request.points_per_ring;
      points.push_back(
          {out.believed_pixel[0] + r * std::cos(a), out.believed_pixel[1] + r * std::sin(a)});
    }
  std::optional<astrometry::Wcs> wcs;
  double scale = 0.0;
  int unsolved = 0;
  for (const auto& q : points) {
    if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());
    if (wcs) {
      // The sky now on q, and the offset that brings the star there.
      auto sky = wcs->pixel_to_sky(q[0], q[1]);
      if (!sky) co_return tl::unexpected(sky.error());
      const auto e = sky_error_arcsec(request.star, *sky);
      devices::MountOffset off;
      off.ra_arcsec = e[0];
      off.dec_arcsec = e[1];
      if (auto s = co_await dev.mount->offset(off); !s) co_return tl::unexpected(s.error());
    }
    auto [fibres, frames] = co_await (dev.spectrograph->expose(request.exptime_s) &&
                                      unit.expose_all(devices::ExposeRequest{request.exptime_s}));
    if (!fibres) co_return tl::unexpected(fibres.error());
    std::vector<devices::Frame> ok;
    for (auto& f : frames)
      if (f) ok.push_back(std::move(*f));
    const FieldSolution field = unit.solve_field(ok, out.believed_pixel);
    if (!field.solved) {
      if (++unsolved > static_cast<int>(points.size()) / 4)
        co_return fail(ErrorCode::kUnavailable,
                       "calibrate-ifu: too many raster frames did not solve: " + field.reason);
      continue;
    }
    auto star = field.wcs.sky_to_pixel(request.star);
    if (!star) continue;
    out.samples.push_back({*star, std::move(fibres->fibres)});
    wcs = field.wcs;
    scale = field.scale_arcsec_per_px;
  }
  auto fit = fit_ifu_centre(out.samples, optics::lvm_ifu_layout(2), out.believed_pixel);
  if (!fit) co_return tl::unexpected(fit.error());
  out.fit = *fit;
  out.shift_px = {fit->pixel[0] - out.believed_pixel[0], fit->pixel[1] - out.believed_pixel[1]};
  out.shift_arcsec = std::hypot(out.shift_px[0], out.shift_px[1]) * scale;
  co_return out;
}

}  // namespace lvmagp::agp
