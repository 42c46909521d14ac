#include "control/drift.hpp"

#include <chrono>
#include <cmath>

namespace lvmagp::control {

void DriftEstimator::measured(core::TimePoint mid, double east_arcsec, double north_arcsec) {
  if (!std::isfinite(east_arcsec) || !std::isfinite(north_arcsec)) return;
  if (last_) {
    const double dt = std::chrono::duration<double>(mid - last_->mid).count();
    if (dt > options_.min_interval_s) {
      const std::array<double, 2> v{(east_arcsec - (last_->error[0] - last_->corrected[0])) / dt,
                                    (north_arcsec - (last_->error[1] - last_->corrected[1])) / dt};
      if (!velocity_) {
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

}  // namespace lvmagp::control
