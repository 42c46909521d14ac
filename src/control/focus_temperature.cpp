#include "control/focus_temperature.hpp"

#include <algorithm>
#include <cmath>

namespace lvmagp::control {

namespace {

// Number of temperature clusters (sorted, gaps >= `distinct`) and the span, over used samples.
void temperature_spread(std::span<const FocusTemperatureSample> s, const std::vector<bool>& used,
                        double distinct, int& clusters, double& span) {
  std::vector<double> t;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (used[i]) t.push_back(s[i].temperature_degc);
  }
  std::sort(t.begin(), t.end());
  clusters = t.empty() ? 0 : 1;
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (t[i] - t[i - 1] >= distinct) ++clusters;
  }
  span = t.empty() ? 0.0 : t.back() - t.front();
}

struct Line {
  double offset = 0, slope = 0, var_offset = 0, var_slope = 0, chi2 = 0;
  double tbar = 0, var_mean = 0;  // weighted mean temperature, variance of the focus there
};

Line fit_line(std::span<const FocusTemperatureSample> s, const std::vector<bool>& used,
              const std::vector<double>& sigma) {
  // Weighted least squares about the weighted mean temperature (well conditioned).
  double sw = 0, swt = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!used[i]) continue;
    const double w = 1.0 / (sigma[i] * sigma[i]);
    sw += w;
    swt += w * s[i].temperature_degc;
  }
  const double tbar = swt / sw;
  double stt = 0, sty = 0, sy = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!used[i]) continue;
    const double w = 1.0 / (sigma[i] * sigma[i]);
    const double dt = s[i].temperature_degc - tbar;
    stt += w * dt * dt;
    sty += w * dt * s[i].best_focus_dt;
    sy += w * s[i].best_focus_dt;
  }
  Line l;
  l.slope = sty / stt;
  const double ybar = sy / sw;  // focus at tbar
  l.offset = ybar - l.slope * tbar;
  l.var_slope = 1.0 / stt;
  l.var_offset = 1.0 / sw + tbar * tbar / stt;
  l.tbar = tbar;
  l.var_mean = 1.0 / sw;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!used[i]) continue;
    const double r = (s[i].best_focus_dt - (l.offset + l.slope * s[i].temperature_degc)) / sigma[i];
    l.chi2 += r * r;
  }
  return l;
}

}  // namespace

core::Status FocusTemperatureFitOptions::validate() const {
  auto bad = [](const std::string& field, double value, const char* rule) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      field + " is " + std::to_string(value) + ", " + rule);
  };
  if (!(std::isfinite(distinct_temperature_degc) && distinct_temperature_degc > 0)) {
    return bad("distinct_temperature_degc", distinct_temperature_degc, "must be > 0");
  }
  if (!(std::isfinite(min_span_degc) && min_span_degc >= 0)) {
    return bad("min_span_degc", min_span_degc, "must be >= 0");
  }
  if (!(std::isfinite(clip_sigma) && clip_sigma > 0))
    return bad("clip_sigma", clip_sigma, "must be > 0");
  if (max_clip_iterations < 0)
    return bad("max_clip_iterations", max_clip_iterations, "must be >= 0");
  if (!(std::isfinite(min_error_dt) && min_error_dt > 0)) {
    return bad("min_error_dt", min_error_dt, "must be > 0");
  }
  return core::ok();
}

core::Result<FocusTemperatureFit> refit_focus_temperature(
    std::span<const FocusTemperatureSample> samples, const FocusTemperatureModel& prior,
    const FocusTemperatureFitOptions& options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  if (!std::isfinite(prior.offset_dt) || !std::isfinite(prior.dt_per_degc)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "prior focus model must be finite");
  }
  std::vector<double> sigma;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    if (!std::isfinite(s.temperature_degc) || !std::isfinite(s.best_focus_dt) ||
        !std::isfinite(s.error_dt)) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "focus-temperature sample " + std::to_string(i) + " is not finite");
    }
    sigma.push_back(std::max(s.error_dt, options.min_error_dt));
  }
  FocusTemperatureFit out;
  out.model = prior;
  out.used.assign(samples.size(), true);
  out.n_used = static_cast<int>(samples.size());

  auto enough = [&](const std::vector<bool>& used, std::string* why) {
    int clusters = 0;
    double span = 0;
    temperature_spread(samples, used, options.distinct_temperature_degc, clusters, span);
    if (clusters < 2) {
      if (why) *why = std::to_string(clusters) + " distinct temperature(s), need 2";
      return false;
    }
    if (span < options.min_span_degc) {
      if (why) {
        *why = "temperature span " + std::to_string(span) + " C below min_span_degc " +
               std::to_string(options.min_span_degc);
      }
      return false;
    }
    return true;
  };
  if (!enough(out.used, &out.reason)) {
    out.reason = "kept the prior: " + out.reason;
    return out;
  }

  // Clip the worst deleted residual (against the line fitted without the sample, so an outlier
  // cannot hide by pulling the line), scaled by max(1, that fit's reduced chi^2).
  Line line = fit_line(samples, out.used, sigma);
  for (int round = 0; round < options.max_clip_iterations && out.n_used > 3; ++round) {
    std::size_t worst = 0;
    double worst_z = -1;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (!out.used[i]) continue;
      std::vector<bool> without = out.used;
      without[i] = false;
      if (!enough(without, nullptr)) continue;
      const Line l = fit_line(samples, without, sigma);
      const int dof = out.n_used - 1 - 2;
      const double scale = dof > 0 ? std::max(1.0, l.chi2 / dof) : 1.0;
      const double t = samples[i].temperature_degc;
      // Prediction variance of the line at t: 1 / sum(w) + (t - tbar)^2 / sum(w dt^2).
      const double var =
          (sigma[i] * sigma[i] + l.var_mean + (t - l.tbar) * (t - l.tbar) * l.var_slope) * scale;
      const double zi =
          std::abs(samples[i].best_focus_dt - (l.offset + l.slope * t)) / std::sqrt(var);
      if (zi > worst_z) {
        worst_z = zi;
        worst = i;
      }
    }
    if (worst_z <= options.clip_sigma) break;
    out.used[worst] = false;
    --out.n_used;
    line = fit_line(samples, out.used, sigma);
  }
  out.model = {line.offset, line.slope};
  out.refitted = true;
  const int dof = out.n_used - 2;
  const double scale = dof > 0 ? line.chi2 / dof : 1.0;
  out.offset_error_dt = std::sqrt(line.var_offset * scale);
  out.slope_error_dt_per_degc = std::sqrt(line.var_slope * scale);
  double sq = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!out.used[i]) continue;
    const double r = samples[i].best_focus_dt - out.model.predict_dt(samples[i].temperature_degc);
    sq += r * r;
  }
  out.rms_dt = std::sqrt(sq / out.n_used);
  return out;
}

}  // namespace lvmagp::control
