// agp/guide.cpp: the guide loop's coroutine: it sequences the devices around the steps of
// agp/guide.hpp (which hold every rule) and publishes each iteration.
#include "agp/guide.hpp"

#include <utility>

#include <fmt/format.h>

#include "actor/deadline.hpp"
#include "agp/unit_impl.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {

using core::ErrorCode;

namespace {

double seconds_since(const UnitImpl& impl, core::TimePoint t) {
  return std::chrono::duration<double>(impl.executor.now() - t).count();
}

GuideContext context_of(const UnitImpl& impl) {
  GuideContext c;
  c.placements = impl.placements;
  c.has_kmirror = impl.devices.kmirror != nullptr;
  c.thresholds = impl.config.thresholds;
  c.options = impl.options.guide;
  return c;
}

// Each camera's frame solved afresh or tracked through its last WCS (full mode: against its
// catalog reference; paper mode: stars only); a rejected tracking refit solves the camera afresh.
std::vector<CameraMatches> measure_cameras(TelescopeUnit& unit, const UnitImpl& impl,
                                           GuideState& state, const GuideRequest& req,
                                           std::vector<core::Result<devices::Frame>>& frames,
                                           GuideIteration& gi) {
  std::vector<CameraMatches> cams;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i]) {
      gi.failed_cameras.push_back(impl.placements[i].camera);
      gi.note +=
          fmt::format("camera {}: {}; ", impl.placements[i].camera, frames[i].error().message);
      continue;
    }
    const devices::Frame& f = *frames[i];
    if (gi.time == core::TimePoint{}) gi.time = f.start;
    CameraMatches cm;
    if (!guide_solve_afresh(state, req.mode, i)) {
      const astrometry::TrackingReference* tr =
          req.mode == GuideMode::kFull ? &*state.camera_reference[i] : nullptr;
      cm = unit.track_camera(f, static_cast<int>(i), *state.camera_wcs[i], tr,
                             guide_tracking_options(state, impl.options.guide, i));
      if (tr == nullptr || cm.solution.solved) {
        cams.push_back(std::move(cm));
        continue;
      }
      gi.note += fmt::format("camera {}: {}: solved afresh; ", f.camera, cm.solution.reason);
    }
    cm = unit.solve_camera(f);
    cm.index = static_cast<int>(i);  // the frame's own slot, whatever its header names
    guide_solved_afresh(state, cm);
    cams.push_back(std::move(cm));
  }
  return cams;
}

// The catalog stars each solved camera without one is to be tracked against (all of them on the
// reference frame), in cams' order.
std::vector<std::optional<astrometry::TrackingReference>> tracking_references(
    const TelescopeUnit& unit, const GuideState& state, std::span<const CameraMatches> cams,
    bool all) {
  std::vector<std::optional<astrometry::TrackingReference>> out(cams.size());
  for (std::size_t k = 0; k < cams.size(); ++k) {
    const CameraMatches& c = cams[k];
    if (!c.solution.solved || !c.wcs) continue;
    if (all || !state.camera_reference[c.index]) out[k] = unit.tracking_reference(c);
  }
  return out;
}

// The first frame after an acquisition: the reference. False (with a note) when the field did
// not solve.
bool set_reference(TelescopeUnit& unit, UnitImpl& impl, GuideState& state, const GuideRequest& req,
                   std::span<const CameraMatches> cams,
                   std::span<const core::Result<devices::Frame>> frames, GuideIteration& gi) {
  const FieldSolution f = impl.combine(cams, state.ref, gi.time);
  gi.field = f;
  std::vector<std::optional<astrometry::TrackingReference>> refs;
  std::vector<std::vector<control::GuideStar>> registered(cams.size());
  if (f.solved) {
    refs = tracking_references(unit, state, cams, true);
    if (req.mode == GuideMode::kPaper)
      for (std::size_t k = 0; k < cams.size(); ++k)
        if (frames[cams[k].index])
          registered[k] = unit.paper_guide_stars(*frames[cams[k].index], cams[k]);
  }
  if (guide_set_reference(state, context_of(impl), req, f, cams, refs, registered)) {
    gi.note += "reference set; ";
    return true;
  }
  gi.note += "field not solved: " + f.reason + "; ";
  return false;
}

// A correction that has not answered by then has hung (UnitOptions::correction_timeout_exptimes).
core::TimePoint correction_deadline(const UnitImpl& impl, const GuideState& state) {
  return impl.executor.now() +
         actor::seconds(impl.options.guide_offset_timeout_s +
                        impl.options.correction_timeout_exptimes * state.exptime_s);
}

// Sends the planned mount offset and K-mirror turn and books what the devices did.
asio::awaitable<void> apply_plan(TelescopeUnit& unit, UnitImpl& impl, GuideState& state,
                                 const GuideRequest& req, const GuidePlan& plan,
                                 GuideIteration& gi) {
  if (plan.send_offset) {
    unit.set_status_bits(kCorrecting, 0);
    devices::MountOffset mo;
    mo.axis_error_arcsec = impl.options.guide.offset_axis_error_arcsec;
    mo.timeout_s = impl.options.guide_offset_timeout_s;
    core::Status os = fill_mount_offset(impl, req.offset_axes, gi.time, state.target,
                                        plan.ra_arcsec, plan.dec_arcsec, mo);
    const core::TimePoint t0 = impl.executor.now();
    if (os) {
      auto off = actor::with_deadline(impl.executor, impl.devices.mount->offset(mo),
                                      correction_deadline(impl, state),
                                      fmt::format("mount {}", impl.devices.telescope));
      os = co_await std::move(off);
    }
    guide_offset_applied(state, plan, os, mo.axis0_arcsec, mo.axis1_arcsec, gi);
    guide_offset_timing(state, os, seconds_since(impl, t0), mo.timeout_s, gi);
  }
  if (plan.send_pa) {
    auto adj = actor::with_deadline(
        impl.executor, correct_kmirror_pa(impl, state.target, plan.pa_deg),
        correction_deadline(impl, state), fmt::format("K-mirror {}", impl.devices.telescope));
    auto as = co_await std::move(adj);
    guide_pa_applied(state, as, impl.executor.now(), impl.options.kmirror_settle_s, gi);
  }
  unit.set_status_bits(0, kCorrecting);
}

// A measured or unmeasured frame's plan and escalation; a clouded frame, and a frame no camera
// delivered (guide_blind_wait), neither escalates nor reverts: its plan is the drift's
// feed-forward.
GuidePlan plan_frame(UnitImpl& impl, GuideState& state, const GuideContext& context,
                     const GuideRequest& req, const GuideMeasurement& m,
                     std::span<const CameraMatches> cams, bool reference_frame,
                     GuideIteration& gi) {
  const core::TimePoint now = impl.executor.now();
  const bool correcting = req.apply_corrections && impl.corrections;
  if (guide_clouded(state, impl.options.guide, cams, m.measured, now, gi)) {
    guide_blind_wait(state, impl.options.guide, false, gi);  // frames came: not blind
    GuidePlan plan = guide_plan_clouded(state, context, req, now, impl.corrections);
    gi.note += plan.note;
    return plan;
  }
  if (guide_blind_wait(state, impl.options.guide, !m.measured && cams.empty(), gi)) {
    GuidePlan plan = guide_plan_clouded(state, context, req, now, impl.corrections);
    gi.note += plan.note;
    return plan;
  }
  GuidePlan plan = guide_plan(state, context, req, m, gi.time, now, impl.corrections);
  gi.note += plan.note;
  if (plan.revert) state.need_acquire = true;
  guide_escalate(state, impl.options.guide, m.measured, reference_frame,
                 plan.revert || plan.over_threshold, correcting, gi);
  return plan;
}

// Whether the unit last slewed to the guide's target at its PA (UnitImpl::pointed), so that
// guide_may_repoint's slew and corrections put the field back where the reference was taken.
bool pointed_at(const UnitImpl& impl, const GuideState& state) {
  return impl.pointed && impl.pointed->target.ra.deg() == state.target.ra.deg() &&
         impl.pointed->target.dec.deg() == state.target.dec.deg() &&
         impl.pointed->pa_deg == state.wanted_pa_deg;
}

// One slew to where the corrections of the last slew's acquisition led (the target shifted by
// its offsets, the K-mirror started at the PA it turned to), the guide's reference kept
// (guide_repointed): what a slew and those corrections did, without their settling twice.
asio::awaitable<core::Status> repoint(TelescopeUnit& unit, UnitImpl& impl, GuideState& state) {
  const UnitImpl::Pointed was = *impl.pointed;
  auto slew = unit.slew_and_settle(shifted(was.target, was.offset_arcsec[0], was.offset_arcsec[1]),
                                   was.pa_deg + was.kmirror_deg);
  if (auto st = co_await std::move(slew); !st) co_return st;
  impl.pointed = was;  // the mount now carries those corrections in its target
  guide_repointed(state, was.offset_arcsec, was.kmirror_deg);
  co_return core::ok();
}

// Re-acquisition (and the first acquisition), or the re-pointing that replaces one after a
// device failed it: kCancelled and failures end the guide.
asio::awaitable<core::Status> reacquire(TelescopeUnit& unit, UnitImpl& impl, GuideState& state,
                                        const GuideRequest& req) {
  if (auto why = guide_give_up(state, impl.options.guide))
    co_return core::fail(ErrorCode::kNotConverged, *why);
  const core::TimePoint t0 = impl.executor.now();
  unit.set_status_bits(kAcquiring | (state.summary.iterations > 0 ? kDrifting : 0u),
                       kGuiding | kPaused);
  if (guide_may_repoint(state, req) && pointed_at(impl, state)) {
    auto r = repoint(unit, impl, state);
    if (auto st = co_await std::move(r); !st) co_return st;
  } else {
    AcquireRequest ar = guide_reacquire_request(state, req, impl.options.guide);
    if (!ar.slew && guide_before_any_acquisition(state))
      impl.pointed = UnitImpl::Pointed{ar.target, ar.pa_deg};  // someone else slewed there
    auto a = acquire_sequence(unit, impl, std::move(ar));
    auto acq = co_await std::move(a);
    if (!acq) co_return tl::unexpected(acq.error());
    guide_acquired(state, *acq);
  }
  if (state.summary.iterations > 0) state.summary.seconds_not_guiding += seconds_since(impl, t0);
  unit.set_status_bits(kGuiding, kAcquiring | kDrifting);
  co_return core::ok();
}

// The requests made while guiding, taken at the start of an iteration.
void take_requests(UnitImpl& impl, GuideState& state) {
  if (impl.pending_pixel) {
    guide_take_pixel(state, *impl.pending_pixel);
    impl.pending_pixel.reset();
  }
  while (!impl.pending_offsets.empty()) {
    const bool remembered = pointed_at(impl, state);
    guide_take_offset(state, impl.pending_offsets.front());
    impl.pending_offsets.pop_front();
    if (remembered) {  // the same corrections put the mount on the moved target too
      impl.pointed->target = state.target;
      impl.pointed->pa_deg = state.wanted_pa_deg;
    }
  }
}

// The iteration's status is taken before `clear` bits are cleared; listeners hear of it after. A
// frame that measured nothing counts as time not guiding from frame_t0 on.
void publish(TelescopeUnit& unit, UnitImpl& impl, GuideState& state, GuideIteration& gi,
             core::TimePoint frame_t0, std::uint32_t clear = 0) {
  if (!gi.measured) state.summary.seconds_not_guiding += seconds_since(impl, frame_t0);
  gi.status = unit.status();
  state.summary.iterations = gi.iteration;
  unit.set_status_bits(0, clear);
  if (impl.iteration_cb) impl.iteration_cb(gi);
}

// Whether the devices a re-acquisition moves (the mount, the K-mirror) answer a status, each
// within `within_s`.
asio::awaitable<bool> movers_answer(UnitImpl& impl, double within_s) {
  const core::TimePoint deadline = impl.executor.now() + actor::seconds(within_s);
  auto m = actor::with_deadline(impl.executor, impl.devices.mount->status(), deadline, "mount");
  if (!co_await std::move(m)) co_return false;
  if (!impl.devices.kmirror) co_return true;
  auto k = actor::with_deadline(impl.executor, impl.devices.kmirror->status(), deadline, "kmirror");
  co_return static_cast<bool>(co_await std::move(k));
}

// A device failed the re-acquisition started at `t0`: waits the back-off, probing the mount and
// K-mirror every exposure time, and ends the wait early when one that did not answer answers
// again (a stop ends it too; the loop then sees it); then publishes the iteration, unmeasured,
// with why (the operator's measured_pointing note).
asio::awaitable<void> retry_later(TelescopeUnit& unit, UnitImpl& impl, GuideState& state,
                                  std::uint64_t iter, core::TimePoint t0, const core::Error& error,
                                  double backoff_s) {
  unit.set_status_bits(kPaused, 0);
  GuideIteration gi;
  gi.iteration = iter;
  gi.time = t0;
  gi.note =
      fmt::format("re-acquisition failed: {}; retry {} of {} in {:.0f} s; ", error.message,
                  state.device_failures_in_a_row, impl.options.guide.max_device_retries, backoff_s);
  const core::TimePoint until = impl.executor.now() + actor::seconds(backoff_s);
  auto baseline = movers_answer(impl, state.exptime_s);
  bool answered_before = co_await std::move(baseline);
  while (impl.executor.now() < until && unit.check_stop()) {
    const double left = std::chrono::duration<double>(until - impl.executor.now()).count();
    const double every = std::min(state.exptime_s, impl.options.guide.device_probe_s);
    auto w = actor::sleep_for(impl.executor, actor::seconds(std::min(every, left)));
    co_await std::move(w);
    if (!unit.check_stop() || impl.executor.now() >= until) break;
    auto probe = movers_answer(impl, state.exptime_s);
    const bool answers = co_await std::move(probe);
    if (answers && !answered_before) {
      gi.note += fmt::format("the devices answer again: retrying after {:.0f} s; ",
                             seconds_since(impl, t0));
      break;
    }
    answered_before = answers;
  }
  publish(unit, impl, state, gi, t0);
}

// Why the guide ends after this frame: clouds or cameras that delivered nothing for longer than
// the loop waits for them.
std::optional<core::Error> waited_too_long(const UnitImpl& impl, const GuideState& state,
                                           const GuideIteration& gi) {
  const core::TimePoint now = impl.executor.now();
  if (auto why = guide_cloud_give_up(state, impl.options.guide, now))
    return core::Error{ErrorCode::kNotConverged, *why};
  if (auto why = guide_blind_give_up(state, impl.options.guide, now))
    return core::Error{ErrorCode::kUnavailable, *why + ": " + gi.note};
  return std::nullopt;
}

// Cameras that fail at once are asked again an exposure time after the frame began, not at once.
asio::awaitable<void> pace_blind_frame(UnitImpl& impl, const GuideState& state,
                                       core::TimePoint frame_t0) {
  if (state.blind_frames_in_a_row == 0) co_return;
  auto w = actor::sleep_until(impl.executor, frame_t0 + actor::seconds(state.exptime_s));
  co_await std::move(w);
}

// A frame on which no reference could be set: paused; escalates unless no camera delivered it
// (then it waits, paced, as any such frame); the error that ends the guide, if any.
asio::awaitable<std::optional<core::Error>> reference_unset(TelescopeUnit& unit, UnitImpl& impl,
                                                            GuideState& state,
                                                            const GuideRequest& req, bool blind,
                                                            GuideIteration& gi,
                                                            core::TimePoint frame_t0) {
  unit.set_status_bits(kPaused, 0);
  if (!guide_blind_wait(state, impl.options.guide, blind, gi))
    guide_escalate(state, impl.options.guide, false, true, false,
                   req.apply_corrections && impl.corrections, gi);
  auto e = waited_too_long(impl, state, gi);
  publish(unit, impl, state, gi, frame_t0, kProcessing);
  if (e) co_return e;
  auto pace = pace_blind_frame(impl, state, frame_t0);
  co_await std::move(pace);
  co_return std::nullopt;
}

}  // namespace

asio::awaitable<core::Result<GuideSummary>> guide_sequence(TelescopeUnit& unit, UnitImpl& impl,
                                                           GuideRequest req) {
  if (auto s = req.validate(); !s) co_return tl::unexpected(s.error());
  auto ref = reference_pixel_for(impl, req.reference_pixel, req.fiber);
  if (!ref) co_return tl::unexpected(ref.error());
  const core::TimePoint t_start = impl.executor.now();
  const GuideContext context = context_of(impl);
  GuideState state(req, impl.options.guide, *ref, impl.placements.size());
  for (std::uint64_t iter = 1;; ++iter) {
    auto end = guide_end_reason(req, iter, seconds_since(impl, t_start));
    if (!unit.check_stop() || impl.stop_soft) end = "stopped";
    if (end) {
      state.summary.end_reason = *end;
      break;
    }
    take_requests(impl, state);
    if (state.need_acquire) {
      const core::TimePoint acq_t0 = impl.executor.now();
      auto a = reacquire(unit, impl, state, req);
      if (auto st = co_await std::move(a); !st) {
        if (st.error().code == ErrorCode::kCancelled) {
          state.summary.end_reason = "stopped";
          break;
        }
        auto backoff = guide_retry_after(state, impl.options.guide, st.error());
        if (!backoff) co_return tl::unexpected(st.error());
        auto w = retry_later(unit, impl, state, iter, acq_t0, st.error(), *backoff);
        co_await std::move(w);
        continue;
      }
    }
    unit.set_status_bits(kGuiding, 0);
    const core::TimePoint frame_t0 = impl.executor.now();
    GuideIteration gi;
    gi.iteration = iter;
    gi.mode = req.mode;
    gi.note = std::exchange(state.next_note, {});
    auto exp = unit.expose_all({state.exptime_s, devices::ImageType::kObject});
    auto frames = co_await std::move(exp);
    if (!unit.check_stop()) {
      state.summary.end_reason = "stopped";
      break;
    }
    unit.set_status_bits(kProcessing, 0);
    auto cams = measure_cameras(unit, impl, state, req, frames, gi);
    if (gi.time == core::TimePoint{}) gi.time = frame_t0;  // no frame delivered
    const bool reference_frame = !state.have_reference;
    if (reference_frame && !set_reference(unit, impl, state, req, cams, frames, gi)) {
      auto unset = reference_unset(unit, impl, state, req, cams.empty(), gi, frame_t0);
      if (auto e = co_await std::move(unset)) co_return tl::unexpected(std::move(*e));
      continue;
    }
    GuideMeasurement m;
    if (reference_frame)
      m = guide_measure_reference(state);
    else if (req.mode == GuideMode::kFull)
      m = guide_measure_full(state, context, cams, tracking_references(unit, state, cams, false),
                             gi);
    else
      m = guide_measure_paper(state, context, cams, gi);
    unit.set_status_bits(0, kProcessing);
    guide_record(state, m, req.mode, reference_frame, gi);
    unit.set_status_bits(m.measured ? 0u : kPaused, m.measured ? kPaused : 0u);
    const GuidePlan plan = plan_frame(impl, state, context, req, m, cams, reference_frame, gi);
    if (auto e = waited_too_long(impl, state, gi)) {
      publish(unit, impl, state, gi, frame_t0);
      co_return tl::unexpected(std::move(*e));
    }
    auto apply = apply_plan(unit, impl, state, req, plan, gi);
    co_await std::move(apply);
    publish(unit, impl, state, gi, frame_t0);
    auto pace = pace_blind_frame(impl, state, frame_t0);
    co_await std::move(pace);
  }
  unit.set_status_bits(0, kGuiding | kPaused | kStopping);
  co_return guide_summary(state);
}

asio::awaitable<core::Result<GuideSummary>> TelescopeUnit::guide(GuideRequest request) {
  if (auto s = request.validate(); !s) co_return tl::unexpected(s.error());
  auto guard = begin_sequence(request.acquire ? kAcquiring : kGuiding);
  if (!guard) co_return tl::unexpected(guard.error());
  auto body = guide_sequence(*this, *impl_, std::move(request));
  auto r = co_await run_cancellable(std::move(body));
  if (!r) refuse_or_fail(*guard, r.error());
  co_return r;
}

}  // namespace lvmagp::agp
