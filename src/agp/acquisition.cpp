// agp/acquisition.cpp: field acquisition (Reqs. 9, 11, 12): slew, derotate, settle, expose all
// cameras, solve into one full-frame solution, offset the mount and the K-mirror, iterate.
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

std::array<double, 2> sky_error_arcsec(core::SkyPosition target, core::SkyPosition pointing) {
  astrometry::TangentPlane tp(pointing.ra.deg(), pointing.dec.deg());
  double xi = 0, eta = 0;
  if (!tp.sky_to_plane(target.ra.deg(), target.dec.deg(), xi, eta)) return {NAN, NAN};
  return {xi * 3600.0, eta * 3600.0};
}

core::Result<std::array<double, 2>> reference_pixel_for(
    const UnitImpl& impl, const std::optional<std::array<double, 2>>& explicit_pixel,
    const std::string& fiber) {
  if (explicit_pixel) return *explicit_pixel;
  if (!fiber.empty()) {
    if (!impl.devices.fiber_selector)
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("telescope {} has no fiber selector (fiber '{}')",
                              impl.devices.telescope, fiber));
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
  const optics::FullFrame ff;
  return std::array<double, 2>{ff.centre_x, ff.centre_z};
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

// The sky position `offset_arcsec` (east, north) away from `p` on the tangent plane.
core::SkyPosition shifted(core::SkyPosition p, double east_arcsec, double north_arcsec) {
  astrometry::TangentPlane tp(p.ra.deg(), p.dec.deg());
  double ra = 0, dec = 0;
  tp.plane_to_sky(east_arcsec / 3600.0, north_arcsec / 3600.0, ra, dec);
  return {core::Angle::from_deg(ra), core::Angle::from_deg(dec)};
}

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

asio::awaitable<core::Result<AcquisitionResult>> acquire_sequence(TelescopeUnit& unit,
                                                                  UnitImpl& impl,
                                                                  AcquireRequest req) {
  if (auto s = req.validate(); !s) co_return tl::unexpected(s.error());
  auto ref = reference_pixel_for(impl, req.reference_pixel, req.fiber);
  if (!ref) co_return tl::unexpected(ref.error());
  const core::TimePoint t0 = impl.executor.now();
  if (auto s = check_altitude(impl, req.target, t0); !s) co_return tl::unexpected(s.error());
  const double tol = req.tolerance_arcsec > 0 ? req.tolerance_arcsec
                                              : impl.config.thresholds.acquisition_tolerance_arcsec;
  devices::Mount& mount = *impl.devices.mount;

  AcquisitionResult result;
  result.reference_pixel = *ref;
  unit.set_status_bits(kAcquiring, 0);

  if (!req.fiber.empty()) {
    auto mv = impl.devices.fiber_selector->move_to(req.fiber);
    auto st = co_await std::move(mv);
    if (!st) co_return tl::unexpected(st.error());
  }
  if (req.slew) {
    unit.set_status_bits(kSlewing, 0);
    auto go = mount.goto_ra_dec_j2000(req.target);
    auto st = co_await std::move(go);
    if (!st) co_return tl::unexpected(st.error());
    if (impl.devices.kmirror) {
      auto km = impl.devices.kmirror->slew_start(req.target, req.pa_deg);
      auto ks = co_await std::move(km);
      if (!ks) co_return tl::unexpected(ks.error());
    }
    auto settle =
        mount.wait_settled(impl.options.settle_axis_error_arcsec, impl.options.settle_timeout_s);
    auto ss = co_await std::move(settle);
    unit.set_status_bits(0, kSlewing);
    if (!ss && ss.error().code != ErrorCode::kTimeout) co_return tl::unexpected(ss.error());
  }
  if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());

  double off_e = 0, off_n = 0;  // offsets sent so far, on sky
  // The unguided drift (LVM: ~0.1"/s) moves the pointing between a solve and the next exposure:
  // one fit through every solved step (control::DriftFit), req.drift_exposures of them at each
  // pointing; each correction then leads it to the middle of the next exposure.
  control::DriftFit drift(impl.options.acquisition_drift);
  constexpr int kMaxUnsolvedInARow = 3;
  int unsolved_in_a_row = 0;
  int solved_here = 0;  // solved exposures since the last correction
  for (;;) {
    AcquisitionStep step;
    step.iteration = result.corrections;
    auto exp = unit.expose_all({req.exptime_s, devices::ImageType::kObject});
    auto frames_r = co_await std::move(exp);
    if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());
    std::vector<devices::Frame> frames;
    std::string failed;
    for (auto& f : frames_r) {
      if (f)
        frames.push_back(std::move(*f));
      else
        failed += (failed.empty() ? "" : "; ") + f.error().message;
    }
    auto ms = mount.status();
    auto mstate = co_await std::move(ms);
    unit.set_status_bits(kProcessing, 0);
    step.field = unit.solve_field(frames, *ref);
    unit.set_status_bits(0, kProcessing);
    step.time = step.field.time;
    step.commanded = shifted(req.target, off_e, off_n);
    if (mstate) step.reported = mstate->j2000;
    if (!step.field.solved && step.field.reason.empty()) step.field.reason = failed;
    bool done = false;
    if (step.field.solved) {
      auto e = sky_error_arcsec(req.target, step.field.pointing);
      step.error_ra_arcsec = e[0];
      step.error_dec_arcsec = e[1];
      step.error_arcsec = std::hypot(e[0], e[1]);
      step.pa_error_deg = core::Angle::from_deg(step.field.pa_deg - req.pa_deg).wrap_pm180().deg();
      PointingRecord rec;
      rec.time = step.time;
      rec.commanded = step.commanded;
      rec.solved = step.field.pointing;
      if (mstate) {
        rec.altitude = mstate->altitude;
        rec.azimuth = mstate->azimuth;
        rec.axis0_deg = mstate->axis0.position_deg;
        rec.axis1_deg = mstate->axis1.position_deg;
      }
      impl.records.push_back(rec);
      const bool pa_ok =
          !impl.devices.kmirror || std::abs(step.pa_error_deg) <= req.pa_tolerance_deg;
      result.final_error_arcsec = step.error_arcsec;
      result.final_pa_error_deg = step.pa_error_deg;
      done = step.error_arcsec <= tol && pa_ok;
      result.converged = done;
    }
    // An unsolved frame (clouds, a failed solve) costs an exposure, not a correction; three in a
    // row end the acquisition.
    unsolved_in_a_row = step.field.solved ? 0 : unsolved_in_a_row + 1;
    const bool last =
        done || result.corrections >= req.max_iterations || unsolved_in_a_row >= kMaxUnsolvedInARow;
    const core::TimePoint mid =
        step.field.time + std::chrono::duration_cast<core::Duration>(
                              std::chrono::duration<double>(0.5 * req.exptime_s));
    if (step.field.solved) {
      drift.measured(mid, step.error_ra_arcsec, step.error_dec_arcsec);
      ++solved_here;
    }
    if (!last && step.field.solved && solved_here >= req.drift_exposures) {
      unit.set_status_bits(kCorrecting, 0);
      // PA first: the K-mirror's running trajectory keeps offset_angle; turning it by -error
      // removes the error (sky deg), applied segment_min_num trajectory segments ahead.
      if (impl.devices.kmirror && std::abs(step.pa_error_deg) > req.pa_tolerance_deg) {
        auto pa = correct_kmirror_pa(impl, req.target, step.pa_error_deg);
        auto applied = co_await std::move(pa);
        if (applied) {
          step.kmirror_adjust_deg = *applied;
          auto w = actor::sleep_for(impl.executor, actor::seconds(kKMirrorSettleS));
          co_await std::move(w);
        }
      }
      // Translation: move the pointing by (target - solved) on the sky, less the drift expected
      // until the middle of the next exposure, which starts kOffsetSettleS after the offset is
      // sent (small offsets settle in 0-1 s; an exposure started at once would come up to a
      // second early, 0.1" of drift off the lead). A large offset settles for longer (a 5' one
      // ~8 s): then a top-up of the same correction, computed when it is done, leads the drift
      // of that time too (0.14"/s x 7 s left 0.8" to the next correction).
      constexpr double kOffsetSettleS = 1.0;
      double sent_e = 0.0, sent_n = 0.0;
      for (int part = 0; part < 2; ++part) {
        const core::TimePoint sent = impl.executor.now();
        const auto predicted =
            drift.predict(sent + actor::seconds(kOffsetSettleS + 0.5 * req.exptime_s));
        if (part == 1 && std::hypot(predicted[0], predicted[1]) < 0.02) break;
        devices::MountOffset mo;
        mo.axis_error_arcsec = impl.options.settle_axis_error_arcsec;
        mo.timeout_s = impl.options.settle_timeout_s;
        if (auto fs = fill_mount_offset(impl, req.offset_axes, sent, step.field.pointing,
                                        predicted[0], predicted[1], mo);
            !fs)
          co_return tl::unexpected(fs.error());
        auto off = mount.offset(mo);
        auto os = co_await std::move(off);
        if (!os) co_return tl::unexpected(os.error());
        drift.corrected(predicted[0], predicted[1]);
        sent_e += predicted[0];
        sent_n += predicted[1];
        const auto left = sent + actor::seconds(kOffsetSettleS) - impl.executor.now();
        if (left > core::Duration::zero()) {
          auto w = actor::sleep_for(impl.executor, left);
          co_await std::move(w);
          break;
        }
        if (!drift.velocity()) break;
      }
      step.offset_ra_arcsec = sent_e;
      step.offset_dec_arcsec = sent_n;
      off_e += sent_e;
      off_n += sent_n;
      solved_here = 0;
      unit.set_status_bits(0, kCorrecting);
      ++result.corrections;
    }
    result.steps.push_back(step);
    if (impl.step_cb) impl.step_cb(step);
    if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());
    if (last) break;
  }
  result.drift_arcsec_per_s = drift.velocity();
  unit.set_status_bits(0, kAcquiring);
  result.seconds = std::chrono::duration<double>(impl.executor.now() - t0).count();
  co_return result;
}

asio::awaitable<core::Result<AcquisitionResult>> TelescopeUnit::acquire(AcquireRequest request) {
  if (auto s = request.validate(); !s) co_return tl::unexpected(s.error());
  auto guard = begin_sequence(kAcquiring);
  if (!guard) co_return tl::unexpected(guard.error());
  auto body = acquire_sequence(*this, *impl_, std::move(request));
  auto r = co_await run_cancellable(std::move(body));
  if (!r && r.error().code != ErrorCode::kCancelled && r.error().code != ErrorCode::kOutOfRange &&
      r.error().code != ErrorCode::kInvalidArgument && r.error().code != ErrorCode::kNotFound)
    guard->fail();
  co_return r;
}

}  // namespace lvmagp::agp
