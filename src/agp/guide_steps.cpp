// agp/guide_steps.cpp: the guide loop's rules as pure steps over GuideState (agp/guide.hpp).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "actor/executor.hpp"
#include "agp/guide.hpp"
#include "astrometry/fit_tan.hpp"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

namespace {

// The brightest star of `stars` inside the box of side `box_px` around (x, y); nullopt if none.
std::optional<control::GuideStar> find_in_box(std::span<const astrometry::ImageStar> stars,
                                              double x, double y, double box_px) {
  std::optional<control::GuideStar> best;
  for (const auto& s : stars) {
    if (std::abs(s.x_px - x) > 0.5 * box_px || std::abs(s.y_px - y) > 0.5 * box_px) continue;
    if (!best || s.flux > best->flux_adu) best = control::GuideStar{s.x_px, s.y_px, s.flux};
  }
  return best;
}

double rms(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}

// Paper mode: the re-found triangle's shift of one camera, in full-frame pixels.
std::optional<std::array<double, 2>> paper_shift(const RegisteredStars& reg, const CameraMatches& c,
                                                 const GuideContext& context) {
  const auto& th = context.thresholds;
  std::vector<control::GuideStar> cur;
  for (const auto& s : reg.stars) {
    auto f = find_in_box(c.stars, s.x_px, s.y_px, th.search_box_px);
    if (!f) return std::nullopt;
    cur.push_back(*f);
  }
  control::PaperGuideOptions po;
  po.max_flux_change = th.max_flux_change_fraction;
  po.correction_threshold_px = th.min_correction_px;
  po.search_box_px = th.search_box_px;
  auto step = control::paper_guide_step(reg.stars, cur, po);
  if (!step || !step->flux_ok) return std::nullopt;
  // Camera pixel shift -> full-frame shift (rotation of the placement).
  const auto& p = context.placements[reg.camera];
  auto a = optics::camera_to_full_frame(p, 0.0, 0.0);
  auto b = optics::camera_to_full_frame(p, step->dx_px, step->dy_px);
  return std::array<double, 2>{b[0] - a[0], b[1] - a[1]};
}

}  // namespace

core::Status GuideLoopOptions::validate() const {
  if (auto s = pid.validate(); !s)
    return fail(ErrorCode::kInvalidArgument, "GuideLoopOptions.pid." + s.error().message);
  if (!(drift.smoothing > 0 && drift.smoothing <= 1) || !(drift.min_interval_s >= 0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideLoopOptions.drift: smoothing {} must be in (0, 1] and "
                            "min_interval_s {} >= 0",
                            drift.smoothing, drift.min_interval_s));
  if (min_pairs < 3)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideLoopOptions.min_pairs {} must be >= 3", min_pairs));
  if (!(exptime_growth >= 1 && std::isfinite(exptime_growth)))
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("GuideLoopOptions.exptime_growth {} must be finite and >= 1", exptime_growth));
  if (!(offset_axis_error_arcsec > 0) || !(first_cycle_settle_s >= 0) || !(min_cycle_s >= 0))
    return fail(ErrorCode::kInvalidArgument,
                "GuideLoopOptions.offset_axis_error_arcsec must be > 0, first_cycle_settle_s and "
                "min_cycle_s >= 0");
  if (max_device_retries < 0 || !(retry_backoff_max_exptimes >= 1.0) ||
      !std::isfinite(retry_backoff_max_exptimes))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideLoopOptions.max_device_retries {} must be >= 0 and "
                            "retry_backoff_max_exptimes {} finite and >= 1",
                            max_device_retries, retry_backoff_max_exptimes));
  if (!(device_probe_s > 0) || !std::isfinite(device_probe_s))
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("GuideLoopOptions.device_probe_s {} must be finite and > 0", device_probe_s));
  if (max_unmeasured_frames < 1 || max_reacquisitions_in_a_row < 1)
    return fail(ErrorCode::kInvalidArgument,
                "GuideLoopOptions.max_unmeasured_frames and max_reacquisitions_in_a_row must be "
                ">= 1");
  if (!(cloud_star_fraction > 0 && cloud_star_fraction < 1) || !(max_cloud_wait_s > 0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideLoopOptions.cloud_star_fraction {} must be in (0, 1) and "
                            "max_cloud_wait_s {} > 0",
                            cloud_star_fraction, max_cloud_wait_s));
  if (!(max_blind_wait_s > 0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideLoopOptions.max_blind_wait_s {} must be > 0", max_blind_wait_s));
  if (!(tracking_rms_factor >= 1 && std::isfinite(tracking_rms_factor)))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("GuideLoopOptions.tracking_rms_factor {} must be finite and >= 1",
                            tracking_rms_factor));
  if (auto s = tracking.validate(); !s)
    return fail(ErrorCode::kInvalidArgument, "GuideLoopOptions.tracking." + s.error().message);
  if (!(reacquire_tolerance_fraction > 0) || !(reacquire_pa_tolerance_factor > 0) ||
      reacquire_max_iterations < 1)
    return fail(ErrorCode::kInvalidArgument,
                "GuideLoopOptions.reacquire_tolerance_fraction and reacquire_pa_tolerance_factor "
                "must be > 0, reacquire_max_iterations >= 1");
  return core::ok();
}

GuideState::GuideState(const GuideRequest& request, const GuideLoopOptions& options,
                       std::array<double, 2> reference_pixel, std::size_t n_cameras)
    : target(request.target),
      wanted_pa_deg(request.pa_deg),
      ref(reference_pixel),
      exptime_s(request.exptime_s),
      need_acquire(request.acquire),
      camera_wcs(n_cameras),
      camera_reference(n_cameras),
      camera_solve_rms_arcsec(n_cameras, 0.0),
      drift(options.drift),
      pid_ra(options.pid.axis0),
      pid_dec(options.pid.axis1),
      pid_rot(options.pid.rotation),
      camera_clear_stars(n_cameras, 0) {}

std::optional<std::string> guide_end_reason(const GuideRequest& request, std::uint64_t iteration,
                                            double elapsed_s) {
  if (request.max_iterations > 0 && iteration > static_cast<std::uint64_t>(request.max_iterations))
    return "max iterations";
  if (request.duration_s > 0 && elapsed_s >= request.duration_s) return "duration";
  return std::nullopt;
}

void guide_take_offset(GuideState& state, const GuideOffset& o) {
  state.reacquisitions_in_a_row = 0;  // a requested move is not a lost guide
  state.target = shifted(state.target, o.ra_arcsec, o.dec_arcsec);
  state.ref[0] += o.dx_px;
  state.ref[1] += o.dy_px;
  state.wanted_pa_deg += o.pa_arcsec / 3600.0;
  state.have_reference = false;
  state.need_acquire = true;
}

void guide_take_pixel(GuideState& state, std::array<double, 2> pixel) {
  state.reacquisitions_in_a_row = 0;
  state.ref = pixel;
  state.need_acquire = true;
}

AcquireRequest guide_reacquire_request(const GuideState& state, const GuideRequest& request,
                                       const GuideLoopOptions& options) {
  AcquireRequest ar;
  ar.target = state.target;
  ar.pa_deg = state.wanted_pa_deg;
  ar.exptime_s = state.exptime_s;
  ar.reference_pixel = state.ref;
  ar.fiber = request.reference_pixel ? std::string() : request.fiber;
  const bool first = request.acquire && guide_before_any_acquisition(state);
  // After a device failed one (a mount that lost its connection forgot its target and stopped
  // tracking), the next slews to the target again.
  ar.slew = (first && request.slew) || state.device_failures_in_a_row > 0;
  for (int n : state.camera_clear_stars) ar.clear_sky_stars += n;  // clouds tell against it
  ar.offset_axes = request.offset_axes;
  if (first) {
    ar.tolerance_arcsec = request.acquire_tolerance_arcsec;
  } else {
    ar.tolerance_arcsec = options.reacquire_tolerance_fraction * request.revert_threshold_arcsec;
    ar.pa_tolerance_deg = options.reacquire_pa_tolerance_factor * ar.pa_tolerance_deg;
    ar.max_iterations = options.reacquire_max_iterations;
  }
  return ar;
}

std::optional<double> guide_retry_after(GuideState& state, const GuideLoopOptions& options,
                                        const core::Error& error) {
  if (error.code != ErrorCode::kUnavailable && error.code != ErrorCode::kTimeout)
    return std::nullopt;
  if (state.device_failures_in_a_row >= options.max_device_retries) return std::nullopt;
  const double exptimes =
      std::min(std::ldexp(1.0, state.device_failures_in_a_row), options.retry_backoff_max_exptimes);
  ++state.device_failures_in_a_row;
  return exptimes * state.exptime_s;
}

bool guide_before_any_acquisition(const GuideState& state) {
  return state.summary.iterations == 0 && state.summary.reacquisitions == 0;
}

namespace {

// What a re-acquisition and a re-pointing both end: the failures, stalls, blind and unmeasured
// runs before them (a re-acquisition is counted once guiding has begun), the drift estimate's last
// measurement (the mount moved in between), the acquisition due.
void pointing_restored(GuideState& state) {
  state.device_failures_in_a_row = 0;
  state.stalled_offsets_in_a_row = 0;
  state.blind_frames_in_a_row = 0;
  state.blind_since.reset();
  if (state.summary.iterations > 0) {
    ++state.summary.reacquisitions;
    ++state.reacquisitions_in_a_row;
  }
  state.unmeasured_in_a_row = 0;
  state.drift.forget_measurement();
  state.need_acquire = false;
}

}  // namespace

bool guide_may_repoint(const GuideState& state, const GuideRequest& request) {
  return state.device_failures_in_a_row > 0 && state.have_reference &&
         request.mode == GuideMode::kFull;
}

void guide_repointed(GuideState& state, std::array<double, 2> offset_arcsec, double kmirror_deg) {
  state.next_note = fmt::format(
      "re-pointed after the device failure: slewed with the last acquisition's corrections "
      "({:.1f}\", {:.1f}\", K-mirror {:.3f} deg); ",
      offset_arcsec[0], offset_arcsec[1], kmirror_deg);
  pointing_restored(state);  // with a reference, guiding has begun: counted
  state.last_frame_measured = false;
}

void guide_acquired(GuideState& state, const AcquisitionResult& acquisition) {
  pointing_restored(state);
  if (acquisition.drift_arcsec_per_s) state.drift.set_velocity(*acquisition.drift_arcsec_per_s);
  if (const auto& last = acquisition.last_measurement)
    state.drift.anchor(last->mid, last->error, last->sent_after);
  state.have_reference = false;
  state.pid_ra.reset();
  state.pid_dec.reset();
  state.pid_rot.reset();
}

astrometry::TrackingOptions guide_tracking_options(const GuideState& state,
                                                   const GuideLoopOptions& options,
                                                   std::size_t camera) {
  astrometry::TrackingOptions t = options.tracking;
  if (camera < state.camera_solve_rms_arcsec.size())
    t.max_rms_arcsec = std::max(
        t.max_rms_arcsec, options.tracking_rms_factor * state.camera_solve_rms_arcsec[camera]);
  return t;
}

void guide_solved_afresh(GuideState& state, const CameraMatches& c) {
  if (c.solution.solved && c.index >= 0 &&
      static_cast<std::size_t>(c.index) < state.camera_solve_rms_arcsec.size())
    state.camera_solve_rms_arcsec[c.index] = c.solution.rms_arcsec;
}

void guide_escalate(GuideState& state, const GuideLoopOptions& options, bool measured,
                    bool reference_frame, bool reverting, bool correcting, GuideIteration& gi) {
  if (measured || !correcting) {
    state.unmeasured_in_a_row = 0;
    if (!reference_frame && !reverting) state.reacquisitions_in_a_row = 0;
    return;
  }
  if (++state.unmeasured_in_a_row < options.max_unmeasured_frames) return;
  gi.note +=
      fmt::format("{} frames without a measurement: re-acquiring; ", state.unmeasured_in_a_row);
  state.need_acquire = true;
}

bool guide_clouded(GuideState& state, const GuideLoopOptions& options,
                   std::span<const CameraMatches> cams, bool measured, core::TimePoint now,
                   GuideIteration& gi) {
  int judged = 0, dim = 0, seen = 0, clear = 0;
  for (const auto& c : cams) {
    if (c.index < 0 || static_cast<std::size_t>(c.index) >= state.camera_clear_stars.size())
      continue;
    int& best = state.camera_clear_stars[c.index];
    if (measured) best = std::max(best, c.solution.n_stars);
    if (best <= 0) continue;
    ++judged;
    seen += c.solution.n_stars;
    clear += best;
    if (c.solution.n_stars < options.cloud_star_fraction * best) ++dim;
  }
  if (!measured && judged == 0) return false;  // nothing seen: the clouds' timer runs on
  if (measured || dim < judged) {
    state.clouded_since.reset();
    return false;
  }
  if (!state.clouded_since) state.clouded_since = now;
  ++state.summary.clouded_frames;
  gi.note += fmt::format("clouds: {} of {} stars for {:.0f} s, waiting (up to {:.0f} s); ", seen,
                         clear, std::chrono::duration<double>(now - *state.clouded_since).count(),
                         options.max_cloud_wait_s);
  return true;
}

std::optional<std::string> guide_cloud_give_up(const GuideState& state,
                                               const GuideLoopOptions& options,
                                               core::TimePoint now) {
  const auto s = waited_past(state.clouded_since, now, options.max_cloud_wait_s);
  if (!s) return std::nullopt;
  return fmt::format(
      "clouds: no usable frame for {:.0f} s (GuideLoopOptions.max_cloud_wait_s {:.0f})", *s,
      options.max_cloud_wait_s);
}

bool guide_blind_wait(GuideState& state, const GuideLoopOptions& options, bool blind,
                      GuideIteration& gi) {
  if (!blind) {
    state.blind_frames_in_a_row = 0;
    state.blind_since.reset();
    return false;
  }
  ++state.blind_frames_in_a_row;
  if (!state.blind_since) state.blind_since = gi.time;
  gi.note += fmt::format("no camera delivered a frame ({} in a row, up to {:.0f} s): waiting; ",
                         state.blind_frames_in_a_row, options.max_blind_wait_s);
  return true;
}

std::optional<std::string> guide_blind_give_up(const GuideState& state,
                                               const GuideLoopOptions& options,
                                               core::TimePoint now) {
  const auto s = waited_past(state.blind_since, now, options.max_blind_wait_s);
  if (!s) return std::nullopt;
  return fmt::format(
      "no camera delivered a frame for {:.0f} s (GuideLoopOptions.max_blind_wait_s {:.0f})", *s,
      options.max_blind_wait_s);
}

std::optional<std::string> guide_give_up(const GuideState& state, const GuideLoopOptions& options) {
  if (state.reacquisitions_in_a_row < options.max_reacquisitions_in_a_row) return std::nullopt;
  return fmt::format(
      "guiding lost: {} re-acquisitions in a row held no frame inside the revert "
      "threshold",
      state.reacquisitions_in_a_row);
}

bool guide_solve_afresh(const GuideState& state, GuideMode mode, std::size_t camera) {
  const bool untracked = mode == GuideMode::kFull && !state.camera_reference[camera];
  return !state.have_reference || !state.camera_wcs[camera] || untracked;
}

bool guide_set_reference(GuideState& state, const GuideContext& context,
                         const GuideRequest& request, const FieldSolution& field,
                         std::span<const CameraMatches> cams,
                         std::span<const std::optional<astrometry::TrackingReference>> references,
                         std::span<const std::vector<control::GuideStar>> registered) {
  std::optional<astrometry::Wcs> w;
  if (field.solved) {
    const double pa = context.has_kmirror ? state.wanted_pa_deg : field.pa_deg;
    auto r = astrometry::Wcs::from_pointing(state.target, state.ref[0], state.ref[1],
                                            field.scale_arcsec_per_px, core::Angle::from_deg(pa),
                                            field.parity);
    if (r) w = std::move(*r);
  }
  if (!w) {
    state.exptime_s =
        std::min(state.exptime_s * context.options.exptime_growth, request.max_exptime_s);
    return false;
  }
  state.reference_wcs = std::move(*w);
  state.full_frame_orientation.scale_arcsec_per_px = field.scale_arcsec_per_px;
  state.full_frame_orientation.pa = core::Angle::from_deg(field.pa_deg);
  state.full_frame_orientation.parity = field.parity;
  state.registered.clear();
  state.last_full_fit.reset();
  // A camera that did not solve on this frame is solved afresh until it does (its old WCS and
  // catalog stars may be of another field).
  std::fill(state.camera_wcs.begin(), state.camera_wcs.end(), std::nullopt);
  std::fill(state.camera_reference.begin(), state.camera_reference.end(), std::nullopt);
  state.registration_error = sky_error_arcsec(state.target, field.pointing);
  std::fill(state.camera_clear_stars.begin(), state.camera_clear_stars.end(), 0);
  state.clouded_since.reset();
  for (std::size_t k = 0; k < cams.size(); ++k) {
    const CameraMatches& c = cams[k];
    if (c.index >= 0 && static_cast<std::size_t>(c.index) < state.camera_clear_stars.size())
      state.camera_clear_stars[c.index] = c.solution.n_stars;
    if (!c.solution.solved || !c.wcs) continue;
    state.camera_wcs[c.index] = c.wcs;
    state.camera_reference[c.index] = k < references.size() ? references[k] : std::nullopt;
    if (request.mode == GuideMode::kPaper && k < registered.size() && !registered[k].empty())
      state.registered.push_back({c.index, registered[k]});
  }
  state.have_reference = true;
  return true;
}

GuideMeasurement guide_measure_reference(const GuideState& state) {
  GuideMeasurement m;
  m.measured = true;
  m.ra_arcsec = state.registration_error[0];
  m.dec_arcsec = state.registration_error[1];
  return m;
}

core::Result<control::GuideSolution> fit_guide(std::span<const optics::CameraPlacement> placements,
                                               std::span<const CameraMatches> cams,
                                               const astrometry::Wcs& reference_wcs,
                                               std::array<double, 2> ref,
                                               const control::GuideSolution* last_full,
                                               int* n_pairs, bool* rotation_fitted) {
  std::vector<control::StarPair> pairs;
  int n_cameras = 0;
  for (const auto& c : cams) {
    if (!c.solution.solved) continue;
    ++n_cameras;
    const auto& p = placements[c.index];
    std::vector<control::PixelPosition> meas;
    std::vector<core::SkyPosition> cat;
    for (const auto& m : c.matches) {
      auto ff = optics::camera_to_full_frame(p, m.x_px, m.y_px);
      meas.push_back({ff[0], ff[1]});
      cat.push_back({core::Angle::from_deg(m.ra_deg), core::Angle::from_deg(m.dec_deg)});
    }
    auto pr = control::pairs_from_catalog(meas, cat, reference_wcs);
    if (pr) pairs.insert(pairs.end(), pr->begin(), pr->end());
  }
  if (n_pairs) *n_pairs = static_cast<int>(pairs.size());
  // One camera of two: translation only, the rotation and scale held at the last two-camera
  // fit's. Its stars sit ~0.5 deg off the guide pixel, where a rotation or scale change about it
  // looks like a translation, and its own orientation differs from the two-camera field's by the
  // differential refraction's shear (up to ~0.02 deg at 35 deg altitude): fitting them moved
  // the guided pixel by ~0.6", holding the reference's by ~0.3" (skye, one camera for 80 s).
  control::GuideSolutionOptions options;
  const bool fit_rotation = n_cameras >= 2 || placements.size() < 2;
  if (rotation_fitted) *rotation_fitted = fit_rotation;
  if (!fit_rotation) {
    options.fit_rotation = false;
    options.fit_scale = false;
    options.min_stars = 1;
    if (last_full) {
      options.held_rotation = last_full->rotation;
      options.held_scale = last_full->scale;
    }
  }
  return control::solve_guide(pairs, reference_wcs, ref[0], ref[1], options);
}

GuideMeasurement guide_measure_full(
    GuideState& state, const GuideContext& context, std::span<const CameraMatches> cams,
    std::span<const std::optional<astrometry::TrackingReference>> references, GuideIteration& gi) {
  for (std::size_t k = 0; k < cams.size(); ++k) {
    const CameraMatches& c = cams[k];
    const bool placed =
        c.index >= 0 && static_cast<std::size_t>(c.index) < context.placements.size();
    gi.field.cameras.push_back(placed ? with_source_marks(c, context.placements[c.index], state.ref)
                                      : c.solution);
    if (!c.solution.solved) continue;
    state.camera_wcs[c.index] = c.wcs;
    if (!state.camera_reference[c.index] && c.wcs && k < references.size())
      state.camera_reference[c.index] = references[k];
  }
  int n_pairs = 0;
  GuideMeasurement m;
  const control::GuideSolution* last = state.last_full_fit ? &*state.last_full_fit : nullptr;
  auto sol = fit_guide(context.placements, cams, *state.reference_wcs, state.ref, last, &n_pairs,
                       &m.rotation_fitted);
  if (n_pairs < context.options.min_pairs) {
    gi.note += fmt::format("stars lost ({} matched): corrections paused; ", n_pairs);
    for (const auto& c : cams)
      if (!c.solution.solved && !c.solution.reason.empty())
        gi.note += c.solution.camera + ": " + c.solution.reason + "; ";
    return m;
  }
  if (!sol) {
    gi.note += "guide fit: " + sol.error().message + "; ";
    return m;
  }
  m.measured = true;
  // Errors as target - measured (the correction's sign). One camera measures no PA.
  m.ra_arcsec = -sol->ra_error_arcsec;
  m.dec_arcsec = -sol->dec_error_arcsec;
  m.pa_deg = m.rotation_fitted ? sol->pa_error.deg() : 0.0;
  if (m.rotation_fitted) state.last_full_fit = *sol;
  const astrometry::Wcs& rw = *state.reference_wcs;
  gi.scale_arcsec_per_px = rw.scale_arcsec_per_px() / sol->scale;
  gi.field.solved = true;
  gi.field.pointing = sol->measured_pointing;
  gi.field.pa_deg = core::Angle::from_deg(rw.position_angle().deg() + m.pa_deg).wrap_0_360().deg();
  gi.field.n_matched = sol->n_used;
  gi.field.rms_arcsec = sol->rms_arcsec;
  gi.field.scale_arcsec_per_px = gi.scale_arcsec_per_px;
  return m;
}

GuideMeasurement guide_measure_paper(const GuideState& state, const GuideContext& context,
                                     std::span<const CameraMatches> cams, GuideIteration& gi) {
  GuideMeasurement m;
  double sx = 0, sz = 0;
  int n_ok = 0;
  for (const auto& reg : state.registered) {
    auto c = std::find_if(cams.begin(), cams.end(),
                          [&](const CameraMatches& cm) { return cm.index == reg.camera; });
    if (c == cams.end()) continue;
    auto shift = paper_shift(reg, *c, context);
    if (!shift) continue;
    sx += (*shift)[0];
    sz += (*shift)[1];
    ++n_ok;
  }
  if (n_ok == 0) {
    gi.note += "stars lost or flux changed: corrections paused; ";
    return m;
  }
  // The stars moved by (sx, sz): the pointing moved by minus their sky vector (Note 2).
  auto d = control::pixel_to_sky_offset({sx / n_ok, sz / n_ok}, state.full_frame_orientation);
  if (!d) return m;
  m.measured = true;
  // target - pointing = the registration's error + the star motion's sky vector.
  m.ra_arcsec = state.registration_error[0] + d->ra_arcsec;
  m.dec_arcsec = state.registration_error[1] + d->dec_arcsec;
  if (std::hypot(m.ra_arcsec, m.dec_arcsec) / state.full_frame_orientation.scale_arcsec_per_px <=
      context.thresholds.min_correction_px)
    gi.note += "below the correction threshold; ";
  return m;
}

void guide_record(GuideState& state, const GuideMeasurement& m, GuideMode mode,
                  bool reference_frame, GuideIteration& gi) {
  gi.measured = m.measured;
  gi.error_ra_arcsec = m.ra_arcsec;
  gi.error_dec_arcsec = m.dec_arcsec;
  gi.error_pa_deg = m.pa_deg;
  if (!m.measured) return;
  state.errors_ra.push_back(m.ra_arcsec);
  state.errors_dec.push_back(m.dec_arcsec);
  if (mode == GuideMode::kFull && !reference_frame) state.errors_pa.push_back(m.pa_deg);
  ++state.summary.measured;
}

namespace {

// The error expected at the next frame's middle without a correction (drift feed-forward).
std::array<double, 2> predict_next(GuideState& state, const GuideContext& context,
                                   const GuideMeasurement& m, core::TimePoint frame_start,
                                   core::TimePoint now, bool after_gap) {
  const core::TimePoint mid = frame_start + actor::seconds(0.5 * state.exptime_s);
  // The acquisition's last exposure is no guide cycle before this one, nor is the last measured
  // frame before unmeasured ones (clouds, lost stars).
  const auto last_mid =
      state.drift.anchored() || after_gap ? std::nullopt : state.drift.last_measured_at();
  const double cycle_s = last_mid ? std::chrono::duration<double>(mid - *last_mid).count() : 0;
  state.drift.measured(mid, m.ra_arcsec, m.dec_arcsec);
  // The next frame's middle: a cycle on, or (no cycle yet) after the offset's settling and half
  // an exposure.
  const core::TimePoint next_mid =
      cycle_s > context.options.min_cycle_s
          ? mid + actor::seconds(cycle_s)
          : now + actor::seconds(context.options.first_cycle_settle_s + 0.5 * state.exptime_s);
  return state.drift.predict(next_mid);
}

}  // namespace

GuidePlan guide_plan(GuideState& state, const GuideContext& context, const GuideRequest& request,
                     const GuideMeasurement& m, core::TimePoint frame_start, core::TimePoint now,
                     bool corrections_enabled) {
  GuidePlan plan;
  const bool after_gap = !state.last_frame_measured;
  state.last_frame_measured = m.measured;
  if (!m.measured) return plan;
  const auto predicted = predict_next(state, context, m, frame_start, now, after_gap);
  const double e_tot = std::hypot(m.ra_arcsec, m.dec_arcsec);
  const bool correcting = request.apply_corrections && corrections_enabled;
  // Reverting moves the mount: not while corrections are off (the loop only measures then), nor
  // while the offsets stall (the re-acquisition's would too), nor on the first measured frame
  // after unmeasured ones, up to kGapCatchUpFactor times the threshold.
  const bool over = e_tot > request.revert_threshold_arcsec;
  const bool within_catch_up = e_tot <= kGapCatchUpFactor * request.revert_threshold_arcsec;
  const bool catch_up = after_gap && within_catch_up;
  plan.over_threshold = over;
  if (correcting && request.mode == GuideMode::kFull && over) {
    if (within_catch_up && state.stalled_offsets_in_a_row > 0) {
      plan.note =
          fmt::format("error {:.2f}\" exceeds {:.1f}\" but {} offset(s) stalled: correcting; ",
                      e_tot, request.revert_threshold_arcsec, state.stalled_offsets_in_a_row);
    } else if (catch_up) {
      plan.note =
          fmt::format("error {:.2f}\" exceeds {:.1f}\" after unmeasured frames: correcting; ",
                      e_tot, request.revert_threshold_arcsec);
    } else {
      plan.revert = true;
      plan.note = fmt::format("error {:.2f}\" exceeds {:.1f}\": reverting to acquisition; ", e_tot,
                              request.revert_threshold_arcsec);
      return plan;
    }
  }
  if (!correcting) return plan;
  const bool paper_small = request.mode == GuideMode::kPaper &&
                           e_tot / state.full_frame_orientation.scale_arcsec_per_px <=
                               context.thresholds.min_correction_px;
  const double dt =
      state.last_correction == core::TimePoint{}
          ? 0.0
          : std::chrono::duration<double>(frame_start - state.last_correction).count();
  if (!paper_small) {
    auto cra = state.pid_ra.update(predicted[0], dt);
    auto cdec = state.pid_dec.update(predicted[1], dt);
    if (cra && cdec) {
      plan.send_offset = true;
      plan.ra_arcsec = *cra;
      plan.dec_arcsec = *cdec;
      state.last_correction = frame_start;
    }
  }
  if (request.mode == GuideMode::kFull && context.has_kmirror &&
      std::abs(m.pa_deg) > request.pa_deadband_deg && frame_start >= state.pa_settled_at) {
    auto crot = state.pid_rot.update(m.pa_deg, dt);
    if (crot) {
      plan.send_pa = true;
      plan.pa_deg = *crot;
    }
  }
  return plan;
}

GuidePlan guide_plan_clouded(GuideState& state, const GuideContext& context,
                             const GuideRequest& request, core::TimePoint now,
                             bool corrections_enabled) {
  GuidePlan plan;
  state.last_frame_measured = false;
  if (!context.options.cloud_feed_forward || !request.apply_corrections || !corrections_enabled ||
      !state.drift.velocity() || !state.drift.last_measured_at())
    return plan;
  const auto predicted = state.drift.predict(
      now + actor::seconds(context.options.first_cycle_settle_s + 0.5 * state.exptime_s));
  constexpr double kSmallestOffsetArcsec = 0.05;  // below the mount's offset accuracy
  if (std::hypot(predicted[0], predicted[1]) < kSmallestOffsetArcsec) return plan;
  plan.send_offset = true;
  plan.ra_arcsec = predicted[0];
  plan.dec_arcsec = predicted[1];
  plan.note = fmt::format("drift fed forward: {:+.2f}\" {:+.2f}\"; ", predicted[0], predicted[1]);
  return plan;
}

void guide_offset_applied(GuideState& state, const GuidePlan& plan, const core::Status& status,
                          double axis0_arcsec, double axis1_arcsec, GuideIteration& gi) {
  if (!status) {
    gi.note += "mount offset: " + status.error().message + "; ";
    return;
  }
  gi.corrected = true;
  gi.correction_ra_arcsec = plan.ra_arcsec;
  gi.correction_dec_arcsec = plan.dec_arcsec;
  state.drift.corrected(plan.ra_arcsec, plan.dec_arcsec);
  gi.correction_axis0_arcsec = axis0_arcsec;
  gi.correction_axis1_arcsec = axis1_arcsec;
}

void guide_offset_timing(GuideState& state, const core::Status& status, double waited_s,
                         double timeout_s, GuideIteration& gi) {
  constexpr double kAtTimeout = 0.98;
  if (!status || !(waited_s >= kAtTimeout * timeout_s)) {
    state.stalled_offsets_in_a_row = 0;
    return;
  }
  ++state.stalled_offsets_in_a_row;
  state.drift.forget_measurement();
  gi.note += fmt::format("mount offset not settled within its {:.0f} s (stalled {} in a row); ",
                         timeout_s, state.stalled_offsets_in_a_row);
}

void guide_pa_applied(GuideState& state, const core::Result<double>& applied_deg,
                      core::TimePoint now, double kmirror_settle_s, GuideIteration& gi) {
  if (!applied_deg) {
    gi.note += "K-mirror: " + applied_deg.error().message + "; ";
    return;
  }
  gi.correction_pa_deg = *applied_deg;
  state.pa_settled_at = now + actor::seconds(kmirror_settle_s);
}

GuideSummary guide_summary(const GuideState& state) {
  GuideSummary s = state.summary;
  s.rms_ra_arcsec = rms(state.errors_ra);
  s.rms_dec_arcsec = rms(state.errors_dec);
  s.rms_pa_deg = rms(state.errors_pa);
  return s;
}

}  // namespace lvmagp::agp
