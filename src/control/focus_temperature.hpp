// control/focus_temperature.hpp: the linear focus-temperature model (paper Sec. 4.1; lvmguider
// focus.model, reference/lvm-software.md §3.4) and its refit from the night's focus results.
//
// focus_dt = offset_dt + dt_per_degc * T, T the bench temperature in deg C. predict_dt() gives
// the position for `adjust-focus` without images. refit_focus_temperature() fits offset and slope
// to (temperature, best focus) results by weighted least squares with iterative clipping; with
// fewer than 2 distinct temperatures (or too small a span) it keeps the prior model and says so.
// Pure values; thread-safe. Non-finite input or invalid options are a core::Error.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "core/result.hpp"

namespace lvmagp::control {

struct FocusTemperatureModel {
  double offset_dt = 0.0;    // focus at 0 deg C, DT
  double dt_per_degc = 0.0;  // DT per deg C

  double predict_dt(double temperature_degc) const {
    return offset_dt + dt_per_degc * temperature_degc;
  }
  // The move from one temperature to another (adjust-focus relative to the last focus).
  double change_dt(double from_degc, double to_degc) const {
    return dt_per_degc * (to_degc - from_degc);
  }
};

struct FocusTemperatureSample {
  double temperature_degc = 0.0;
  double best_focus_dt = 0.0;
  double error_dt = 0.0;  // 1 sigma of the best focus (FocusFit::best_position_error_dt); <= 0:
                          // unknown (the floor below is used)
};

struct FocusTemperatureFitOptions {
  // Samples whose temperatures differ by less than this count as the same temperature, deg C.
  // The refit needs at least 2 distinct temperatures spanning >= min_span_degc. Default 0.1.
  double distinct_temperature_degc = 0.1;
  // Smallest span of the used temperatures for a refit, deg C. Default 0.5 (a smaller span
  // leaves the slope to noise).
  double min_span_degc = 0.5;
  // The worst sample is rejected, one per round, when its deleted residual exceeds clip_sigma
  // x its error (with the line's prediction error, scaled by max(1, reduced chi^2)).
  // Default 3.
  double clip_sigma = 3.0;
  int max_clip_iterations = 3;
  // Error floor, DT. Default 0.01.
  double min_error_dt = 0.01;

  core::Status validate() const;
};

struct FocusTemperatureFit {
  FocusTemperatureModel model;  // refitted, or the prior when refitted is false
  bool refitted = false;
  std::string reason;      // why the prior was kept
  std::vector<bool> used;  // per sample
  int n_used = 0;
  double rms_dt = 0.0;  // residual RMS of the used samples about `model`
  double offset_error_dt = 0.0, slope_error_dt_per_degc = 0.0;  // 1 sigma (scaled by chi^2)
};

core::Result<FocusTemperatureFit> refit_focus_temperature(
    std::span<const FocusTemperatureSample> samples, const FocusTemperatureModel& prior,
    const FocusTemperatureFitOptions& options = {});

}  // namespace lvmagp::control
