// agp/pointing_run.hpp: a pointing run (Req. 11): the mount's pointing model from the sky.
//
// pointing_run() clears the mount's model, then visits `stars` targets spread over the reachable
// sky (a golden-angle spiral in azimuth, altitudes min..max; a target beyond an axis limit is
// skipped and the next one taken): slew, derotate, settle, expose every camera, solve the field
// at the reference pixel (the IFU centre), and add the solved place to the mount's model
// (Mount::model_add_point, lvmpwi's modelAddPoint: the mount fits and applies it, as PWI4 does).
// It fits the same points itself (control/pointing_model.hpp) for the report: each term with its
// uncertainty, the rms before and after. Then it visits `validation` fresh targets (another phase
// of the spiral) with the model in use and measures the blind pointing: target - solved. A point
// whose frames do not solve is dropped and counted; fewer than 4 solved points, or points that do
// not span the sky, fail the run (the mount keeps the points it has). Units: arcsec on the sky, deg
// for angles. Threads: the unit's executor. Failures: core::Result (kUnavailable for a mount
// without a model, kInvalidArgument for a bad request).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <asio/awaitable.hpp>

#include "actor/json.hpp"
#include "agp/telescope_unit.hpp"
#include "control/pointing_model.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/site.hpp"
#include "core/time.hpp"
#include "devices/mount.hpp"

namespace lvmagp::agp {

struct PointingRunRequest {
  int stars = 30;          // model points wanted, >= 4
  int validation = 20;     // fresh targets measured with the model, >= 0
  double exptime_s = 5.0;  // > 0
  // The targets' observed altitudes, deg: 20 <= min < max <= 85 (the pole of the siderostat's
  // polar axis, its singular point, is on the north horizon).
  double min_altitude_deg = 30.0;
  double max_altitude_deg = 80.0;
  // Where on the spiral the points start, deg of azimuth (another value: other targets).
  double phase_deg = 0.0;
  // The targets' ICRS places are fixed when the run starts, each for the time it is expected to
  // be visited: the start + its index x this, s (a slew, settle and exposure). Default 40.
  double seconds_per_target = 40.0;
  // Explicit targets (ICRS), tried in order until enough solve; empty: pointing_targets() at
  // the start. A caller that must know the sky beforehand (a catalog extract) passes them.
  std::vector<core::SkyPosition> model_targets, validation_targets;
  core::Status validate() const;
};

// One visited target.
struct PointingVisit {
  core::TimePoint time{};
  core::SkyPosition target;  // ICRS commanded
  bool solved = false;       // the field solved (else `reason`)
  std::string reason;
  core::SkyPosition solved_position;        // ICRS at the reference pixel
  double axis0_deg = 0.0, axis1_deg = 0.0;  // mechanical, as the mount reported them
  double altitude_deg = 0.0, azimuth_deg = 0.0;
  double error_arcsec = 0.0;  // |target - solved| on the sky
  // The frames' bench temperature (lvmcam's BENTEMPI), deg C; NaN when no frame had one.
  double temperature_degc = std::nan("");
};

struct PointingRunResult {
  std::vector<PointingVisit> points;        // the model's, solved or not
  std::vector<PointingVisit> validation;    // with the model in use
  int skipped = 0;                          // targets the mount refused (axis limits)
  control::PointingFit fit;                 // our fit of the solved points
  devices::PointingModelState mount_model;  // the mount's after the points
  double rms_before_arcsec = 0.0;           // blind, over the solved points (no model)
  double rms_after_arcsec = 0.0;            // the fit's residuals
  double validation_rms_arcsec = 0.0;       // over the solved validation targets
  double validation_p95_arcsec = 0.0;
  double seconds = 0.0;  // clock time of the run
};

asio::awaitable<core::Result<PointingRunResult>> pointing_run(TelescopeUnit& unit,
                                                              PointingRunRequest request);

// The run as the guider's `pointing_model` keyword (and `lvmagp pointing --json`): {"telescope",
// "stars" (solved model points), "terms": {name: arcsec} (the terms used), "sigmas": {name:
// arcsec}, "dropped": [names], "rms_before_arcsec", "rms_after_arcsec", "sigma_arcsec",
// "validation_rms_arcsec", "validation_p95_arcsec" (null without validation), "validated",
// "skipped", "unsolved", "mount_model": {lvmpwi's model keyword}, "reference_temperature_degc"
// (the thermal terms' zero, null without temperatures), "seconds", "points": [[time ISO, target
// RA, Dec, solved RA, Dec (deg), axis0, axis1 (deg), error, the fit's residual (arcsec),
// temperature (deg C, null when unknown)], ...] (model points that solved)}.
actor::Json pointing_run_json(const std::string& telescope, const PointingRunResult& r);

// The i-th target of the spiral (observed azimuth, altitude, deg): pure, for tests and the CLI.
std::pair<double, double> pointing_target_altaz(const PointingRunRequest& r, int i);

// The spiral's targets from `start` as ICRS (the model's, then the validation's at another phase
// between them), twice as many as wanted plus 10 each: spares for the refused and the unsolved.
struct PointingTargets {
  std::vector<core::SkyPosition> model, validation;
};
core::Result<PointingTargets> pointing_targets(const PointingRunRequest& r, const core::Site& site,
                                               core::TimePoint start);

}  // namespace lvmagp::agp
