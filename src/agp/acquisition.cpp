// agp/acquisition.cpp: the acquisition's coroutine (Reqs. 9, 11, 12): slew, derotate, settle,
// expose all cameras, solve into one full-frame solution, offset the mount and the K-mirror,
// iterate; every rule is a step of agp/acquisition.hpp.
#include <cmath>

#include <fmt/format.h>

#include "agp/unit_impl.hpp"
#include "astrometry/fit_tan.hpp"
#include "control/drift.hpp"
#include "control/offsets.hpp"
#include "core/observed.hpp"
#include "optics/siderostat.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

core::Result<std::array<double, 2>> reference_pixel_for(
    const UnitImpl& impl, const std::optional<std::array<double, 2>>& explicit_pixel,
    const std::string& fiber) {
  // Checked before the explicit pixel: the sequence moves the selector to the fiber either way.
  if (!fiber.empty() && !impl.devices.fiber_selector)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("telescope {} has no fiber selector (fiber '{}')",
                            impl.devices.telescope, fiber));
  if (explicit_pixel) return *explicit_pixel;
  if (!fiber.empty()) {
    auto it = impl.options.fiber_pixels.find(fiber);
    if (it == impl.options.fiber_pixels.end()) {
      std::string known;
      for (const auto& [k, v] : impl.options.fiber_pixels) known += (known.empty() ? "" : ", ") + k;
      return fail(
          ErrorCode::kNotFound,
          fmt::format("no full-frame pixel known for fiber '{}' (known: {})", fiber, known));
    }
    return it->second;
  }
  return impl.telescope.ifu_pixel;
}

core::Status fill_mount_offset(const UnitImpl& impl, OffsetAxes axes, core::TimePoint now,
                               core::SkyPosition pointing, double east_arcsec, double north_arcsec,
                               devices::MountOffset& out) {
  if (axes == OffsetAxes::kRaDec) {
    out.ra_arcsec = east_arcsec;
    out.dec_arcsec = north_arcsec;
    return core::ok();
  }
  // Siderostat axes through control's Jacobian at the observed place of the pointing (LVM's
  // default geometry, optics::SiderostatGeometry).
  auto t = core::Time::from_time_point(now);
  if (!t) return tl::unexpected(t.error());
  auto ctx = core::ObservationContext::make(*t, impl.config.site,
                                            core::ObservingConditions::for_site(impl.config.site));
  if (!ctx) return tl::unexpected(ctx.error());
  const optics::Siderostat siderostat;
  auto ax = control::sky_to_axis_offset(siderostat, *ctx, pointing,
                                        control::SkyOffset{east_arcsec, north_arcsec});
  if (!ax) return tl::unexpected(ax.error());
  out.axis0_arcsec = ax->axis0_arcsec;
  out.axis1_arcsec = ax->axis1_arcsec;
  return core::ok();
}

asio::awaitable<core::Result<double>> correct_kmirror_pa(UnitImpl& impl, core::SkyPosition target,
                                                         double pa_error_deg) {
  devices::KMirror& km = *impl.devices.kmirror;
  // slewAdjust(x) turns the field by +x (sky deg): -error removes it.
  auto adj = km.slew_adjust(-pa_error_deg);
  core::Status st = co_await std::move(adj);
  if (st) co_return -pa_error_deg;
  if (st.error().code != ErrorCode::kInvalidArgument) co_return tl::unexpected(st.error());
  // lvmtan adjusts only along the mirror's motion; against it, restart the derotation with the
  // corrected offset angle (the approach from behind takes up the backlash; a few seconds).
  auto ks = km.status();
  auto state = co_await std::move(ks);
  if (!state) co_return tl::unexpected(state.error());
  const double offset_angle = state->sky_pa_deg + state->offset_in_sky_deg - pa_error_deg;
  auto restart = km.slew_start(target, offset_angle);
  core::Status rs = co_await std::move(restart);
  if (!rs) co_return tl::unexpected(rs.error());
  co_return -pa_error_deg;
}

namespace {

core::Status check_altitude(const UnitImpl& impl, core::SkyPosition target, core::TimePoint now) {
  auto t = core::Time::from_time_point(now);
  if (!t) return tl::unexpected(t.error());
  const core::Site& site = impl.config.site;
  auto place = core::icrs_to_observed(core::IcrsStar{target.ra, target.dec}, *t, site,
                                      core::ObservingConditions::for_site(site));
  if (!place) return tl::unexpected(place.error());
  if (place->alt.deg() < impl.options.min_altitude_deg)
    return fail(ErrorCode::kOutOfRange,
                fmt::format("target RA {:.5f} Dec {:.5f} is at altitude {:.2f} deg, below the "
                            "limit {:.1f} deg",
                            target.ra.deg(), target.dec.deg(), place->alt.deg(),
                            impl.options.min_altitude_deg));
  return core::ok();
}

}  // namespace

namespace {

// Fiber, slew, K-mirror start and settle before the first exposure.
asio::awaitable<core::Status> prepare(TelescopeUnit& unit, UnitImpl& impl,
                                      const AcquireRequest& req) {
  if (!req.fiber.empty()) {
    auto mv = impl.devices.fiber_selector->move_to(req.fiber);
    if (auto st = co_await std::move(mv); !st) co_return tl::unexpected(st.error());
  }
  if (!req.slew) co_return core::ok();
  auto slew = unit.slew_and_settle(req.target, req.pa_deg);
  co_return co_await std::move(slew);
}

// One exposure of every camera, solved into the step's field; the mount's reported pointing.
asio::awaitable<core::Status> expose_and_solve(TelescopeUnit& unit, UnitImpl& impl,
                                               const AcquireRequest& req, std::array<double, 2> ref,
                                               AcquisitionStep& step,
                                               std::optional<devices::MountState>& mount_state) {
  const core::TimePoint t_expose = impl.executor.now();
  auto exp = unit.expose_all({req.exptime_s, devices::ImageType::kObject});
  auto frames_r = co_await std::move(exp);
  if (auto s = unit.check_stop(); !s) co_return s;
  std::vector<devices::Frame> frames;
  std::string failed;
  for (auto& f : frames_r) {
    if (f)
      frames.push_back(std::move(*f));
    else
      failed += (failed.empty() ? "" : "; ") + f.error().message;
  }
  auto ms = impl.devices.mount->status();
  auto mstate = co_await std::move(ms);
  if (mstate) mount_state = *mstate;
  unit.set_status_bits(kProcessing, 0);
  step.field = unit.solve_field(frames, ref);
  unit.set_status_bits(0, kProcessing);
  step.time = step.field.time;
  if (mount_state) step.reported = mount_state->j2000;
  if (frames.empty() && !failed.empty()) {
    step.blind = true;
    step.time = t_expose;
    step.field.reason = "no camera delivered a frame: " + failed;
    // A camera that fails at once is asked again an exposure time later, not at once.
    auto w = actor::sleep_until(impl.executor, t_expose + actor::seconds(req.exptime_s));
    co_await std::move(w);
  }
  if (!step.field.solved && step.field.reason.empty()) step.field.reason = failed;
  co_return core::ok();
}

// Why the acquisition ends after this step: cameras that delivered nothing, or clouds, for
// longer than it waits for them.
std::optional<core::Error> gave_up(const AcquisitionState& state, const AcquisitionStep& step,
                                   const AcquisitionOptions& options, core::TimePoint now) {
  if (auto why = acquisition_blind_give_up(state, step, options, now))
    return core::Error{ErrorCode::kUnavailable, *why};
  if (auto why = acquisition_cloud_give_up(state, step, options, now))
    return core::Error{ErrorCode::kNotConverged, *why};
  return std::nullopt;
}

PointingRecord pointing_record(const AcquisitionStep& step,
                               const std::optional<devices::MountState>& mount_state) {
  PointingRecord rec;
  rec.time = step.time;
  rec.commanded = step.commanded;
  rec.solved = step.field.pointing;
  if (mount_state) {
    rec.altitude = mount_state->altitude;
    rec.azimuth = mount_state->azimuth;
    rec.axis0_deg = mount_state->axis0.position_deg;
    rec.axis1_deg = mount_state->axis1.position_deg;
  }
  return rec;
}

// The correction: the PA first (then its settling), then the translation led to the next
// exposure, with a top-up when a large offset settled past the lead's assumed settling.
asio::awaitable<core::Status> correct(TelescopeUnit& unit, UnitImpl& impl,
                                      const AcquireRequest& req, AcquisitionState& state,
                                      AcquisitionStep& step, const AcquisitionVerdict& v) {
  const AcquisitionOptions& ao = impl.options.acquisition;
  unit.set_status_bits(kCorrecting, 0);
  if (v.correct_pa) {
    auto pa = correct_kmirror_pa(impl, req.target, step.pa_error_deg);
    if (auto applied = co_await std::move(pa)) {
      step.kmirror_adjust_deg = *applied;
      impl.kmirror_turned(*applied);
      auto w = actor::sleep_for(impl.executor, actor::seconds(impl.options.kmirror_settle_s));
      co_await std::move(w);
    }
  }
  if (!v.correct) {
    acquisition_pa_corrected(state);
    unit.set_status_bits(0, kCorrecting);
    co_return core::ok();
  }
  std::array<double, 2> sent{0.0, 0.0};
  for (int part = 0; part < 2; ++part) {
    const core::TimePoint t_sent = impl.executor.now();
    auto offset = acquisition_plan_offset(state, req, ao, t_sent, part);
    if (!offset) break;
    devices::MountOffset mo;
    mo.axis_error_arcsec = impl.options.settle_axis_error_arcsec;
    mo.timeout_s = impl.options.settle_timeout_s;
    if (auto fs = fill_mount_offset(impl, req.offset_axes, t_sent, step.field.pointing,
                                    (*offset)[0], (*offset)[1], mo);
        !fs)
      co_return fs;
    auto off = impl.devices.mount->offset(mo);
    if (auto os = co_await std::move(off); !os) co_return os;
    impl.offset_sent((*offset)[0], (*offset)[1]);
    acquisition_offset_sent(state, *offset);
    sent[0] += (*offset)[0];
    sent[1] += (*offset)[1];
    const auto left = t_sent + actor::seconds(ao.offset_settle_s) - impl.executor.now();
    if (left > core::Duration::zero()) {
      auto w = actor::sleep_for(impl.executor, left);
      co_await std::move(w);
      break;
    }
    if (!state.drift.velocity()) break;
  }
  acquisition_corrected(state, step, sent);
  unit.set_status_bits(0, kCorrecting);
  co_return core::ok();
}

}  // namespace

namespace {

asio::awaitable<core::Result<AcquisitionResult>> acquire_steps(TelescopeUnit& unit, UnitImpl& impl,
                                                               AcquireRequest req) {
  if (auto s = req.validate(); !s) co_return tl::unexpected(s.error());
  auto ref = reference_pixel_for(impl, req.reference_pixel, req.fiber);
  if (!ref) co_return tl::unexpected(ref.error());
  const core::TimePoint t0 = impl.executor.now();
  if (auto s = check_altitude(impl, req.target, t0); !s) co_return tl::unexpected(s.error());
  const double tol = req.tolerance_arcsec > 0 ? req.tolerance_arcsec
                                              : impl.config.thresholds.acquisition_tolerance_arcsec;
  AcquisitionState state(impl.options.acquisition.drift);
  state.result.reference_pixel = *ref;
  state.clear_stars = req.clear_sky_stars;
  unit.set_status_bits(kAcquiring, 0);
  auto prep = prepare(unit, impl, req);
  if (auto st = co_await std::move(prep); !st) co_return tl::unexpected(st.error());
  if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());
  for (;;) {
    AcquisitionStep step;
    std::optional<devices::MountState> mount_state;
    auto es = expose_and_solve(unit, impl, req, *ref, step, mount_state);
    if (auto st = co_await std::move(es); !st) co_return tl::unexpected(st.error());
    const AcquisitionVerdict v = acquisition_judge(state, step, req, impl.options.acquisition, tol,
                                                   impl.devices.kmirror != nullptr);
    if (auto e = gave_up(state, step, impl.options.acquisition, impl.executor.now())) {
      state.result.steps.push_back(step);
      if (impl.step_cb) impl.step_cb(step);
      unit.set_status_bits(0, kAcquiring);
      co_return tl::unexpected(*e);
    }
    if (step.field.solved) impl.records.push_back(pointing_record(step, mount_state));
    if (req.slew && mount_state &&
        acquisition_learns_pointing(step, mount_state->model.num_points_total,
                                    mount_state->model.rms_error_arcsec,
                                    impl.options.acquisition.learn_pointing)) {
      // A mount without a model (kUnavailable) learns nothing; that is not the acquisition's
      // failure.
      auto add = impl.devices.mount->model_add_point(step.field.pointing);
      co_await std::move(add);
    }
    if (v.correct || v.correct_pa) {
      auto c = correct(unit, impl, req, state, step, v);
      if (auto st = co_await std::move(c); !st) co_return tl::unexpected(st.error());
    }
    state.result.steps.push_back(step);
    if (impl.step_cb) impl.step_cb(step);
    if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());
    if (v.last) break;
  }
  state.result.drift_arcsec_per_s = state.drift.velocity();
  unit.set_status_bits(0, kAcquiring);
  state.result.seconds = std::chrono::duration<double>(impl.executor.now() - t0).count();
  co_return std::move(state.result);
}

}  // namespace

asio::awaitable<core::Result<AcquisitionResult>> acquire_sequence(TelescopeUnit& unit,
                                                                  UnitImpl& impl,
                                                                  AcquireRequest req) {
  auto steps = acquire_steps(unit, impl, std::move(req));
  auto r = co_await std::move(steps);
  if (impl.pointed) impl.pointed->counting = false;  // later ones correct the tracking's drift
  co_return r;
}

asio::awaitable<core::Result<AcquisitionResult>> TelescopeUnit::acquire(AcquireRequest request) {
  if (auto s = request.validate(); !s) co_return tl::unexpected(s.error());
  auto guard = begin_sequence(kAcquiring);
  if (!guard) co_return tl::unexpected(guard.error());
  auto body = acquire_sequence(*this, *impl_, std::move(request));
  auto r = co_await run_cancellable(std::move(body));
  if (!r) refuse_or_fail(*guard, r.error());
  co_return r;
}

CameraSolution with_source_marks(const CameraMatches& c, const optics::CameraPlacement& placement,
                                 std::array<double, 2> ref, std::size_t max_sources) {
  CameraSolution s = c.solution;
  s.width_px = placement.width_px;
  s.height_px = placement.height_px;
  std::vector<bool> used(c.stars.size(), false);
  for (const auto& m : c.matches)
    if (m.image_index >= 0 && static_cast<std::size_t>(m.image_index) < used.size())
      used[m.image_index] = true;
  const std::size_t n = std::min(max_sources, c.stars.size());
  s.sources.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    s.sources.push_back({c.stars[i].x_px, c.stars[i].y_px, c.stars[i].flux, used[i]});
  s.target_px = optics::full_frame_to_camera(placement, ref[0], ref[1]);
  return s;
}

}  // namespace lvmagp::agp
