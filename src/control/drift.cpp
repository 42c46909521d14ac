#include "control/drift.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include <Eigen/Dense>

namespace lvmagp::control {

void DriftEstimator::measured(core::TimePoint mid, double east_arcsec, double north_arcsec) {
  if (!std::isfinite(east_arcsec) || !std::isfinite(north_arcsec)) return;
  if (last_) {
    const double dt = std::chrono::duration<double>(mid - last_->mid).count();
    if (dt > options_.min_interval_s) {
      const std::array<double, 2> v{(east_arcsec - (last_->error[0] - last_->corrected[0])) / dt,
                                    (north_arcsec - (last_->error[1] - last_->corrected[1])) / dt};
      if (!velocity_ || last_->replaces_velocity) {
        velocity_ = v;
      } else {
        for (int k = 0; k < 2; ++k)
          (*velocity_)[k] += options_.smoothing * (v[k] - (*velocity_)[k]);
      }
    }
  }
  last_ = Last{mid, {east_arcsec, north_arcsec}};
}

void DriftEstimator::corrected(double east_arcsec, double north_arcsec) {
  if (!last_ || !std::isfinite(east_arcsec) || !std::isfinite(north_arcsec)) return;
  last_->corrected[0] += east_arcsec;
  last_->corrected[1] += north_arcsec;
  if (east_arcsec != 0.0 || north_arcsec != 0.0) last_->replaces_velocity = false;
}

void DriftEstimator::anchor(core::TimePoint mid, std::array<double, 2> error,
                            std::array<double, 2> corrected) {
  for (double x : {error[0], error[1], corrected[0], corrected[1]})
    if (!std::isfinite(x)) return;
  last_ = Last{mid, error, corrected, true, corrected[0] == 0.0 && corrected[1] == 0.0};
}

std::array<double, 2> DriftEstimator::predict(core::TimePoint t) const {
  if (!last_) return {0.0, 0.0};
  const double dt = std::chrono::duration<double>(t - last_->mid).count();
  std::array<double, 2> e{last_->error[0] - last_->corrected[0],
                          last_->error[1] - last_->corrected[1]};
  if (velocity_)
    for (int k = 0; k < 2; ++k) e[k] += (*velocity_)[k] * dt;
  return e;
}

core::Status DriftFitOptions::validate() const {
  auto bad = [](const char* field, double value, const char* rule) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      std::string(field) + " is " + std::to_string(value) + ", " + rule);
  };
  if (!(std::isfinite(measurement_noise_arcsec) && measurement_noise_arcsec > 0))
    return bad("measurement_noise_arcsec", measurement_noise_arcsec, "must be > 0");
  if (!(std::isfinite(offset_accuracy) && offset_accuracy >= 0))
    return bad("offset_accuracy", offset_accuracy, "must be >= 0");
  if (!(std::isfinite(offset_floor_arcsec) && offset_floor_arcsec > 0))
    return bad("offset_floor_arcsec", offset_floor_arcsec, "must be > 0");
  if (!(std::isfinite(velocity_prior_arcsec_per_s) && velocity_prior_arcsec_per_s > 0))
    return bad("velocity_prior_arcsec_per_s", velocity_prior_arcsec_per_s, "must be > 0");
  if (!(std::isfinite(acceleration_prior_arcsec_per_s2) && acceleration_prior_arcsec_per_s2 > 0))
    return bad("acceleration_prior_arcsec_per_s2", acceleration_prior_arcsec_per_s2, "must be > 0");
  return core::ok();
}

void DriftFit::measured(core::TimePoint mid, double east_arcsec, double north_arcsec) {
  if (!std::isfinite(east_arcsec) || !std::isfinite(north_arcsec)) return;
  if (!t0_) t0_ = mid;
  measured_.push_back({std::chrono::duration<double>(mid - *t0_).count(),
                       {east_arcsec, north_arcsec},
                       static_cast<int>(corrections_.size())});
}

void DriftFit::corrected(double east_arcsec, double north_arcsec) {
  if (measured_.empty() || !std::isfinite(east_arcsec) || !std::isfinite(north_arcsec)) return;
  corrections_.push_back({east_arcsec, north_arcsec});
}

// Unknowns per axis: a, v, alpha (at the last measurement's time t_l) and each correction's
// executed size J_k. Rows: the measurements (e_i = a + v u + alpha u^2 / 2 - sum_{k < n_i} J_k,
// u = t_i - t_l, rms measurement_noise) and the priors (J_k = c_k, rms offset_accuracy |c_k| +
// floor; v = 0 and alpha = 0, rms their priors). Both axes share the design.
DriftFit::Solution DriftFit::solve() const {
  const int nk = static_cast<int>(corrections_.size());
  const int np = 3 + nk;
  const int nr = static_cast<int>(measured_.size()) + nk + 2;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(nr, np);
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(nr, 2);
  int r = 0;
  const double wm = 1.0 / options_.measurement_noise_arcsec;
  const double t_last = measured_.back().t_s;
  for (const auto& m : measured_) {
    const double u = m.t_s - t_last;
    a(r, 0) = wm;
    a(r, 1) = wm * u;
    a(r, 2) = wm * 0.5 * u * u;
    for (int k = 0; k < m.corrections_before; ++k) a(r, 3 + k) = -wm;
    b(r, 0) = wm * m.error[0];
    b(r, 1) = wm * m.error[1];
    ++r;
  }
  for (int k = 0; k < nk; ++k) {
    const auto& c = corrections_[k];
    const double w =
        1.0 / (options_.offset_accuracy * std::hypot(c[0], c[1]) + options_.offset_floor_arcsec);
    a(r, 3 + k) = w;
    b(r, 0) = w * c[0];
    b(r, 1) = w * c[1];
    ++r;
  }
  a(r++, 1) = 1.0 / options_.velocity_prior_arcsec_per_s;
  a(r, 2) = 1.0 / options_.acceleration_prior_arcsec_per_s2;
  const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(b);
  Solution s{};
  s.t_last_s = t_last;
  for (int i = 0; i < 2; ++i) {
    s.a[i] = x(0, i);
    s.v[i] = x(1, i);
    s.alpha[i] = x(2, i);
  }
  for (int k = 0; k < nk; ++k) s.executed.push_back({x(3 + k, 0), x(3 + k, 1)});
  return s;
}

std::optional<std::array<double, 2>> DriftFit::velocity() const {
  if (!options_.validate()) return std::nullopt;
  double lo = 0.0, hi = 0.0;
  for (const auto& m : measured_) {
    lo = std::min(lo, m.t_s);
    hi = std::max(hi, m.t_s);
  }
  if (hi - lo < 0.5) return std::nullopt;
  const Solution s = solve();
  return std::array<double, 2>{s.v[0], s.v[1]};
}

std::array<double, 2> DriftFit::predict(core::TimePoint t) const {
  if (!t0_ || !options_.validate()) return {0.0, 0.0};
  const Solution s = solve();
  const double u = std::chrono::duration<double>(t - *t0_).count() - s.t_last_s;
  std::array<double, 2> e{};
  for (int i = 0; i < 2; ++i) e[i] = s.a[i] + s.v[i] * u + 0.5 * s.alpha[i] * u * u;
  for (const auto& j : s.executed)
    for (int i = 0; i < 2; ++i) e[i] -= j[i];
  return e;
}

}  // namespace lvmagp::control
