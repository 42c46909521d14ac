// agp/pointing_run.cpp: the pointing run's coroutine; the rules are agp/pointing_run.hpp's.
#include "agp/pointing_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <tuple>

#include <fmt/format.h>

#include "agp/acquisition.hpp"
#include "core/observed.hpp"
#include "core/percentile.hpp"
#include "optics/siderostat.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {

using core::ErrorCode;
using core::fail;

core::Status PointingRunRequest::validate() const {
  auto bad = [](const std::string& m) { return fail(ErrorCode::kInvalidArgument, m); };
  if (stars < 4 || stars > 500)
    return bad(fmt::format("stars is {}, must be in [4, 500] (a model needs 4 points)", stars));
  if (validation < 0 || validation > 500)
    return bad(fmt::format("validation is {}, must be in [0, 500]", validation));
  if (!(exptime_s > 0.0 && exptime_s <= 600.0))
    return bad(fmt::format("exptime_s is {}, must be in (0, 600]", exptime_s));
  if (!(min_altitude_deg >= 20.0 && min_altitude_deg < max_altitude_deg &&
        max_altitude_deg <= 85.0))
    return bad(fmt::format("altitudes [{}, {}] deg must satisfy 20 <= min < max <= 85",
                           min_altitude_deg, max_altitude_deg));
  if (!std::isfinite(phase_deg)) return bad("phase_deg is not finite");
  if (!(seconds_per_target > 0.0 && seconds_per_target <= 3600.0))
    return bad(fmt::format("seconds_per_target is {}, must be in (0, 3600]", seconds_per_target));
  for (const auto* list : {&model_targets, &validation_targets})
    for (const core::SkyPosition& t : *list)
      if (!std::isfinite(t.ra.deg()) || !(std::abs(t.dec.deg()) <= 90.0))
        return bad(
            fmt::format("target RA {} Dec {} deg is not a sky position", t.ra.deg(), t.dec.deg()));
  if (!model_targets.empty() && static_cast<int>(model_targets.size()) < stars)
    return bad(fmt::format("{} model targets for {} stars", model_targets.size(), stars));
  return core::ok();
}

std::pair<double, double> pointing_target_altaz(const PointingRunRequest& r, int i) {
  // Golden-angle steps in azimuth and a low-discrepancy sequence in sin(altitude), so any
  // prefix of the list covers the sky about evenly (equal areas per point).
  constexpr double kGoldenAngle = 137.50776405003785, kGoldenFraction = 0.6180339887498949;
  const double az = std::fmod(r.phase_deg + kGoldenAngle * i, 360.0);
  const double s0 = std::sin(r.min_altitude_deg * std::numbers::pi / 180.0);
  const double s1 = std::sin(r.max_altitude_deg * std::numbers::pi / 180.0);
  const double f = std::fmod(kGoldenFraction * (i + 0.5) + r.phase_deg / 360.0, 1.0);
  const double alt = std::asin(s0 + (s1 - s0) * f) * 180.0 / std::numbers::pi;
  return {az < 0.0 ? az + 360.0 : az, alt};
}

core::Result<PointingTargets> pointing_targets(const PointingRunRequest& r, const core::Site& site,
                                               core::TimePoint start) {
  if (auto s = r.validate(); !s) return tl::unexpected(s.error());
  PointingTargets out;
  auto fill = [&](std::vector<core::SkyPosition>& list, const PointingRunRequest& spiral, int n,
                  int first_slot) -> core::Status {
    for (int i = 0; i < 2 * n + 10; ++i) {
      const auto [az, alt] = pointing_target_altaz(spiral, i);
      const auto when =
          start + std::chrono::duration_cast<core::Duration>(
                      std::chrono::duration<double>((first_slot + i) * r.seconds_per_target));
      auto time = core::Time::from_time_point(when);
      if (!time) return tl::unexpected(time.error());
      auto icrs =
          core::observed_to_icrs(core::AzAlt{core::Angle::from_deg(az), core::Angle::from_deg(alt)},
                                 *time, site, core::ObservingConditions::for_site(site));
      if (!icrs) return tl::unexpected(icrs.error());
      list.push_back(*icrs);
    }
    return core::ok();
  };
  if (auto s = fill(out.model, r, r.stars, 0); !s) return tl::unexpected(s.error());
  PointingRunRequest fresh = r;
  fresh.phase_deg = r.phase_deg + 191.0;  // between the model's targets
  if (auto s = fill(out.validation, fresh, r.validation, r.stars); !s)
    return tl::unexpected(s.error());
  return out;
}

namespace {

core::Result<core::ObservationContext> context_at(const TelescopeUnit& unit, core::TimePoint t) {
  auto time = core::Time::from_time_point(t);
  if (!time) return tl::unexpected(time.error());
  const core::Site& site = unit.config().site;
  return core::ObservationContext::make(*time, site, core::ObservingConditions::for_site(site));
}

// The mean of the frames' BENTEMPI cards; NaN when none has one.
double bench_temperature(const std::vector<devices::Frame>& frames) {
  double sum = 0.0;
  int n = 0;
  for (const devices::Frame& f : frames)
    if (auto t = f.header.get_double("BENTEMPI"); t && std::isfinite(*t)) {
      sum += *t;
      ++n;
    }
  return n > 0 ? sum / n : std::nan("");
}

// Slew to the target, derotate, settle, expose, solve; the mount's reading at the exposure.
asio::awaitable<core::Result<PointingVisit>> visit(TelescopeUnit& unit, const PointingRunRequest& r,
                                                   core::SkyPosition target) {
  devices::TelescopeDevices& dev = unit.devices();
  PointingVisit v;
  v.target = target;
  auto slew = unit.slew_and_settle(target, 0.0);
  if (auto st = co_await std::move(slew); !st) co_return tl::unexpected(st.error());
  auto exp = unit.expose_all({r.exptime_s, devices::ImageType::kObject});
  auto frames_r = co_await std::move(exp);
  if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());
  auto ms = dev.mount->status();
  auto mount = co_await std::move(ms);
  if (!mount) co_return tl::unexpected(mount.error());
  v.axis0_deg = mount->axis0.position_deg;
  v.axis1_deg = mount->axis1.position_deg;
  v.altitude_deg = mount->altitude.deg();
  v.azimuth_deg = mount->azimuth.deg();
  std::vector<devices::Frame> frames;
  for (auto& f : frames_r)
    if (f) frames.push_back(std::move(*f));
  v.temperature_degc = bench_temperature(frames);
  const FieldSolution field = unit.solve_field(frames, unit.telescope_config().ifu_pixel);
  v.time = field.time;
  v.solved = field.solved;
  v.reason = field.solved ? "" : (field.reason.empty() ? "no frame" : field.reason);
  if (v.solved) {
    v.solved_position = field.pointing;
    v.error_arcsec =
        core::separation(target.ra, target.dec, field.pointing.ra, field.pointing.dec).arcsec();
  }
  co_return v;
}

// Visits `targets` in order until `wanted` have solved: the visits, and the count of targets the
// mount refused (an axis or altitude limit) in `skipped`.
asio::awaitable<core::Result<std::vector<PointingVisit>>> visit_many(
    TelescopeUnit& unit, const PointingRunRequest& r, const std::vector<core::SkyPosition>& targets,
    int wanted, int& skipped, bool add_to_model) {
  std::vector<PointingVisit> out;
  int solved = 0;
  for (std::size_t i = 0; solved < wanted && i < targets.size(); ++i) {
    if (auto s = unit.check_stop(); !s) co_return tl::unexpected(s.error());
    auto op = visit(unit, r, targets[i]);
    auto v = co_await std::move(op);
    if (!v && v.error().code == ErrorCode::kOutOfRange) {
      ++skipped;
      continue;
    }
    if (!v) co_return tl::unexpected(v.error());
    if (v->solved && add_to_model) {
      auto add = unit.devices().mount->model_add_point(v->solved_position);
      if (auto m = co_await std::move(add); !m) co_return tl::unexpected(m.error());
    }
    solved += v->solved ? 1 : 0;
    out.push_back(std::move(*v));
  }
  co_return out;
}

// Our fit of the solved points: the mechanical axes the mount reported, geometric, against the
// observed direction of the solved place at the exposure.
core::Result<control::PointingFit> fit_points(const TelescopeUnit& unit,
                                              const std::vector<PointingVisit>& points) {
  const optics::Siderostat siderostat;
  std::vector<control::PointingSample> samples;
  for (const PointingVisit& v : points) {
    if (!v.solved) continue;
    auto ctx = context_at(unit, v.time);
    if (!ctx) return tl::unexpected(ctx.error());
    auto place = ctx->icrs_to_observed(core::IcrsStar{v.solved_position.ra, v.solved_position.dec});
    if (!place) return tl::unexpected(place.error());
    const optics::SiderostatAxes mech{core::Angle::from_deg(v.axis0_deg),
                                      core::Angle::from_deg(v.axis1_deg)};
    samples.push_back({siderostat.from_mechanical(mech),
                       optics::direction_from_altaz(place->az, place->alt), v.temperature_degc});
  }
  return control::fit_pointing_model(siderostat, samples);
}

// rms and 95th percentile of the solved visits' errors.
std::pair<double, double> error_stats(const std::vector<PointingVisit>& visits) {
  std::vector<double> e;
  for (const PointingVisit& v : visits)
    if (v.solved) e.push_back(v.error_arcsec);
  if (e.empty()) return {std::nan(""), std::nan("")};
  double s2 = 0.0;
  for (double x : e) s2 += x * x;
  return {std::sqrt(s2 / static_cast<double>(e.size())), core::percentile(e, 0.95)};
}

asio::awaitable<core::Result<PointingRunResult>> run(TelescopeUnit& unit, PointingRunRequest r) {
  const core::TimePoint t0 = unit.executor().now();
  PointingRunResult out;
  devices::Mount& mount = *unit.devices().mount;
  auto clear = mount.model_clear();
  if (auto m = co_await std::move(clear); !m)
    co_return fail(m.error().code,
                   "pointing run: the mount's model cannot be cleared: " + m.error().message);
  if (r.model_targets.empty() || r.validation_targets.empty()) {
    auto t = pointing_targets(r, unit.config().site, t0);
    if (!t) co_return tl::unexpected(t.error());
    if (r.model_targets.empty()) r.model_targets = std::move(t->model);
    if (r.validation_targets.empty()) r.validation_targets = std::move(t->validation);
  }
  auto pts = visit_many(unit, r, r.model_targets, r.stars, out.skipped, true);
  auto points = co_await std::move(pts);
  if (!points) co_return tl::unexpected(points.error());
  out.points = std::move(*points);
  auto fit = fit_points(unit, out.points);
  if (!fit) co_return fail(fit.error().code, "pointing run: " + fit.error().message);
  out.fit = std::move(*fit);
  out.rms_before_arcsec = out.fit.rms_before_arcsec;
  out.rms_after_arcsec = out.fit.rms_arcsec;
  auto st = mount.status();
  if (auto s = co_await std::move(st)) out.mount_model = s->model;
  auto val = visit_many(unit, r, r.validation_targets, r.validation, out.skipped, false);
  auto validation = co_await std::move(val);
  if (!validation) co_return tl::unexpected(validation.error());
  out.validation = std::move(*validation);
  std::tie(out.validation_rms_arcsec, out.validation_p95_arcsec) = error_stats(out.validation);
  out.seconds = std::chrono::duration<double>(unit.executor().now() - t0).count();
  co_return out;
}

}  // namespace

asio::awaitable<core::Result<PointingRunResult>> pointing_run(TelescopeUnit& unit,
                                                              PointingRunRequest request) {
  if (auto s = request.validate(); !s) co_return tl::unexpected(s.error());
  auto guard = unit.begin_sequence(kAcquiring);
  if (!guard) co_return tl::unexpected(guard.error());
  auto body = run(unit, request);
  auto r = co_await unit.run_cancellable(std::move(body));
  if (!r && r.error().code != ErrorCode::kCancelled) guard->fail();
  co_return r;
}

namespace {
actor::Json finite_or_null(double v) {
  return std::isfinite(v) ? actor::Json(v) : actor::Json();
}
}  // namespace

actor::Json pointing_run_json(const std::string& telescope, const PointingRunResult& r) {
  using actor::Json;
  Json terms = Json::object(), sigmas = Json::object(), dropped = Json::array();
  for (const control::PointingTermReport& t : r.fit.report) {
    if (!t.used) {
      dropped.push_back(t.name);
      continue;
    }
    terms[t.name] = t.value_arcsec;
    sigmas[t.name] = t.sigma_arcsec;
  }
  Json points = Json::array();
  int solved = 0, unsolved = 0, validated = 0;
  for (const PointingVisit& v : r.points) {
    if (!v.solved) {
      ++unsolved;
      continue;
    }
    // The fit's residual of this point (the fit took the solved points in this order).
    const double residual = static_cast<std::size_t>(solved) < r.fit.residual_arcsec.size()
                                ? r.fit.residual_arcsec[static_cast<std::size_t>(solved)]
                                : std::nan("");
    ++solved;
    auto t = core::Time::from_time_point(v.time);
    auto iso = t ? t->to_iso(1) : core::Result<std::string>("");
    points.push_back(Json::array({iso ? *iso : "", v.target.ra.deg(), v.target.dec.deg(),
                                  v.solved_position.ra.deg(), v.solved_position.dec.deg(),
                                  v.axis0_deg, v.axis1_deg, v.error_arcsec,
                                  finite_or_null(residual), finite_or_null(v.temperature_degc)}));
  }
  for (const PointingVisit& v : r.validation) (v.solved ? validated : unsolved) += 1;
  return Json{{"telescope", telescope},
              {"stars", solved},
              {"terms", terms},
              {"sigmas", sigmas},
              {"dropped", dropped},
              {"rms_before_arcsec", r.rms_before_arcsec},
              {"rms_after_arcsec", r.rms_after_arcsec},
              {"sigma_arcsec", r.fit.sigma_arcsec},
              {"validation_rms_arcsec", finite_or_null(r.validation_rms_arcsec)},
              {"validation_p95_arcsec", finite_or_null(r.validation_p95_arcsec)},
              {"validated", validated},
              {"skipped", r.skipped},
              {"unsolved", unsolved},
              {"mount_model", Json{{"filename", r.mount_model.filename},
                                   {"num_points_total", r.mount_model.num_points_total},
                                   {"num_points_enabled", r.mount_model.num_points_enabled},
                                   {"rms_error_arcsec", r.mount_model.rms_error_arcsec}}},
              {"reference_temperature_degc", finite_or_null(r.fit.reference_temperature_degc)},
              {"seconds", r.seconds},
              {"points", points}};
}

}  // namespace lvmagp::agp
