// agp/acquisition_steps.cpp: the acquisition loop's rules as pure steps (agp/acquisition.hpp).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "actor/executor.hpp"
#include "agp/acquisition.hpp"
#include "astrometry/fit_tan.hpp"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

core::Status AcquisitionOptions::validate() const {
  if (max_unsolved_in_a_row < 1)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquisitionOptions.max_unsolved_in_a_row {} must be >= 1",
                            max_unsolved_in_a_row));
  if (!(max_blind_wait_s > 0))
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("AcquisitionOptions.max_blind_wait_s {} must be > 0", max_blind_wait_s));
  if (!(cloud_star_fraction > 0 && cloud_star_fraction < 1) || !(max_cloud_wait_s > 0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquisitionOptions.cloud_star_fraction {} must be in (0, 1) and "
                            "max_cloud_wait_s {} > 0",
                            cloud_star_fraction, max_cloud_wait_s));
  if (!(offset_settle_s >= 0 && std::isfinite(offset_settle_s)) ||
      !(top_up_min_arcsec >= 0 && std::isfinite(top_up_min_arcsec)))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("AcquisitionOptions.offset_settle_s {} and top_up_min_arcsec {} must "
                            "be finite and >= 0",
                            offset_settle_s, top_up_min_arcsec));
  if (auto s = drift.validate(); !s)
    return fail(ErrorCode::kInvalidArgument, "AcquisitionOptions.drift." + s.error().message);
  if (auto s = learn_pointing.validate(); !s)
    return fail(ErrorCode::kInvalidArgument, "AcquisitionOptions." + s.error().message);
  return core::ok();
}

std::array<double, 2> sky_error_arcsec(core::SkyPosition target, core::SkyPosition pointing) {
  astrometry::TangentPlane tp(pointing.ra.deg(), pointing.dec.deg());
  double xi = 0, eta = 0;
  if (!tp.sky_to_plane(target.ra.deg(), target.dec.deg(), xi, eta)) return {NAN, NAN};
  return {xi * 3600.0, eta * 3600.0};
}

core::SkyPosition shifted(core::SkyPosition p, double east_arcsec, double north_arcsec) {
  astrometry::TangentPlane tp(p.ra.deg(), p.dec.deg());
  double ra = 0, dec = 0;
  tp.plane_to_sky(east_arcsec / 3600.0, north_arcsec / 3600.0, ra, dec);
  return {core::Angle::from_deg(ra), core::Angle::from_deg(dec)};
}

namespace {

// Books a delivered exposure's detections: a solved one raises the clear-sky count and ends the
// clouds; an unsolved one under the fraction of it is clouded (true; the wait starts or goes on).
bool acquisition_clouded(AcquisitionState& state, AcquisitionStep& step,
                         const AcquisitionOptions& options) {
  int stars = 0;
  for (const auto& c : step.field.cameras) stars += c.n_stars;
  if (step.field.solved) {
    state.clear_stars = std::max(state.clear_stars, stars);
    state.clouded_since.reset();
    return false;
  }
  if (state.clear_stars <= 0 || stars >= options.cloud_star_fraction * state.clear_stars) {
    state.clouded_since.reset();
    return false;
  }
  step.clouded = true;
  if (!state.clouded_since) state.clouded_since = step.time;
  step.field.reason =
      fmt::format("clouds: {} of {} stars: {}", stars, state.clear_stars, step.field.reason);
  return true;
}

}  // namespace

AcquisitionVerdict acquisition_judge(AcquisitionState& state, AcquisitionStep& step,
                                     const AcquireRequest& req, const AcquisitionOptions& options,
                                     double tolerance_arcsec, bool has_kmirror) {
  AcquisitionResult& result = state.result;
  step.iteration = result.corrections;
  step.commanded = shifted(req.target, state.offset_east_arcsec, state.offset_north_arcsec);
  bool done = false;
  if (step.field.solved) {
    auto e = sky_error_arcsec(req.target, step.field.pointing);
    step.error_ra_arcsec = e[0];
    step.error_dec_arcsec = e[1];
    step.error_arcsec = std::hypot(e[0], e[1]);
    step.pa_error_deg = core::Angle::from_deg(step.field.pa_deg - req.pa_deg).wrap_pm180().deg();
    const bool pa_ok = !has_kmirror || std::abs(step.pa_error_deg) <= req.pa_tolerance_deg;
    result.final_error_arcsec = step.error_arcsec;
    result.final_pa_error_deg = step.pa_error_deg;
    done = step.error_arcsec <= tolerance_arcsec && pa_ok;
    result.converged = done;
  }
  if (step.blind) {
    if (!state.blind_since) state.blind_since = step.time;
  } else {
    state.blind_since.reset();
    if (!acquisition_clouded(state, step, options))
      state.unsolved_in_a_row = step.field.solved ? 0 : state.unsolved_in_a_row + 1;
  }
  AcquisitionVerdict v;
  v.last = done || result.corrections >= req.max_iterations ||
           state.unsolved_in_a_row >= options.max_unsolved_in_a_row;
  if (step.field.solved) {
    const core::TimePoint mid =
        step.field.time + std::chrono::duration_cast<core::Duration>(
                              std::chrono::duration<double>(0.5 * req.exptime_s));
    state.drift.measured(mid, step.error_ra_arcsec, step.error_dec_arcsec);
    result.last_measurement = AcquisitionResult::LastMeasurement{
        mid, {step.error_ra_arcsec, step.error_dec_arcsec}, {0.0, 0.0}};
    ++state.solved_here;
  }
  v.correct = !v.last && step.field.solved && state.solved_here >= req.drift_exposures;
  // PA first: the K-mirror's running trajectory keeps offset_angle; turning it by -error removes
  // the error (sky deg), applied segment_min_num trajectory segments ahead. A position within
  // tolerance with the PA outside it turns the K-mirror alone at once: judged only with the
  // translations, a PA near the tolerance passed on the exposure that corrected and failed on
  // the one that judged, five times over (seed 36's skyw).
  const bool pa_off = has_kmirror && std::abs(step.pa_error_deg) > req.pa_tolerance_deg;
  const bool position_ok = step.field.solved && step.error_arcsec <= tolerance_arcsec;
  v.correct_pa = pa_off && !v.last && (v.correct || position_ok);
  return v;
}

std::optional<double> waited_past(std::optional<core::TimePoint> since, core::TimePoint now,
                                  double limit_s) {
  if (!since) return std::nullopt;
  const double s = std::chrono::duration<double>(now - *since).count();
  if (s <= limit_s) return std::nullopt;
  return s;
}

std::optional<std::string> acquisition_blind_give_up(const AcquisitionState& state,
                                                     const AcquisitionStep& step,
                                                     const AcquisitionOptions& options,
                                                     core::TimePoint now) {
  const auto s = waited_past(state.blind_since, now, options.max_blind_wait_s);
  if (!step.blind || !s) return std::nullopt;
  return fmt::format(
      "no camera delivered a frame for {:.0f} s (AcquisitionOptions.max_blind_wait_s {:.0f}): {}",
      *s, options.max_blind_wait_s, step.field.reason);
}

std::optional<std::string> acquisition_cloud_give_up(const AcquisitionState& state,
                                                     const AcquisitionStep& step,
                                                     const AcquisitionOptions& options,
                                                     core::TimePoint now) {
  const auto s = waited_past(state.clouded_since, now, options.max_cloud_wait_s);
  if (!step.clouded || !s) return std::nullopt;
  return fmt::format("{} for {:.0f} s (AcquisitionOptions.max_cloud_wait_s {:.0f})",
                     step.field.reason, *s, options.max_cloud_wait_s);
}

std::optional<std::array<double, 2>> acquisition_plan_offset(const AcquisitionState& state,
                                                             const AcquireRequest& req,
                                                             const AcquisitionOptions& options,
                                                             core::TimePoint now, int part) {
  const auto predicted =
      state.drift.predict(now + actor::seconds(options.offset_settle_s + 0.5 * req.exptime_s));
  if (part == 1 && std::hypot(predicted[0], predicted[1]) < options.top_up_min_arcsec)
    return std::nullopt;
  return predicted;
}

void acquisition_offset_sent(AcquisitionState& state, std::array<double, 2> offset) {
  state.drift.corrected(offset[0], offset[1]);
}

void acquisition_pa_corrected(AcquisitionState& state) {
  ++state.result.corrections;
}

void acquisition_corrected(AcquisitionState& state, AcquisitionStep& step,
                           std::array<double, 2> sent) {
  step.offset_ra_arcsec = sent[0];
  step.offset_dec_arcsec = sent[1];
  state.offset_east_arcsec += sent[0];
  state.offset_north_arcsec += sent[1];
  if (auto& last = state.result.last_measurement) {
    last->sent_after[0] += sent[0];
    last->sent_after[1] += sent[1];
  }
  state.solved_here = 0;
  ++state.result.corrections;
}

core::Status LearnPointingOptions::validate() const {
  auto bad = [](const std::string& m) {
    return core::fail(core::ErrorCode::kInvalidArgument, "learn_pointing." + m);
  };
  if (min_matched < 1) return bad(fmt::format("min_matched {} must be >= 1", min_matched));
  if (!(outlier_factor > 0.0))
    return bad(fmt::format("outlier_factor {} must be > 0", outlier_factor));
  if (!(outlier_floor_arcsec > 0.0))
    return bad(fmt::format("outlier_floor_arcsec {} must be > 0", outlier_floor_arcsec));
  if (min_model_points < 4)
    return bad(fmt::format("min_model_points {} must be >= 4", min_model_points));
  if (!(blind_limit_arcsec > 0.0))
    return bad(fmt::format("blind_limit_arcsec {} must be > 0", blind_limit_arcsec));
  return core::ok();
}

bool acquisition_learns_pointing(const AcquisitionStep& first, int model_points,
                                 double model_rms_arcsec, const LearnPointingOptions& o) {
  if (!o.enabled || first.iteration != 0 || !first.field.solved ||
      first.field.n_matched < o.min_matched || !std::isfinite(first.error_arcsec))
    return false;
  const double limit = model_points >= o.min_model_points
                           ? std::max(o.outlier_factor * model_rms_arcsec, o.outlier_floor_arcsec)
                           : o.blind_limit_arcsec;
  return first.error_arcsec <= limit;
}

}  // namespace lvmagp::agp
