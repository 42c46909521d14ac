// control/focus_curve.hpp: the best focus from a focus sweep (paper Sec. 4.1, Req. 8).
//
// Input: sweep points (focuser position in DT, FWHM in arcsec with its 1-sigma error, stars
// measured). A curve is fitted weighted by 1 / error^2: the paper's quadratic FWHM = c0 + c1 x +
// c2 x^2, or the hyperbola FWHM = a sqrt(1 + ((x - x0) / b)^2) (the amateur standard: linear
// wings, so it holds over a wider range), with iterative sigma clipping, an R^2 gate and the
// minimum's position with its 1-sigma uncertainty (covariance scaled by the reduced chi^2). The
// verdict says whether to use it: ok, minimum outside the sweep (and which way to extend), too
// few points, bad fit. Pure; thread-safe. Invalid options or non-finite points are a core::Error;
// a poor sweep is a verdict in the value, never an error.
// Notes:
//   1. Fits are in x - (mean position), so DT offsets of thousands do not cost precision.
//   2. The hyperbola is fitted as a quadratic in FWHM^2 (exact: FWHM^2 = a^2 + (a/b)^2 (x-x0)^2)
//      for a start, then refined by Gauss-Newton/Levenberg-Marquardt on FWHM itself.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "core/result.hpp"

namespace lvmagp::control {

struct FocusPoint {
  double position_dt = 0.0;        // focuser position, DT
  double fwhm_arcsec = 0.0;        // e.g. mean of the selected stars (paper: 3) or frame FWHM
  double fwhm_error_arcsec = 0.0;  // 1 sigma (paper: sample std of the stars); <= 0: unknown
  int n_stars = 0;                 // stars measured; points with fewer than min_stars are unused
};

enum class FocusCurveModel {
  kQuadratic,  // paper Sec. 4.1
  kHyperbola,  // FWHM = a sqrt(1 + ((x - x0) / b)^2)
};

enum class FocusVerdict {
  kOk,            // best_position_dt is inside the sweep and the fit passed the gates
  kOutsideSweep,  // the minimum is beyond the sweep: extend in extend_direction
  kTooFewPoints,  // fewer usable points than min_points (no stars, clouds)
  kBadFit,        // no minimum (curve not concave up), R^2 below the gate, or no convergence
};
std::string_view to_string(FocusVerdict verdict);

struct FocusFitOptions {
  // Curve to fit. Default the paper's quadratic.
  FocusCurveModel model = FocusCurveModel::kQuadratic;
  // Fewest usable points (after clipping). Default 3 (lvmguider; both models have 3 parameters,
  // so 3 points fit exactly and R^2 says nothing: use 5 or more in a sweep).
  int min_points = 3;
  // Points measured on fewer stars are not used. Default 1.
  int min_stars = 1;
  // The worst point is clipped, one per round, when its deleted residual (against the fit
  // without it) exceeds clip_sigma x sqrt(error^2 + prediction variance), both scaled by
  // max(1, that fit's reduced chi^2). Default 3.
  double clip_sigma = 3.0;
  // Clipping rounds. Default 2 (a 7-point sweep loses at most 2 points).
  int max_clip_iterations = 2;
  // Weighted R^2 below this is a bad fit. Default 0.5 (lvmgort rejects R^2 < 0.5).
  double min_r_squared = 0.5;
  // Errors below this (or unknown) are raised to it, arcsec, so that no point gets an infinite
  // weight. Default 0.02.
  double min_error_arcsec = 0.02;
  // A minimum beyond the sweep's outermost positions by more than this fraction of the sweep
  // width is outside the sweep. Default 0 (lvmguider: outside the grid).
  double outside_margin_fraction = 0.0;
  // Hyperbola refinement iterations. Default 50.
  int max_iterations = 50;

  core::Status validate() const;
};

struct FocusFit {
  FocusVerdict verdict = FocusVerdict::kTooFewPoints;
  FocusCurveModel model = FocusCurveModel::kQuadratic;
  // The minimum of the fitted curve and its 1-sigma uncertainty, DT; the fitted FWHM there.
  // NaN when the curve has no minimum (kBadFit, kTooFewPoints).
  double best_position_dt = 0.0;
  double best_position_error_dt = 0.0;
  double fwhm_at_best_arcsec = 0.0;
  // kOutsideSweep: -1 extend to lower positions, +1 to higher; 0 otherwise.
  int extend_direction = 0;
  // Curve parameters. Quadratic: FWHM = c[0] + c[1] u + c[2] u^2 with u = x - centre_dt.
  // Hyperbola: a = c[0] arcsec, x0 = c[1] DT (absolute), b = c[2] DT.
  double c[3] = {0.0, 0.0, 0.0};
  double centre_dt = 0.0;
  double r_squared = 0.0;                         // weighted, over the used points
  double chi2_reduced = 0.0;                      // 0 when there are no degrees of freedom
  double rms_arcsec = 0.0;                        // unweighted RMS of the used points' residuals
  double sweep_min_dt = 0.0, sweep_max_dt = 0.0;  // of the usable input points
  std::vector<bool> used;                         // per input point: in the final fit
  int n_used = 0;
  std::string message;  // why, for kBadFit / kOutsideSweep / kTooFewPoints

  bool ok() const { return verdict == FocusVerdict::kOk; }
  // The fitted FWHM at a position (the quadratic or hyperbola above).
  double evaluate(double position_dt) const;
  // "ok best=4012.3+-0.8DT fwhm=1.62" R2=0.987 n=7/7 quadratic".
  std::string brief() const;
};

core::Result<FocusFit> fit_focus_curve(std::span<const FocusPoint> points,
                                       const FocusFitOptions& options = {});

}  // namespace lvmagp::control
