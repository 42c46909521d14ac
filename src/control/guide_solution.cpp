#include "control/guide_solution.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>

namespace lvmagp::control {

namespace {

using Complex = std::complex<double>;

constexpr double kRadToArcsec = 180.0 / std::numbers::pi * 3600.0;

// A similarity about the guide pixel: m - g = a (r - g) + t.
struct Similarity {
  Complex a{1.0, 0.0};
  Complex t{0.0, 0.0};
};

// Weighted least squares over the used pairs (positions already relative to the guide pixel).
Similarity fit_similarity(std::span<const Complex> ref, std::span<const Complex> meas,
                          std::span<const double> w, const std::vector<bool>& used,
                          const GuideSolutionOptions& o) {
  double sw = 0.0;
  Complex r_mean, m_mean;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    if (!used[i]) continue;
    sw += w[i];
    r_mean += w[i] * ref[i];
    m_mean += w[i] * meas[i];
  }
  r_mean /= sw;
  m_mean /= sw;
  Complex cross;
  double rr = 0.0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    if (!used[i]) continue;
    const Complex rc = ref[i] - r_mean, mc = meas[i] - m_mean;
    cross += w[i] * mc * std::conj(rc);
    rr += w[i] * std::norm(rc);
  }
  Similarity s;
  const Complex turn = std::polar(1.0, o.held_rotation.rad());
  if (o.fit_rotation && o.fit_scale) {
    s.a = cross / rr;
  } else if (o.fit_rotation) {
    s.a = std::polar(o.held_scale, std::arg(cross));
  } else if (o.fit_scale) {
    s.a = turn * ((cross * std::conj(turn)).real() / rr);
  } else {
    s.a = o.held_scale * turn;
  }
  s.t = m_mean - s.a * r_mean;
  return s;
}

double weighted_spread2(std::span<const Complex> ref, std::span<const double> w,
                        const std::vector<bool>& used) {
  double sw = 0.0;
  Complex mean;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    if (!used[i]) continue;
    sw += w[i];
    mean += w[i] * ref[i];
  }
  mean /= sw;
  double s2 = 0.0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    if (used[i]) s2 += w[i] * std::norm(ref[i] - mean);
  }
  return s2 / sw;
}

// Gnomonic standard coordinates (east, north) of p about the tangent point p0, radians.
std::array<double, 2> standard_coordinates(core::SkyPosition p0, core::SkyPosition p) {
  const double dra = (p.ra - p0.ra).rad();
  const double cosc = p0.dec.sin() * p.dec.sin() + p0.dec.cos() * p.dec.cos() * std::cos(dra);
  return {p.dec.cos() * std::sin(dra) / cosc,
          (p0.dec.cos() * p.dec.sin() - p0.dec.sin() * p.dec.cos() * std::cos(dra)) / cosc};
}

std::string fmt_signed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%+.*f", decimals, v);
  return buf;
}

}  // namespace

core::Status GuideSolutionOptions::validate() const {
  auto bad = [](const std::string& field, double value, const char* rule) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      field + " is " + std::to_string(value) + ", " + rule);
  };
  if (!(std::isfinite(clip_sigma) && clip_sigma > 0))
    return bad("clip_sigma", clip_sigma, "must be > 0");
  if (!(std::isfinite(min_clip_scale_px) && min_clip_scale_px > 0)) {
    return bad("min_clip_scale_px", min_clip_scale_px, "must be > 0");
  }
  if (max_clip_iterations < 0)
    return bad("max_clip_iterations", max_clip_iterations, "must be >= 0");
  const int fewest = (fit_rotation || fit_scale) ? 2 : 1;
  if (min_stars < fewest) {
    return bad("min_stars", min_stars,
               fewest == 2 ? "must be >= 2 when rotation or scale is fitted" : "must be >= 1");
  }
  if (!(std::isfinite(min_spread_px) && min_spread_px > 0)) {
    return bad("min_spread_px", min_spread_px, "must be > 0");
  }
  if (!std::isfinite(held_rotation.rad()))
    return bad("held_rotation", held_rotation.rad(), "must be finite");
  if (!(std::isfinite(held_scale) && held_scale > 0))
    return bad("held_scale", held_scale, "must be > 0");
  return core::ok();
}

double GuideSolution::error_arcsec() const {
  return std::hypot(ra_error_arcsec, dec_error_arcsec);
}

std::string GuideSolution::brief() const {
  char scale_buf[32];
  std::snprintf(scale_buf, sizeof scale_buf, "%.6f", scale);
  char rms_buf[32];
  std::snprintf(rms_buf, sizeof rms_buf, "%.3f", rms_px);
  return "n=" + std::to_string(n_used) + "/" + std::to_string(n_used + n_rejected) +
         " dRA=" + fmt_signed(ra_error_arcsec, 3) + "\" dDec=" + fmt_signed(dec_error_arcsec, 3) +
         "\" dPA=" + fmt_signed(pa_error.deg(), 5) + "deg scale=" + scale_buf + " rms=" + rms_buf +
         "px";
}

core::Result<std::vector<StarPair>> pairs_from_catalog(std::span<const PixelPosition> measured,
                                                       std::span<const core::SkyPosition> catalog,
                                                       const astrometry::Wcs& reference_wcs,
                                                       std::span<const double> weights) {
  if (measured.size() != catalog.size() ||
      (!weights.empty() && weights.size() != measured.size())) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "pairs_from_catalog: " + std::to_string(measured.size()) + " measured, " +
                          std::to_string(catalog.size()) + " catalog, " +
                          std::to_string(weights.size()) + " weights; sizes must match");
  }
  std::vector<StarPair> pairs;
  pairs.reserve(measured.size());
  for (std::size_t i = 0; i < measured.size(); ++i) {
    auto px = reference_wcs.sky_to_pixel(catalog[i]);
    if (!px) {
      return core::fail(px.error().code,
                        "catalog star " + std::to_string(i) + ": " + px.error().message);
    }
    pairs.push_back({measured[i].x_ff, measured[i].z_ff, (*px)[0], (*px)[1],
                     weights.empty() ? 1.0 : weights[i]});
  }
  return pairs;
}

core::Result<GuideSolution> solve_guide(std::span<const StarPair> pairs,
                                        const astrometry::Wcs& reference_wcs, double guide_x_ff,
                                        double guide_z_ff, const GuideSolutionOptions& options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (!std::isfinite(guide_x_ff) || !std::isfinite(guide_z_ff)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "guide pixel must be finite");
  }
  const std::size_t n = pairs.size();
  if (n < static_cast<std::size_t>(options.min_stars)) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "guide solution needs at least " + std::to_string(options.min_stars) +
                          " matched stars, got " + std::to_string(n));
  }
  const Complex g(guide_x_ff, guide_z_ff);
  std::vector<Complex> ref(n), meas(n);
  std::vector<double> w(n);
  for (std::size_t i = 0; i < n; ++i) {
    const StarPair& p = pairs[i];
    if (!std::isfinite(p.x_ff) || !std::isfinite(p.z_ff) || !std::isfinite(p.ref_x_ff) ||
        !std::isfinite(p.ref_z_ff)) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "star pair " + std::to_string(i) + " has a non-finite position");
    }
    if (!(std::isfinite(p.weight) && p.weight > 0.0)) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "star pair " + std::to_string(i) + " has weight " +
                            std::to_string(p.weight) + ", must be finite and > 0");
    }
    ref[i] = Complex(p.ref_x_ff, p.ref_z_ff) - g;
    meas[i] = Complex(p.x_ff, p.z_ff) - g;
    w[i] = p.weight;
  }
  const bool needs_spread = options.fit_rotation || options.fit_scale;
  std::vector<bool> used(n, true);
  if (needs_spread && std::sqrt(weighted_spread2(ref, w, used)) < options.min_spread_px) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "reference stars are coincident (weighted spread below min_spread_px " +
                          std::to_string(options.min_spread_px) +
                          " px): rotation and scale cannot be measured");
  }

  // Fit, clip the stars far beyond the robust scatter, refit.
  Similarity sim;
  std::vector<double> r2(n);
  for (int iteration = 0;; ++iteration) {
    sim = fit_similarity(ref, meas, w, used, options);
    std::vector<double> used_r2;
    for (std::size_t i = 0; i < n; ++i) {
      r2[i] = std::norm(meas[i] - (sim.a * ref[i] + sim.t));
      if (used[i]) used_r2.push_back(r2[i]);
    }
    if (iteration >= options.max_clip_iterations) break;
    auto mid = used_r2.begin() + used_r2.size() / 2;
    std::nth_element(used_r2.begin(), mid, used_r2.end());
    // Per-axis sigma of a 2-D Gaussian: median |r|^2 = 2 ln 2 sigma^2.
    const double sigma = std::sqrt(*mid / std::log(4.0));
    const double limit = options.clip_sigma * std::max(sigma, options.min_clip_scale_px);
    // Every star is judged against the current fit, so one rejected while outliers still pulled
    // the fit comes back once they are gone.
    std::vector<bool> next(n);
    int kept = 0;
    for (std::size_t i = 0; i < n; ++i) {
      next[i] = r2[i] <= limit * limit;
      kept += next[i] ? 1 : 0;
    }
    if (next == used || kept < options.min_stars) break;
    if (needs_spread && std::sqrt(weighted_spread2(ref, w, next)) < options.min_spread_px) break;
    used = std::move(next);
  }

  GuideSolution out;
  out.translation_x_px = sim.t.real();
  out.translation_z_px = sim.t.imag();
  out.rotation = core::Angle::from_rad(std::arg(sim.a));
  out.scale = std::abs(sim.a);
  double sw = 0.0, swr2 = 0.0;
  out.residuals.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Complex r = meas[i] - (sim.a * ref[i] + sim.t);
    out.residuals[i] = {r.real(), r.imag(), !used[i]};
    if (used[i]) {
      ++out.n_used;
      sw += w[i];
      swr2 += w[i] * std::norm(r);
    } else {
      ++out.n_rejected;
    }
  }
  out.rms_px = std::sqrt(swr2 / sw);
  out.rms_arcsec = out.rms_px * reference_wcs.scale_arcsec_per_px();

  // The sky now at the guide pixel is what the reference put at T^-1(g) = g - t / a.
  const Complex source = g - sim.t / sim.a;
  auto measured = reference_wcs.pixel_to_sky(source.real(), source.imag());
  if (!measured) return tl::unexpected(measured.error());
  auto reference = reference_wcs.pixel_to_sky(guide_x_ff, guide_z_ff);
  if (!reference) return tl::unexpected(reference.error());
  out.measured_pointing = *measured;
  out.reference_pointing = *reference;
  const auto xi_eta = standard_coordinates(*reference, *measured);
  out.ra_error_arcsec = xi_eta[0] * kRadToArcsec;
  out.dec_error_arcsec = xi_eta[1] * kRadToArcsec;

  // PA of +y at each pointing, east of its own local north: the +y pixel line is a great
  // circle in TAN, so the PA towards the sky one pixel up is its direction there. The measured
  // +y step at g came from (i - t) / a in reference pixels.
  const Complex source_up = g + (Complex(0.0, 1.0) - sim.t) / sim.a;
  auto measured_up = reference_wcs.pixel_to_sky(source_up.real(), source_up.imag());
  auto reference_up = reference_wcs.pixel_to_sky(guide_x_ff, guide_z_ff + 1.0);
  if (!measured_up) return tl::unexpected(measured_up.error());
  if (!reference_up) return tl::unexpected(reference_up.error());
  const core::Angle pa_measured =
      core::position_angle(measured->ra, measured->dec, measured_up->ra, measured_up->dec);
  const core::Angle pa_reference =
      core::position_angle(reference->ra, reference->dec, reference_up->ra, reference_up->dec);
  out.pa_error = (pa_measured - pa_reference).wrap_pm180();
  return out;
}

// ---- paper mode -------------------------------------------------------------------------------

core::Status PaperGuideOptions::validate() const {
  auto bad = [](const std::string& field, double value, const char* rule) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      field + " is " + std::to_string(value) + ", " + rule);
  };
  if (!(std::isfinite(max_flux_change) && max_flux_change > 0)) {
    return bad("max_flux_change", max_flux_change, "must be > 0");
  }
  if (!(std::isfinite(correction_threshold_px) && correction_threshold_px >= 0)) {
    return bad("correction_threshold_px", correction_threshold_px, "must be >= 0");
  }
  if (!(std::isfinite(search_box_px) && search_box_px > 0)) {
    return bad("search_box_px", search_box_px, "must be > 0");
  }
  if (n_stars < 1) return bad("n_stars", n_stars, "must be >= 1");
  return core::ok();
}

std::string PaperGuideStep::brief() const {
  if (!flux_ok) return "rejected: a star's flux changed beyond the limit";
  char buf[128];
  std::snprintf(buf, sizeof buf, "dx=%+.3fpx dy=%+.3fpx |d|=%.3fpx %s", dx_px, dy_px, offset_px,
                correct ? "correct" : "below threshold");
  return buf;
}

core::Result<PaperGuideStep> paper_guide_step(std::span<const GuideStar> registered,
                                              std::span<const GuideStar> current,
                                              const PaperGuideOptions& options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (registered.size() != current.size() || registered.empty()) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "paper guide step needs the same, non-zero number of registered (" +
                          std::to_string(registered.size()) + ") and current (" +
                          std::to_string(current.size()) + ") stars");
  }
  PaperGuideStep step;
  step.flux_ok = true;
  double rx = 0, ry = 0, cx = 0, cy = 0;
  for (std::size_t i = 0; i < registered.size(); ++i) {
    const GuideStar& r = registered[i];
    const GuideStar& c = current[i];
    if (!std::isfinite(r.x_px) || !std::isfinite(r.y_px) || !std::isfinite(c.x_px) ||
        !std::isfinite(c.y_px) || !std::isfinite(c.flux_adu)) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "guide star " + std::to_string(i) + " has a non-finite value");
    }
    if (!(std::isfinite(r.flux_adu) && r.flux_adu > 0.0)) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "registered star " + std::to_string(i) + " has flux " +
                            std::to_string(r.flux_adu) + ", must be > 0");
    }
    const double ratio = c.flux_adu / r.flux_adu;
    step.flux_ratio.push_back(ratio);
    // Paper: "a 30 % criterion" on the flux of the star found in the window.
    if (std::abs(ratio - 1.0) > options.max_flux_change) step.flux_ok = false;
    rx += r.x_px;
    ry += r.y_px;
    cx += c.x_px;
    cy += c.y_px;
  }
  const double k = 1.0 / static_cast<double>(registered.size());
  step.centroid_x_px = cx * k;
  step.centroid_y_px = cy * k;
  step.dx_px = (cx - rx) * k;
  step.dy_px = (cy - ry) * k;
  step.offset_px = std::hypot(step.dx_px, step.dy_px);
  step.correct = step.flux_ok && step.offset_px > options.correction_threshold_px;
  return step;
}

}  // namespace lvmagp::control
