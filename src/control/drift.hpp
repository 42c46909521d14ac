// control/drift.hpp: the unguided drift of a pointing, estimated from measured errors and the
// corrections sent between them (the acquisition leads it to the next exposure, the guide loop
// feeds it forward: a P loop alone trails a linear drift by velocity x frame cycle).
//
// A measurement is the error target - pointing, (east, north) arcsec on the sky, at the middle of
// an exposure; a correction moves the pointing by (east, north) arcsec at once, so it removes
// itself from the error. Between measurements k-1 and k with a correction c sent between them the
// error's velocity is (e_k - (e_{k-1} - c)) / dt; velocity() smooths these exponentially.
// predict(t) is the error expected at t if nothing more is sent. No clock inside: times are
// arguments. Not thread-safe (one per loop). Non-finite input is ignored (the state is kept).
#pragma once

#include <array>
#include <optional>

#include "core/time.hpp"

namespace lvmagp::control {

struct DriftOptions {
  // Weight of the newest velocity in the exponential smoothing, (0, 1]; 1 keeps only the last
  // pair. Default 1.
  double smoothing = 1.0;
  // Pairs of measurements closer than this are not used (their difference is mostly noise), s.
  // Default 0.5.
  double min_interval_s = 0.5;
};

class DriftEstimator {
 public:
  explicit DriftEstimator(DriftOptions options = {}) : options_(options) {}

  // A measured error (target - pointing, east/north arcsec) at the middle of its exposure.
  void measured(core::TimePoint mid, double east_arcsec, double north_arcsec);
  // A correction sent after the last measurement (east/north arcsec the pointing moves).
  void corrected(double east_arcsec, double north_arcsec);
  // The error's velocity, arcsec/s (east, north), once two measurements were far enough apart.
  std::optional<std::array<double, 2>> velocity() const { return velocity_; }
  // The middle of the last measurement's exposure (none after forget_measurement()).
  std::optional<core::TimePoint> last_measured_at() const {
    return last_ ? std::optional<core::TimePoint>(last_->mid) : std::nullopt;
  }
  // The error expected at t: the last measurement, less the corrections since, plus the velocity
  // times the time since (no velocity yet: none). Zero before any measurement.
  std::array<double, 2> predict(core::TimePoint t) const;
  // Sets the velocity (e.g. from an earlier estimate); the next pair smooths from it.
  void set_velocity(std::array<double, 2> v_arcsec_per_s) { velocity_ = v_arcsec_per_s; }
  // Forgets the last measurement (offsets the bookkeeping does not know were sent); keeps the
  // velocity.
  void forget_measurement() { last_.reset(); }

 private:
  struct Last {
    core::TimePoint mid;
    std::array<double, 2> error;
    std::array<double, 2> corrected{0.0, 0.0};
  };
  DriftOptions options_;
  std::optional<Last> last_;
  std::optional<std::array<double, 2>> velocity_;
};

}  // namespace lvmagp::control
