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
//
// DriftFit is the batch form for a short sequence (an acquisition): a weighted least-squares
// curve e(t) = a + v t + alpha t^2 / 2 through every measurement, each correction's executed size
// an unknown with its commanded size as prior, alpha with a prior of the periodic error's size. A
// correction is executed only to the mount's offset accuracy (~0.1 % of a 5' first offset is
// 0.3"), so a velocity taken across it carries that error over the time between the exposures;
// two exposures at one pointing give a velocity free of it. A straight line through half a minute
// of a drift that accelerates (2" of periodic error over 300 s: 9e-4"/s^2) trails the velocity
// at its end by 0.01"/s, 0.08" at the next exposure.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "core/result.hpp"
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
  // Starts from another estimate's last measurement (an acquisition's), with the corrections
  // sent after it. When none were, the next pair is two exposures at one pointing, free of any
  // correction's execution error, and its velocity replaces the set one instead of being
  // smoothed into it (the set velocity may have been taken across a long offset). Non-finite
  // input is ignored.
  void anchor(core::TimePoint mid, std::array<double, 2> error, std::array<double, 2> corrected);
  // Whether the last measurement is such an anchor (no measurement of this estimate's own yet).
  bool anchored() const { return last_ && last_->anchored; }

 private:
  struct Last {
    core::TimePoint mid;
    std::array<double, 2> error;
    std::array<double, 2> corrected{0.0, 0.0};
    bool anchored = false;           // from anchor()
    bool replaces_velocity = false;  // an anchor with no correction after it
  };
  DriftOptions options_;
  std::optional<Last> last_;
  std::optional<std::array<double, 2>> velocity_;
};

struct DriftFitOptions {
  // rms per axis of one measured error about the true mean error over its exposure (wind shake
  // and image motion averaged over the exposure, plus the solve), arcsec. > 0. Default 0.07 (a
  // 5 s exposure in the simulator's wind; calm air gives 0.02-0.03, the solve's own error).
  double measurement_noise_arcsec = 0.07;
  // rms per axis of a correction's execution error: offset_accuracy x its size plus
  // offset_floor_arcsec (the pointing model's local scale and rotation, the servo). Defaults
  // 1e-3 and 0.02". offset_accuracy >= 0, offset_floor_arcsec > 0.
  double offset_accuracy = 1e-3;
  double offset_floor_arcsec = 0.02;
  // Prior rms of the drift velocity, arcsec/s: what one measurement alone predicts with (zero
  // velocity) and a bound when measurements are seconds apart. > 0. Default 1.
  double velocity_prior_arcsec_per_s = 1.0;
  // Prior rms of its acceleration, arcsec/s^2: a periodic error of amplitude A and period P
  // reaches A (2 pi / P)^2 (2", 300 s: 9e-4). > 0; tiny = a straight line. Default 3e-4: with
  // 0.07" per exposure two pairs of exposures hardly tell more, and a freer curve spreads the
  // jitter forward (agp_bench's survey: 1e-3 made calm air 100 % under 0.2" and wind 45 %).
  double acceleration_prior_arcsec_per_s2 = 3e-4;

  core::Status validate() const;
};

class DriftFit {
 public:
  // Options must be valid (validate()); invalid ones give a fit that predicts zero.
  explicit DriftFit(DriftFitOptions options = {}) : options_(options) {}

  // A measured error (target - pointing, east/north arcsec) at the middle of its exposure.
  void measured(core::TimePoint mid, double east_arcsec, double north_arcsec);
  // A correction sent after the last measurement (east/north arcsec the pointing moves).
  void corrected(double east_arcsec, double north_arcsec);
  // The fitted velocity at the last measurement, arcsec/s (east, north), once two measurements
  // are 0.5 s or more apart.
  std::optional<std::array<double, 2>> velocity() const;
  // The error expected at t: the fitted curve less every correction's fitted executed size (its
  // commanded size when no measurement followed it). Zero before any measurement.
  std::array<double, 2> predict(core::TimePoint t) const;
  int measurements() const { return static_cast<int>(measured_.size()); }

 private:
  struct Measurement {
    double t_s;  // since the first measurement
    std::array<double, 2> error;
    int corrections_before;
  };
  // a, v and alpha at the last measurement's time.
  struct Solution {
    double t_last_s;
    double a[2], v[2], alpha[2];
    std::vector<std::array<double, 2>> executed;
  };
  Solution solve() const;

  DriftFitOptions options_;
  std::optional<core::TimePoint> t0_;
  std::vector<Measurement> measured_;
  std::vector<std::array<double, 2>> corrections_;
};

}  // namespace lvmagp::control
