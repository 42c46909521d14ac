#include "control/focus_curve.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Dense>

namespace lvmagp::control {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One fitted curve over the used points, in u = x - centre.
struct CurveFit {
  bool has_minimum = false;
  bool converged = true;
  Eigen::Vector3d params = Eigen::Vector3d::Zero();      // quadratic c0..c2, or hyperbola a, x0u, b
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // formal, unscaled
  double min_u = kNaN, min_u_var = kNaN, fwhm_at_min = kNaN;
  std::string why;
};

struct Data {
  std::vector<double> u, y, sigma;
  std::vector<bool> used;
};

// Weighted least squares of y on [1, u, u^2] with per-point sigma; false if singular.
bool quadratic_lsq(const std::vector<double>& u, const std::vector<double>& y,
                   const std::vector<double>& sigma, const std::vector<bool>& used,
                   Eigen::Vector3d& c, Eigen::Matrix3d& cov) {
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (!used[i]) continue;
    const double w = 1.0 / (sigma[i] * sigma[i]);
    const Eigen::Vector3d a(1.0, u[i], u[i] * u[i]);
    normal += w * a * a.transpose();
    rhs += w * a * y[i];
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(normal);
  if (!lu.isInvertible()) return false;
  c = lu.solve(rhs);
  cov = lu.inverse();
  return c.allFinite();
}

CurveFit fit_quadratic(const Data& d) {
  CurveFit f;
  if (!quadratic_lsq(d.u, d.y, d.sigma, d.used, f.params, f.covariance)) {
    f.converged = false;
    f.why = "singular quadratic fit (positions not distinct)";
    return f;
  }
  const double c1 = f.params[1], c2 = f.params[2];
  if (!(c2 > 0.0)) {
    f.why = "fitted parabola has no minimum (curvature <= 0)";
    return f;
  }
  f.has_minimum = true;
  f.min_u = -c1 / (2.0 * c2);
  // Gradient of -c1 / (2 c2) with respect to (c0, c1, c2).
  const Eigen::Vector3d g(0.0, -1.0 / (2.0 * c2), c1 / (2.0 * c2 * c2));
  f.min_u_var = g.dot(f.covariance * g);
  f.fwhm_at_min = f.params[0] + c1 * f.min_u + c2 * f.min_u * f.min_u;
  return f;
}

double hyperbola(const Eigen::Vector3d& p, double u) {
  const double q = (u - p[1]) / p[2];
  return p[0] * std::sqrt(1.0 + q * q);
}

CurveFit fit_hyperbola(const Data& d, int max_iterations) {
  CurveFit f;
  // Start: FWHM^2 = a^2 + C (u - x0)^2 is a quadratic in u; sigma(FWHM^2) = 2 FWHM sigma.
  std::vector<double> y2(d.y.size()), s2(d.y.size());
  for (std::size_t i = 0; i < d.y.size(); ++i) {
    y2[i] = d.y[i] * d.y[i];
    s2[i] = 2.0 * d.y[i] * d.sigma[i];
  }
  Eigen::Vector3d q;
  Eigen::Matrix3d unused;
  if (!quadratic_lsq(d.u, y2, s2, d.used, q, unused)) {
    f.converged = false;
    f.why = "singular hyperbola start (positions not distinct)";
    return f;
  }
  if (!(q[2] > 0.0)) {
    f.why = "fitted hyperbola has no minimum (FWHM^2 curvature <= 0)";
    return f;
  }
  const double x0 = -q[1] / (2.0 * q[2]);
  const double a2 = q[0] - q[2] * x0 * x0;
  if (!(a2 > 0.0)) {
    f.why = "hyperbola start has no positive minimum FWHM";
    return f;
  }
  Eigen::Vector3d p(std::sqrt(a2), x0, std::sqrt(a2 / q[2]));

  // Levenberg-Marquardt on the FWHM residuals.
  auto cost_of = [&](const Eigen::Vector3d& pp) {
    double c = 0.0;
    for (std::size_t i = 0; i < d.u.size(); ++i) {
      if (!d.used[i]) continue;
      const double r = (d.y[i] - hyperbola(pp, d.u[i])) / d.sigma[i];
      c += r * r;
    }
    return c;
  };
  auto normal_of = [&](const Eigen::Vector3d& pp, Eigen::Matrix3d& jtj, Eigen::Vector3d& jtr) {
    jtj.setZero();
    jtr.setZero();
    for (std::size_t i = 0; i < d.u.size(); ++i) {
      if (!d.used[i]) continue;
      const double qq = (d.u[i] - pp[1]) / pp[2];
      const double h = std::sqrt(1.0 + qq * qq);
      const Eigen::Vector3d grad(h, -pp[0] * qq / (h * pp[2]), -pp[0] * qq * qq / (h * pp[2]));
      const Eigen::Vector3d j = grad / d.sigma[i];
      const double r = (d.y[i] - pp[0] * h) / d.sigma[i];
      jtj += j * j.transpose();
      jtr += j * r;
    }
  };
  double lambda = 1e-3;
  double cost = cost_of(p);
  Eigen::Matrix3d jtj;
  Eigen::Vector3d jtr;
  bool converged = false;
  for (int it = 0; it < max_iterations && !converged; ++it) {
    normal_of(p, jtj, jtr);
    bool improved = false;
    for (int tries = 0; tries < 20; ++tries) {
      Eigen::Matrix3d damped = jtj;
      damped.diagonal() *= (1.0 + lambda);
      const Eigen::Vector3d step = damped.ldlt().solve(jtr);
      Eigen::Vector3d next = p + step;
      next[2] = std::abs(next[2]);
      if (!next.allFinite() || next[0] <= 0.0 || next[2] <= 0.0) {
        lambda *= 10.0;
        continue;
      }
      const double next_cost = cost_of(next);
      if (next_cost <= cost) {
        const bool tiny = step.cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + p.cwiseAbs().maxCoeff()) ||
                          cost - next_cost <= 1e-14 * (1.0 + cost);
        p = next;
        cost = next_cost;
        lambda = std::max(1e-12, lambda / 10.0);
        improved = true;
        converged = tiny;
        break;
      }
      lambda *= 10.0;
    }
    if (!improved) converged = true;  // no downhill step left: at the minimum within precision
  }
  if (!converged) {
    f.converged = false;
    f.why = "hyperbola fit did not converge in " + std::to_string(max_iterations) + " iterations";
    return f;
  }
  normal_of(p, jtj, jtr);
  Eigen::FullPivLU<Eigen::Matrix3d> lu(jtj);
  if (!lu.isInvertible()) {
    f.converged = false;
    f.why = "hyperbola fit is degenerate (singular normal matrix)";
    return f;
  }
  f.params = p;
  f.covariance = lu.inverse();
  f.has_minimum = true;
  f.min_u = p[1];
  f.min_u_var = f.covariance(1, 1);
  f.fwhm_at_min = p[0];
  return f;
}

double evaluate_fit(FocusCurveModel model, const Eigen::Vector3d& p, double u) {
  if (model == FocusCurveModel::kQuadratic) return p[0] + p[1] * u + p[2] * u * u;
  return hyperbola(p, u);
}

// d(FWHM)/d(params) at u.
Eigen::Vector3d model_gradient(FocusCurveModel model, const Eigen::Vector3d& p, double u) {
  if (model == FocusCurveModel::kQuadratic) return {1.0, u, u * u};
  const double q = (u - p[1]) / p[2];
  const double h = std::sqrt(1.0 + q * q);
  return {h, -p[0] * q / (h * p[2]), -p[0] * q * q / (h * p[2])};
}

CurveFit fit_curve(FocusCurveModel model, const Data& d, int max_iterations) {
  return model == FocusCurveModel::kQuadratic ? fit_quadratic(d) : fit_hyperbola(d, max_iterations);
}

}  // namespace

std::string_view to_string(FocusVerdict verdict) {
  switch (verdict) {
    case FocusVerdict::kOk:
      return "ok";
    case FocusVerdict::kOutsideSweep:
      return "outside_sweep";
    case FocusVerdict::kTooFewPoints:
      return "too_few_points";
    case FocusVerdict::kBadFit:
      return "bad_fit";
  }
  return "unknown";
}

core::Status FocusFitOptions::validate() const {
  auto bad = [](const std::string& field, double value, const char* rule) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      field + " is " + std::to_string(value) + ", " + rule);
  };
  if (min_points < 3) return bad("min_points", min_points, "must be >= 3 (3 curve parameters)");
  if (min_stars < 0) return bad("min_stars", min_stars, "must be >= 0");
  if (!(std::isfinite(clip_sigma) && clip_sigma > 0))
    return bad("clip_sigma", clip_sigma, "must be > 0");
  if (max_clip_iterations < 0)
    return bad("max_clip_iterations", max_clip_iterations, "must be >= 0");
  if (!(min_r_squared <= 1.0)) return bad("min_r_squared", min_r_squared, "must be <= 1");
  if (!(std::isfinite(min_error_arcsec) && min_error_arcsec > 0)) {
    return bad("min_error_arcsec", min_error_arcsec, "must be > 0");
  }
  if (!(std::isfinite(outside_margin_fraction) && outside_margin_fraction >= 0)) {
    return bad("outside_margin_fraction", outside_margin_fraction, "must be >= 0");
  }
  if (max_iterations < 1) return bad("max_iterations", max_iterations, "must be >= 1");
  return core::ok();
}

double FocusFit::evaluate(double position_dt) const {
  const Eigen::Vector3d p(c[0], model == FocusCurveModel::kQuadratic ? c[1] : c[1] - centre_dt,
                          c[2]);
  return evaluate_fit(model, p, position_dt - centre_dt);
}

std::string FocusFit::brief() const {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s best=%.2f+-%.2fDT fwhm=%.3f\" R2=%.3f n=%d/%zu %s%s%s",
                std::string(to_string(verdict)).c_str(), best_position_dt, best_position_error_dt,
                fwhm_at_best_arcsec, r_squared, n_used, used.size(),
                model == FocusCurveModel::kQuadratic ? "quadratic" : "hyperbola",
                message.empty() ? "" : ": ", message.c_str());
  return buf;
}

core::Result<FocusFit> fit_focus_curve(std::span<const FocusPoint> points,
                                       const FocusFitOptions& options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  FocusFit out;
  out.model = options.model;
  out.used.assign(points.size(), false);
  out.best_position_dt = out.best_position_error_dt = out.fwhm_at_best_arcsec = kNaN;

  // Usable points: enough stars and a positive FWHM.
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const FocusPoint& p = points[i];
    if (p.n_stars < options.min_stars) continue;
    if (!std::isfinite(p.position_dt) || !std::isfinite(p.fwhm_arcsec) ||
        !std::isfinite(p.fwhm_error_arcsec)) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "focus point " + std::to_string(i) + " has a non-finite value");
    }
    if (p.fwhm_arcsec <= 0.0) continue;
    index.push_back(i);
  }
  if (index.empty()) {
    out.message = "no usable points (no stars measured)";
    return out;
  }
  Data d;
  double sum = 0.0;
  out.sweep_min_dt = out.sweep_max_dt = points[index[0]].position_dt;
  for (std::size_t i : index) {
    sum += points[i].position_dt;
    out.sweep_min_dt = std::min(out.sweep_min_dt, points[i].position_dt);
    out.sweep_max_dt = std::max(out.sweep_max_dt, points[i].position_dt);
  }
  out.centre_dt = sum / static_cast<double>(index.size());
  for (std::size_t i : index) {
    d.u.push_back(points[i].position_dt - out.centre_dt);
    d.y.push_back(points[i].fwhm_arcsec);
    d.sigma.push_back(std::max(points[i].fwhm_error_arcsec, options.min_error_arcsec));
  }
  d.used.assign(index.size(), true);
  const int n_usable = static_cast<int>(index.size());
  if (n_usable < options.min_points) {
    out.message =
        std::to_string(n_usable) + " usable points, need " + std::to_string(options.min_points);
    return out;
  }

  // Fit; clip the worst point while its deleted residual (against the fit without it, so an
  // outlier cannot hide by pulling the curve) is beyond clip_sigma of its error combined with the
  // prediction's, both scaled by max(1, reduced chi^2 of that fit).
  CurveFit fit;
  int n_used = n_usable;
  for (int round = 0;; ++round) {
    fit = fit_curve(options.model, d, options.max_iterations);
    if (!fit.converged || round >= options.max_clip_iterations || n_used - 1 < options.min_points) {
      break;
    }
    std::size_t worst = 0;
    double worst_z = -1.0;
    for (std::size_t i = 0; i < d.u.size(); ++i) {
      if (!d.used[i]) continue;
      Data without = d;
      without.used[i] = false;
      const CurveFit loo = fit_curve(options.model, without, options.max_iterations);
      if (!loo.converged) continue;
      double chi2 = 0.0;
      for (std::size_t k = 0; k < d.u.size(); ++k) {
        if (!without.used[k]) continue;
        const double r = (d.y[k] - evaluate_fit(options.model, loo.params, d.u[k])) / d.sigma[k];
        chi2 += r * r;
      }
      const int loo_dof = n_used - 1 - 3;
      const double scale = loo_dof > 0 ? std::max(1.0, chi2 / loo_dof) : 1.0;
      const Eigen::Vector3d g = model_gradient(options.model, loo.params, d.u[i]);
      const double var = (d.sigma[i] * d.sigma[i] + g.dot(loo.covariance * g)) * scale;
      const double zi =
          std::abs(d.y[i] - evaluate_fit(options.model, loo.params, d.u[i])) / std::sqrt(var);
      if (zi > worst_z) {
        worst_z = zi;
        worst = i;
      }
    }
    if (worst_z <= options.clip_sigma) break;
    d.used[worst] = false;
    --n_used;
  }

  // Statistics over the used points.
  double sw = 0.0, swy = 0.0, ss_res = 0.0, sq = 0.0;
  for (std::size_t i = 0; i < d.u.size(); ++i) {
    if (!d.used[i]) continue;
    const double w = 1.0 / (d.sigma[i] * d.sigma[i]);
    sw += w;
    swy += w * d.y[i];
  }
  const double ybar = swy / sw;
  double ss_tot = 0.0;
  for (std::size_t i = 0; i < d.u.size(); ++i) {
    if (!d.used[i]) continue;
    out.used[index[i]] = true;
    const double w = 1.0 / (d.sigma[i] * d.sigma[i]);
    const double r = d.y[i] - evaluate_fit(options.model, fit.params, d.u[i]);
    ss_res += w * r * r;
    sq += r * r;
    ss_tot += w * (d.y[i] - ybar) * (d.y[i] - ybar);
  }
  out.n_used = n_used;
  const int dof = n_used - 3;
  out.chi2_reduced = dof > 0 ? ss_res / dof : 0.0;
  out.rms_arcsec = std::sqrt(sq / n_used);
  out.r_squared = ss_tot > 0.0 ? 1.0 - ss_res / ss_tot : 0.0;
  out.c[0] = fit.params[0];
  out.c[1] =
      options.model == FocusCurveModel::kQuadratic ? fit.params[1] : fit.params[1] + out.centre_dt;
  out.c[2] = fit.params[2];

  if (!fit.converged) {
    out.verdict = FocusVerdict::kBadFit;
    out.message = fit.why;
    return out;
  }
  if (!fit.has_minimum) {
    // A monotonic sweep: the minimum lies beyond its lower-FWHM end.
    const double y_lo = evaluate_fit(options.model, fit.params, out.sweep_min_dt - out.centre_dt);
    const double y_hi = evaluate_fit(options.model, fit.params, out.sweep_max_dt - out.centre_dt);
    out.verdict = FocusVerdict::kBadFit;
    out.message = fit.why;
    if (out.r_squared >= options.min_r_squared && std::isfinite(y_lo) && std::isfinite(y_hi)) {
      out.verdict = FocusVerdict::kOutsideSweep;
      out.extend_direction = y_lo < y_hi ? -1 : +1;
      out.message += "; FWHM falls towards the " +
                     std::string(out.extend_direction < 0 ? "lower" : "higher") + " end";
    }
    return out;
  }
  const double scale = dof > 0 ? out.chi2_reduced : 1.0;
  out.best_position_dt = fit.min_u + out.centre_dt;
  out.best_position_error_dt = std::sqrt(std::max(0.0, fit.min_u_var * scale));
  out.fwhm_at_best_arcsec = fit.fwhm_at_min;
  if (out.r_squared < options.min_r_squared) {
    out.verdict = FocusVerdict::kBadFit;
    out.message = "R^2 " + std::to_string(out.r_squared) + " below min_r_squared " +
                  std::to_string(options.min_r_squared);
    return out;
  }
  const double margin = options.outside_margin_fraction * (out.sweep_max_dt - out.sweep_min_dt);
  if (out.best_position_dt < out.sweep_min_dt - margin) {
    out.verdict = FocusVerdict::kOutsideSweep;
    out.extend_direction = -1;
    out.message = "minimum below the sweep";
  } else if (out.best_position_dt > out.sweep_max_dt + margin) {
    out.verdict = FocusVerdict::kOutsideSweep;
    out.extend_direction = +1;
    out.message = "minimum above the sweep";
  } else {
    out.verdict = FocusVerdict::kOk;
  }
  return out;
}

}  // namespace lvmagp::control
