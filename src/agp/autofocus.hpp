// agp/autofocus.hpp: the focus sweep of a telescope unit (Req. 8, paper Sec. 4.1, lvmguider's
// focus.py) and adjust-focus by the temperature model.
//
// autofocus() sweeps the focuser over `steps` (odd) positions guess + (i - steps/2) step_dt, in
// one direction (lowest first, so the stage's lost motion is the same at every step); at each it
// exposes every camera of the unit at once, finds and measures the stars (image/select.hpp: 2-D
// PSF fits, isolated stars) and records the FWHM, arcsec: the robust frame FWHM (default) or the
// paper's mean of the best 3 isolated stars per camera. control/focus_curve.hpp fits the curve.
// A sweep that does not bracket the minimum (no minimum, too few stars, a best point at an end)
// starts a search (autofocus_next_sweep): further sweeps towards falling FWHM, or more stars,
// with larger steps far from focus, until the minimum is bracketed and a fine sweep around it
// fits. It then moves to the best focus. Any failure (clouds, no stars, a bad fit, a device error,
// stop()) moves the focuser back to where it started and says why. Positions in DT, temperatures
// deg C. Waits only through the unit's Executor (the injected clock); never reads the simulator's
// truth. Threads: the unit's executor thread only. Failures: core::Result (kNotConverged for a
// sweep that gave no usable focus, the device's error otherwise, kBusy when the unit is not idle).
#pragma once

#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <asio/awaitable.hpp>

#include "agp/telescope_unit.hpp"
#include "control/focus_curve.hpp"
#include "core/result.hpp"

namespace lvmagp::agp {

enum class FwhmEstimator {
  kFrame,          // robust frame FWHM (25th percentile of the valid stars), error = spread/sqrt n
  kSelectedStars,  // paper: mean of the selected isolated stars (3 per camera), error = std/sqrt n
};

struct AutofocusOptions {
  // Sweep positions, odd, >= 3. Default 7 (lvmguider).
  int steps = 7;
  // Step between positions, DT, > 0. Default 0.2 (lvmguider).
  double step_dt = 0.2;
  // Exposure per step, s, > 0. Default 10 (lvmguider's focus -t).
  double exptime_s = 10.0;
  // Which FWHM is fitted. Default kFrame.
  FwhmEstimator estimator = FwhmEstimator::kFrame;
  // A step measured on fewer valid stars (all cameras together) is not used. Default 3 (paper).
  int min_stars = 3;
  // The curve fit. Default: the hyperbola (it holds over the doubled sweep too), >= 5 points.
  control::FocusFitOptions fit = [] {
    control::FocusFitOptions o;
    o.model = control::FocusCurveModel::kHyperbola;
    o.min_points = 5;
    return o;
  }();
  // The sweep that brackets the minimum after a first sweep that did not: step_dt x this, centred
  // on the best point (moved out by half its reach when that point was an end); 0: no search.
  // Default 2.
  double repeat_step_factor = 2.0;
  // The search when a sweep does not bracket the minimum. With fit.min_points usable FWHMs or
  // more: sweeps from the best point towards falling FWHM, each step (distance to focus on the
  // FWHM line's slope) / 3.5 within [step_dt x repeat_step_factor, max_search_step_dt]. With
  // fewer (far from focus a star is a ring the detector misses, or breaks into sharp fragments):
  // one scan of scan_steps (odd, != steps) at max_search_step_dt around the guess, then a fine
  // sweep where it saw the most stars. At most max_sweeps sweeps in all (>= 1), within the
  // focuser's travel. Defaults 1.0 DT, 11 (a +-5 DT scan), 6.
  double max_search_step_dt = 1.0;
  int scan_steps = 11;
  int max_sweeps = 6;
  // Plate scale when a frame header has neither PIXSCALE (lvmcam) nor SCALE (INDI), arcsec/px;
  // 0 takes the telescope's (core::TelescopeConfig::plate_scale_arcsec_per_px). Default 0.
  double plate_scale_arcsec_per_px = 0.0;

  core::Status validate() const;
};

// One step of a sweep.
struct FocusStep {
  int sweep = 1;             // 1, 2, ... in the order the search made them
  double position_dt = 0.0;  // reported by the focuser after the move
  double fwhm_arcsec = 0.0;  // NaN when no star was measured
  double fwhm_error_arcsec = 0.0;
  int n_stars = 0;  // valid stars, all cameras
  double bench_temperature_degc = 0.0;
  std::vector<std::string> filenames;
  std::vector<std::string> failed_cameras;  // "east: <reason>"
};

struct AutofocusResult {
  double start_dt = 0.0;          // where the focuser was before the sweep
  double initial_guess_dt = 0.0;  // centre of the first sweep
  double best_focus_dt = 0.0;     // fitted minimum (where the focuser was sent)
  double best_focus_error_dt = 0.0;
  double final_dt = 0.0;             // reported after the last move
  double fwhm_at_best_arcsec = 0.0;  // fitted curve at the best focus
  double r_squared = 0.0;
  control::FocusCurveModel model = control::FocusCurveModel::kHyperbola;
  int sweeps = 1;
  double bench_temperature_degc = 0.0;  // at the end (NaN when unknown)
  double seconds = 0.0;                 // clock time of the whole sequence
  std::vector<FocusStep> steps;
  control::FocusFit fit;  // of the last sweep
  std::string brief() const;
};

struct AutofocusRequest {
  // Centre of the sweep, DT; unset: the focuser's current position (the caller passes the
  // temperature model's prediction when it has one).
  std::optional<double> guess_dt;
  AutofocusOptions options;
};

// What the search does after a sweep: stop (the last sweep's fit is the focus, or fail with
// the reason), or sweep again around centre_dt with step_dt.
struct SweepPlan {
  bool stop = false;
  bool failed = false;
  std::string reason;  // failed: why no focus was found
  double centre_dt = 0.0;
  double step_dt = 0.0;
  int steps = 0;      // positions of the next sweep
  bool scan = false;  // the next sweep is the scan around the guess
};

// The plan after sweep number `sweep_no` (its steps `sweep`, their fit `fit`, centred at
// centre_dt with step_dt): done when the fit is good and the best measured point lies inside the
// sweep at the fine steps (step_dt <= options.step_dt x repeat_step_factor); a bracketed coarse
// sweep is refined around its best point; otherwise the search goes on as AutofocusOptions
// describes, clipped to the travel [min_dt, max_dt]. scanned: the scan was made (a sweep of
// scan_steps after it is taken for the scan).
// Pure.
SweepPlan autofocus_next_sweep(std::span<const FocusStep> sweep, const control::FocusFit& fit,
                               const AutofocusOptions& options, int sweep_no, double centre_dt,
                               double step_dt, double guess_dt, double min_dt, double max_dt,
                               bool scanned);

// The sweep. on_step (may be empty) is called after every step (the actor's focus_point).
// The unit is marked kFocusing while it runs.
asio::awaitable<core::Result<AutofocusResult>> autofocus(
    TelescopeUnit& unit, AutofocusRequest request,
    std::function<void(const FocusStep&)> on_step = {});

// Moves the focuser to `target_dt` unless it is within `deadband_dt` (lvmguider 0.01) already;
// the reported position after the move (or the current one). Used by adjust-focus.
asio::awaitable<core::Result<double>> move_focus(TelescopeUnit& unit, double target_dt,
                                                 double deadband_dt = 0.01);

}  // namespace lvmagp::agp
