#include "agp/guider_actor.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "agp/guider_products.hpp"
#include "agp/ifu_calibration.hpp"
#include "agp/pointing_run.hpp"
#include "astrometry/catalog.hpp"
#include "core/observed.hpp"
#include "core/time.hpp"
#include "image/select.hpp"

// GCC 12 at -O2 inlines asio's awaitable frame deallocation into callers and then warns that the
// class-specific operator delete does not match the global new (a false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace lvmagp::agp {

using actor::CommandContext;
using actor::Json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Json finite_or_null(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

std::string hex_status(std::uint32_t s) {
  return fmt::format("0x{:x}", s);
}

// lvmguider's GuiderStatus has the bits IDLE .. DRIFTING only, and gort reads `status` with a
// strict Flag: an unknown bit fails it. This project's own states map onto lvmguider's (stars
// lost while guiding is DRIFTING; a slew or a focus sweep with no frame is WAITING); every label
// stays in status_labels.
std::uint32_t lvmguider_status(std::uint32_t s) {
  constexpr std::uint32_t kLvmguiderBits = (kDrifting << 1) - 1;
  std::uint32_t out = s & kLvmguiderBits;
  if (s & kPaused) out |= kDrifting;
  if (out == 0) out = kWaiting;
  return out;
}

Json status_keywords(std::uint32_t s) {
  return Json{{"status", hex_status(lvmguider_status(s))}, {"status_labels", status_labels(s)}};
}

// Dec within [-90, 90], RA and PA finite: the actor's own check before anything moves.
core::Status check_target(double ra, double dec, double pa) {
  if (!std::isfinite(ra) || !std::isfinite(dec) || !std::isfinite(pa))
    return core::fail(core::ErrorCode::kInvalidArgument, "RA, Dec and PA must be finite");
  if (dec < -90.0 || dec > 90.0)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("Dec {} deg is outside [-90, 90]", dec));
  return core::ok();
}

core::SkyPosition sky(double ra_deg, double dec_deg) {
  return core::SkyPosition{
      core::Angle::from_deg(std::fmod(std::fmod(ra_deg, 360.0) + 360.0, 360.0)),
      core::Angle::from_deg(dec_deg)};
}

Json focus_step_keyword(const FocusStep& s) {
  return Json{{"focus", s.position_dt},
              {"n_sources", s.n_stars},
              {"fwhm", finite_or_null(s.fwhm_arcsec)},
              {"fwhm_error", finite_or_null(s.fwhm_error_arcsec)},
              {"sweep", s.sweep}};
}

std::string to_string_model(control::FocusCurveModel m) {
  return m == control::FocusCurveModel::kQuadratic ? "parabola" : "hyperbola";
}

// The last sweep's fitted curve sampled over the sweep, for a plot (the curve's parameters are
// the fit's; its samples need no knowledge of the model).
Json focus_curve_keyword(const control::FocusFit& fit) {
  constexpr int kSamples = 41;
  Json points = Json::array();
  const double lo = fit.sweep_min_dt;
  const double hi = fit.sweep_max_dt;
  if (fit.n_used > 0 && hi > lo)
    for (int i = 0; i < kSamples; ++i) {
      const double x = lo + (hi - lo) * i / (kSamples - 1);
      const double y = fit.evaluate(x);
      if (std::isfinite(y)) points.push_back(Json::array({x, y}));
    }
  return Json{{"model", to_string_model(fit.model)}, {"ok", fit.ok()}, {"points", points}};
}

// One camera's detections on a guide frame, 0-based pixels as the frame is stored (FITS x - 1,
// y - 1), with whether each was matched, and the reference pixel in the same pixels (off the
// frame when it does not fall on the camera).
Json sources_keyword(const CameraSolution& c, std::uint64_t seqno) {
  Json xy = Json::array();
  for (const auto& s : c.sources)
    xy.push_back(Json::array({std::round((s.x_px - 1.0) * 100.0) / 100.0,
                              std::round((s.y_px - 1.0) * 100.0) / 100.0, std::round(s.flux),
                              s.used ? 1 : 0}));
  Json target = nullptr;
  if (c.target_px) target = Json::array({(*c.target_px)[0] - 1.0, (*c.target_px)[1] - 1.0});
  return Json{{"frameno", seqno},
              {"camera", c.camera},
              {"filename", c.filename},
              {"width", c.width_px},
              {"height", c.height_px},
              {"solved", c.solved},
              {"xy", xy},
              {"ifu", target}};
}

double param_double(const CommandContext& c, std::string_view name, double fallback) {
  Json v = c.param(name);
  return v.is_number() ? v.get<double>() : fallback;
}

}  // namespace

struct GuiderActor::Impl {
  TelescopeUnit* unit = nullptr;
  GuiderActorOptions options;
  std::unique_ptr<actor::Actor> actor;
  control::FocusTemperatureModel model;
  std::vector<AutofocusResult> focus_results;
  std::vector<core::TimePoint> focus_times;
  std::optional<GuideSummary> last_guide;
  std::optional<AcquisitionResult> last_acquisition;
  CommandContext* current = nullptr;  // the running guide/acquire command (keywords go there)
  bool expose_loop_stop = false;
  std::string csv_path;

  // Replies of the running sequence go to its command; without one they are broadcast.
  void emit(actor::MessageCode code, Json kw) {
    if (current != nullptr && !current->done())
      current->write(code, std::move(kw));
    else if (actor)
      actor->broadcast(code, std::move(kw));
  }

  void on_iteration(const GuideIteration& it) {
    // seqno is the AG frame number (gort writes it into the spectrograph headers and finds the
    // frames by it); the cameras of one exposure share it.
    const std::uint64_t seqno = guide_frame_number(it);
    Json names = Json::array();
    double focus = kNaN;
    for (const auto& c : it.field.cameras) {
      if (!c.filename.empty()) names.push_back(c.filename);
      if (std::isfinite(c.focus_dt)) focus = c.focus_dt;
    }
    Json frame{{"seqno", seqno},
               {"filenames", names},
               {"flavour", "object"},
               {"n_sources", 0},
               {"focus_position", finite_or_null(focus)},
               {"fwhm", finite_or_null(guide_fwhm_arcsec(
                            it, unit->telescope_config().plate_scale_arcsec_per_px))}};
    int n = 0;
    for (const auto& c : it.field.cameras) n += c.n_stars;
    frame["n_sources"] = n;
    emit(actor::MessageCode::kInfo, Json{{"frame", frame}});
    for (const auto& c : it.field.cameras)
      emit(actor::MessageCode::kInfo, Json{{"sources", sources_keyword(c, seqno)}});
    const double sep = std::hypot(it.error_ra_arcsec, it.error_dec_arcsec);
    Json mp{{"frameno", seqno},
            {"ra", it.field.solved ? Json(it.field.pointing.ra.deg()) : Json(nullptr)},
            {"dec", it.field.solved ? Json(it.field.pointing.dec.deg()) : Json(nullptr)},
            {"radec_offset", Json::array({it.error_ra_arcsec, it.error_dec_arcsec})},
            {"motax_offset", Json::array({it.correction_axis0_arcsec, it.correction_axis1_arcsec})},
            {"separation", sep},
            {"pa", it.field.solved ? Json(it.field.pa_deg) : Json(nullptr)},
            {"pa_offset", it.error_pa_deg},
            {"zero_point", nullptr},
            {"mode", (it.status & kGuiding) ? "guide" : "acquisition"},
            {"measured", it.measured},
            {"note", it.note}};
    emit(actor::MessageCode::kInfo, Json{{"measured_pointing", mp}});
    if (it.corrected) {
      Json ca{
          {"frameno", seqno},
          {"motax_applied", Json::array({it.correction_axis0_arcsec, it.correction_axis1_arcsec})},
          {"radec_applied", Json::array({it.correction_ra_arcsec, it.correction_dec_arcsec})},
          {"rot_applied", it.correction_pa_deg}};
      emit(actor::MessageCode::kInfo, Json{{"correction_applied", ca}});
    }
    if (!options.products_dir.empty()) {
      write_csv(it);
      write_fits_products(it);
    }
  }

  // lvmguider's products (guider_products.hpp). A failure is a warning: the frames are records,
  // and losing one must not stop the guiding.
  void write_fits_products(const GuideIteration& it) {
    const GuiderProductContext ctx{unit->devices().telescope, options.version,
                                   unit->telescope_config().plate_scale_arcsec_per_px};
    if (auto w = write_guider_frame(options.products_dir, it, ctx); !w)
      emit(actor::MessageCode::kWarning,
           actor::message_keywords(actor::MessageCode::kWarning, w.error().message));
    for (const auto& c : it.field.cameras) {
      if (c.filename.empty()) continue;
      if (auto st = image::update_fits_header(c.filename, "PROC", proc_update_cards(c, ctx)); !st)
        emit(actor::MessageCode::kWarning,
             actor::message_keywords(actor::MessageCode::kWarning,
                                     "cannot update the PROC HDU: " + st.error().message));
    }
  }

  void write_csv(const GuideIteration& it) {
    if (csv_path.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(options.products_dir, ec);
      std::string date = iso_utc(it.time).substr(0, 10);
      csv_path = (std::filesystem::path(options.products_dir) /
                  fmt::format("{}_{}.csv", actor->name(), date))
                     .string();
      std::ofstream out(csv_path, std::ios::trunc);
      out << guide_log_header() << "\n";
    }
    std::ofstream out(csv_path, std::ios::app);
    out << it.csv_row() << "\n";
  }

  void on_step(const AcquisitionStep& s) {
    Json kw{{"iteration", s.iteration},
            {"solved", s.field.solved},
            {"error", s.error_arcsec},
            {"error_radec", Json::array({s.error_ra_arcsec, s.error_dec_arcsec})},
            {"pa_error", s.pa_error_deg},
            {"offset_radec", Json::array({s.offset_ra_arcsec, s.offset_dec_arcsec})},
            {"kmirror_adjust", s.kmirror_adjust_deg}};
    if (!s.field.solved) kw["reason"] = s.field.reason;
    for (const auto& c : s.field.cameras)
      emit(actor::MessageCode::kInfo, Json{{"sources", sources_keyword(c, c.frame_number)}});
    emit(actor::MessageCode::kInfo, Json{{"acquisition_step", kw}});
  }

  // Refits the temperature model from the night's results (a single result anchors the offset).
  void refit_model() {
    std::vector<control::FocusTemperatureSample> samples;
    for (const auto& r : focus_results)
      if (std::isfinite(r.bench_temperature_degc))
        samples.push_back({r.bench_temperature_degc, r.best_focus_dt, r.best_focus_error_dt});
    if (samples.empty()) return;
    auto fit = control::refit_focus_temperature(samples, model);
    if (fit && fit->refitted) {
      model = fit->model;
      return;
    }
    const auto& last = samples.back();
    model.offset_dt = last.best_focus_dt - model.dt_per_degc * last.temperature_degc;
  }

  asio::awaitable<void> cmd_guide(CommandContext& c, bool acquire_only);
  // The ICRS place at observed hour angle `ha_deg` (west positive) and Dec at `when`, at the
  // config's site.
  core::Result<core::SkyPosition> ha_dec_to_icrs(double ha_deg, double dec_deg,
                                                 core::TimePoint when) const {
    auto time = core::Time::from_time_point(when);
    if (!time) return tl::unexpected(time.error());
    const core::Site& site = unit->config().site;
    return core::observed_to_icrs(core::HaDec{core::Angle::from_deg(std::remainder(ha_deg, 360.0)),
                                              core::Angle::from_deg(dec_deg)},
                                  *time, site, core::ObservingConditions::for_site(site));
  }
  // The target, reference pixel and fiber of a guide or acquire command; a bad target or a busy
  // unit is replied (failed) and gives nullopt.
  struct TargetParams {
    double ra = 0.0, dec = 0.0, pa = 0.0;
    std::optional<std::array<double, 2>> reference_pixel;
    std::string fiber;
  };
  std::optional<TargetParams> target_params(CommandContext& c);
  asio::awaitable<void> run_acquire(CommandContext& c, TargetParams t);
  asio::awaitable<void> run_guide(CommandContext& c, TargetParams t);
  asio::awaitable<void> cmd_focus(CommandContext& c);
  // Fails `c` (lvmguider's words) when a sequence runs; true when it did.
  bool fails_unless_idle(CommandContext& c) {
    if (unit->idle()) return false;
    c.fail(fmt::format("Guider is not idle ({}). Stop the guide loop.",
                       status_labels(unit->status())));
    return true;
  }
  asio::awaitable<void> cmd_calibrate_ifu(CommandContext& c);
  asio::awaitable<void> cmd_pointing_model(CommandContext& c);
  asio::awaitable<void> cmd_adjust_focus(CommandContext& c);
  asio::awaitable<void> cmd_focus_info(CommandContext& c);
  asio::awaitable<void> cmd_expose(CommandContext& c);
  asio::awaitable<void> cmd_stop(CommandContext& c);
  std::vector<actor::CommandDef> commands();
  std::vector<actor::CommandDef> guide_commands();
  std::vector<actor::CommandDef> focus_commands();
  std::vector<actor::CommandDef> pixel_commands();
};

std::optional<GuiderActor::Impl::TargetParams> GuiderActor::Impl::target_params(CommandContext& c) {
  TargetParams t;
  t.ra = c.param("ra").get<double>();
  t.dec = c.param("dec").get<double>();
  t.pa = param_double(c, "pa", 0.0);
  if (auto st = check_target(t.ra, t.dec, t.pa); !st) {
    c.fail(st.error().message);
    return std::nullopt;
  }
  if (c.param("ha", false).get<bool>()) {
    // RA is an hour angle (Req. 9: a calibration field at a fixed hour angle): the ICRS place
    // that is at that observed HA and Dec now.
    auto icrs = ha_dec_to_icrs(t.ra, t.dec, c.now());
    if (!icrs) {
      c.fail(icrs.error().message);
      return std::nullopt;
    }
    t.ra = icrs->ra.deg();
    t.dec = icrs->dec.deg();
  }
  if (fails_unless_idle(c)) return std::nullopt;
  if (Json rp = c.param("reference_pixel"); rp.is_array() && rp.size() == 2)
    t.reference_pixel = std::array<double, 2>{rp[0].get<double>(), rp[1].get<double>()};
  t.fiber = c.param("fiber", "").get<std::string>();
  return t;
}

asio::awaitable<void> GuiderActor::Impl::cmd_guide(CommandContext& c, bool acquire_only) {
  auto t = target_params(c);
  if (!t) co_return;
  current = &c;
  auto run = acquire_only ? run_acquire(c, *t) : run_guide(c, *t);
  co_await std::move(run);
}

asio::awaitable<void> GuiderActor::Impl::run_acquire(CommandContext& c, TargetParams t) {
  AcquireRequest req;
  req.target = sky(t.ra, t.dec);
  req.pa_deg = t.pa;
  req.exptime_s = param_double(c, "exposure_time", 5.0);
  req.tolerance_arcsec = param_double(c, "tolerance", 0.0);
  req.max_iterations = static_cast<int>(param_double(c, "max_iterations", 5));
  req.reference_pixel = t.reference_pixel;
  req.fiber = t.fiber;
  if (auto st = req.validate(); !st) {
    current = nullptr;
    c.fail(st.error().message);
    co_return;
  }
  auto op = unit->acquire(req);
  core::Result<AcquisitionResult> r = co_await std::move(op);
  current = nullptr;
  if (!r) {
    c.fail(r.error().message);
    co_return;
  }
  last_acquisition = *r;
  Json kw{{"converged", r->converged},
          {"corrections", r->corrections},
          {"seconds", r->seconds},
          {"final_error", r->final_error_arcsec},
          {"final_pa_error", r->final_pa_error_deg}};
  if (!r->converged) {
    c.fail(Json{{"acquisition", kw},
                {"error", fmt::format("acquisition did not converge in {} corrections "
                                      "(final error {:.2f}\")",
                                      r->corrections, r->final_error_arcsec)}});
    co_return;
  }
  c.finish(Json{{"acquisition", kw}});
}

asio::awaitable<void> GuiderActor::Impl::run_guide(CommandContext& c, TargetParams t) {
  GuideRequest req;
  req.target = sky(t.ra, t.dec);
  req.pa_deg = t.pa;
  req.exptime_s = param_double(c, "exposure_time", 5.0);
  req.reference_pixel = t.reference_pixel;
  req.fiber = t.fiber;
  req.apply_corrections = c.param("apply_corrections", true).get<bool>();
  req.acquire = !c.param("no_acquire", false).get<bool>();
  if (c.param("one", false).get<bool>()) req.max_iterations = 1;
  req.duration_s = param_double(c, "duration", 0.0);
  if (auto m = parse_guide_mode(c.param("mode", "full").get<std::string>()); m) req.mode = *m;
  req.slew = c.param("slew", false).get<bool>();
  if (Json tol = c.param("guide_tolerance"); tol.is_number()) {
    // lvmguider's guide tolerance: the separation at which guiding starts.
    if (!(tol.get<double>() > 0.0)) {
      current = nullptr;
      co_return c.fail(fmt::format("guide tolerance {} must be > 0", tol.get<double>()));
    }
    req.acquire_tolerance_arcsec = tol.get<double>();
  }
  if (auto st = req.validate(); !st) {
    current = nullptr;
    c.fail(st.error().message);
    co_return;
  }
  unit->set_corrections_enabled(req.apply_corrections);
  auto op = unit->guide(req);
  core::Result<GuideSummary> r = co_await std::move(op);
  current = nullptr;
  if (!r) {
    c.fail(r.error().message);
    co_return;
  }
  last_guide = *r;
  c.finish(Json{{"guide_summary", Json{{"iterations", r->iterations},
                                       {"measured", r->measured},
                                       {"reacquisitions", r->reacquisitions},
                                       {"rms_ra", r->rms_ra_arcsec},
                                       {"rms_dec", r->rms_dec_arcsec},
                                       {"rms_pa", r->rms_pa_deg},
                                       {"seconds_not_guiding", r->seconds_not_guiding},
                                       {"clouded_frames", r->clouded_frames},
                                       {"end_reason", r->end_reason}}}});
}

// The IFU registration (agp/ifu_calibration.hpp) on the brightest star of the guider's catalog
// within 0.5 deg of RA DEC (guide-band 6-12 mag); the measured pixel becomes the unit's IFU pixel.
asio::awaitable<void> GuiderActor::Impl::cmd_calibrate_ifu(CommandContext& c) {
  const double ra = c.param("ra").get<double>(), dec = c.param("dec").get<double>();
  if (auto st = check_target(ra, dec, 0.0); !st) co_return c.fail(st.error().message);
  if (fails_unless_idle(c)) co_return;
  auto stars = unit->catalog().cone({ra, dec, 0.5, 12.0});
  if (!stars) co_return c.fail(stars.error().message);
  const astrometry::CatalogStar* best = nullptr;
  for (const auto& s : *stars)
    if (s.mag >= 6.0 && (!best || s.mag < best->mag)) best = &s;
  if (!best)
    co_return c.fail(fmt::format("no star of 6-12 mag within 0.5 deg of RA {} Dec {}", ra, dec));
  IfuCalibrationRequest req;
  const double years = core::julian_epoch(unit->executor().now()) - astrometry::kCatalogEpochYr;
  req.star = astrometry::apply_proper_motion(*best, years);
  req.exptime_s = param_double(c, "exposure_time", 5.0);
  current = &c;
  auto op = calibrate_ifu(*unit, req);
  core::Result<IfuCalibration> r = co_await std::move(op);
  current = nullptr;
  if (!r) co_return c.fail(r.error().message);
  if (auto st = unit->set_ifu_pixel(r->fit.pixel); !st) co_return c.fail(st.error().message);
  c.finish(Json{
      {"ifu_calibration", Json{{"pixel", {r->fit.pixel[0], r->fit.pixel[1]}},
                               {"believed_pixel", {r->believed_pixel[0], r->believed_pixel[1]}},
                               {"pixel_sigma", {r->fit.pixel_sigma[0], r->fit.pixel_sigma[1]}},
                               {"shift_arcsec", r->shift_arcsec},
                               {"samples", r->samples.size()},
                               {"star", {req.star.ra.deg(), req.star.dec.deg(), best->mag}}}}});
}

// The pointing run (agp/pointing_run.hpp): the mount's model from STARS solved points, then
// VALIDATE fresh targets measured with it.
asio::awaitable<void> GuiderActor::Impl::cmd_pointing_model(CommandContext& c) {
  if (fails_unless_idle(c)) co_return;
  PointingRunRequest req;
  req.stars = static_cast<int>(std::lround(param_double(c, "stars", req.stars)));
  req.validation = static_cast<int>(std::lround(param_double(c, "validate", req.validation)));
  req.exptime_s = param_double(c, "exposure_time", req.exptime_s);
  if (auto st = req.validate(); !st) co_return c.fail(st.error().message);
  current = &c;
  auto op = pointing_run(*unit, req);
  core::Result<PointingRunResult> r = co_await std::move(op);
  current = nullptr;
  if (!r) co_return c.fail(r.error().message);
  c.finish(Json{{"pointing_model", pointing_run_json(unit->name(), *r)}});
}

asio::awaitable<void> GuiderActor::Impl::cmd_focus(CommandContext& c) {
  AutofocusRequest req;
  req.options = options.focus;
  const double steps_value = param_double(c, "steps", req.options.steps);
  if (!(steps_value >= 3.0 && steps_value <= 101.0)) {
    c.fail(fmt::format("steps {} must be in [3, 101]", steps_value));
    co_return;
  }
  int steps = static_cast<int>(std::lround(steps_value));
  if (steps % 2 == 0) ++steps;  // lvmguider rounds to odd
  req.options.steps = steps;
  if (req.options.fit.min_points > steps) req.options.fit.min_points = steps;
  req.options.step_dt = param_double(c, "step_size", req.options.step_dt);
  req.options.exptime_s = param_double(c, "exposure_time", req.options.exptime_s);
  std::string method = c.param("fit_method", "spline").get<std::string>();
  std::transform(method.begin(), method.end(), method.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  req.options.fit.model = method == "parabola" ? control::FocusCurveModel::kQuadratic
                                               : control::FocusCurveModel::kHyperbola;
  if (auto st = req.options.validate(); !st) {
    c.fail(st.error().message);
    co_return;
  }
  auto state_op = unit->focuser_status();
  auto state = co_await std::move(state_op);
  if (!state) {
    c.fail(state.error().message);
    co_return;
  }
  if (Json g = c.param("guess"); g.is_number()) {
    req.guess_dt = g.get<double>();
  } else if (!focus_results.empty() && std::isfinite(state->bench_temperature_degc)) {
    req.guess_dt = model.predict_dt(state->bench_temperature_degc);
  }
  const double initial = req.guess_dt.value_or(state->position_dt);
  c.info(fmt::format("Focus sweep around {:.3f} DT: {} steps of {:.3f} DT, {:.1f} s exposures.",
                     initial, req.options.steps, req.options.step_dt, req.options.exptime_s));
  auto on_step = [&c](const FocusStep& s) { c.info(Json{{"focus_point", focus_step_keyword(s)}}); };
  auto op = autofocus(*unit, req, on_step);
  core::Result<AutofocusResult> r = co_await std::move(op);
  if (!r) {
    c.fail(r.error().message);
    co_return;
  }
  focus_results.push_back(*r);
  focus_times.push_back(c.now());
  refit_model();
  c.info(Json{{"focus_curve", focus_curve_keyword(r->fit)}});
  c.finish(
      Json{{"best_focus", Json{{"focus", r->best_focus_dt},
                               {"focus_error", r->best_focus_error_dt},
                               {"fwhm", r->fwhm_at_best_arcsec},
                               {"r2", r->r_squared},
                               {"initial_guess", r->initial_guess_dt},
                               {"bench_temperature", finite_or_null(r->bench_temperature_degc)},
                               {"fit_method", to_string_model(r->model)},
                               {"sweeps", r->sweeps}}}});
}

asio::awaitable<void> GuiderActor::Impl::cmd_adjust_focus(CommandContext& c) {
  auto state_op = unit->focuser_status();
  auto state = co_await std::move(state_op);
  if (!state) {
    c.fail(state.error().message);
    co_return;
  }
  if (!unit->idle()) {
    c.fail(fmt::format("Cannot adjust the focus while {}.", status_labels(unit->status())));
    co_return;
  }
  double target = state->position_dt;
  Json value = c.param("focus_value");
  const bool relative = c.param("relative", false).get<bool>();
  if (value.is_number()) {
    target = relative ? state->position_dt + value.get<double>() : value.get<double>();
  } else if (c.param("reference", false).get<bool>()) {
    if (focus_results.empty()) {
      c.fail("No reference focus: run focus first.");
      co_return;
    }
    target = focus_results.back().best_focus_dt;
  } else {
    const double t = state->bench_temperature_degc;
    if (!std::isfinite(t)) {
      c.fail("The bench temperature is unknown: cannot apply the temperature model.");
      co_return;
    }
    if (!focus_results.empty() && std::isfinite(focus_results.back().bench_temperature_degc)) {
      const auto& ref = focus_results.back();
      target = ref.best_focus_dt + model.change_dt(ref.bench_temperature_degc, t);
    } else {
      target = model.predict_dt(t);
    }
  }
  if (std::fabs(target - state->position_dt) <= 0.01) {
    c.finish(Json{{"text", fmt::format("Focus change {:.3f} DT is within 0.01 DT: not moving.",
                                       target - state->position_dt)}});
    co_return;
  }
  if (target < state->min_dt || target > state->max_dt) {
    c.fail(fmt::format("Focus {:.3f} DT is outside the travel {}..{} DT.", target, state->min_dt,
                       state->max_dt));
    co_return;
  }
  auto op = move_focus(*unit, target, 0.01);
  core::Result<double> moved = co_await std::move(op);
  if (!moved) {
    c.fail(moved.error().message);
    co_return;
  }
  c.finish(Json{{"text", fmt::format("Focus moved to {:.3f} DT.", *moved)}});
}

asio::awaitable<void> GuiderActor::Impl::cmd_focus_info(CommandContext& c) {
  auto state_op = unit->focuser_status();
  auto state = co_await std::move(state_op);
  if (!state) {
    c.fail(state.error().message);
    co_return;
  }
  // lvmguider always sends the dict (nulls before the first sweep); gort reads its timestamp.
  Json ref{{"focus", nullptr}, {"fwhm", nullptr}, {"temperature", nullptr}, {"timestamp", nullptr}};
  double dtemp = kNaN;
  if (!focus_results.empty()) {
    const auto& r = focus_results.back();
    ref = Json{{"focus", r.best_focus_dt},
               {"fwhm", r.fwhm_at_best_arcsec},
               {"temperature", finite_or_null(r.bench_temperature_degc)},
               {"timestamp", iso_utc(focus_times.back())}};
    dtemp = state->bench_temperature_degc - r.bench_temperature_degc;
  }
  c.finish(
      Json{{"reference_focus", ref},
           {"current_focus", Json{{"focus", state->position_dt},
                                  {"temperature", finite_or_null(state->bench_temperature_degc)},
                                  {"delta_temperature", finite_or_null(dtemp)},
                                  {"timestamp", iso_utc(c.now())}}},
           {"focus_model", Json{{"offset", model.offset_dt}, {"slope", model.dt_per_degc}}}});
}

asio::awaitable<void> GuiderActor::Impl::cmd_expose(CommandContext& c) {
  const double exptime = param_double(c, "exposure_time", 5.0);
  const std::string flavour = c.param("flavour", "object").get<std::string>();
  const bool loop = c.param("loop", false).get<bool>();
  if (flavour != "object" && flavour != "dark" && flavour != "bias") {
    c.fail(fmt::format("Invalid flavour '{}': object, dark or bias.", flavour));
    co_return;
  }
  if (!(std::isfinite(exptime) && exptime >= 0.0)) {
    c.fail(fmt::format("exposure time {} s must be >= 0", exptime));
    co_return;
  }
  auto guard = unit->begin_sequence(kExposing);
  if (!guard) {
    c.fail(guard.error().message);
    co_return;
  }
  devices::ExposeRequest req;
  req.exptime_s = flavour == "bias" ? 0.0 : exptime;
  req.type = flavour == "dark"   ? devices::ImageType::kDark
             : flavour == "bias" ? devices::ImageType::kBias
                                 : devices::ImageType::kObject;
  expose_loop_stop = false;
  std::uint64_t seqno = 0;
  do {
    auto op = unit->expose_all(req);
    std::vector<core::Result<devices::Frame>> frames = co_await std::move(op);
    ++seqno;
    Json names = Json::array();
    int n_sources = 0;
    double fwhm_sum = 0.0;
    int fwhm_n = 0;
    double focus = kNaN;
    for (auto& f : frames) {
      if (!f) {
        c.error(f.error().message);
        continue;
      }
      names.push_back(f->filename);
      focus = f->header.get_double_or("FOCUSDT", kNaN);
      if (req.type == devices::ImageType::kDark) {
        if (auto st = unit->set_dark(f->camera, image::to_float(f->image), f->exptime_s); !st)
          c.error(st.error().message);
        continue;
      }
      if (req.type != devices::ImageType::kObject) continue;
      auto stars = image::find_stars(unit->calibrated(*f), unit->find_stars_options(f->camera),
                                     unit->mask(f->camera));
      if (!stars) continue;
      n_sources += static_cast<int>(stars->detections.stars.size());
      if (std::isfinite(stars->selection.frame_fwhm_px)) {
        fwhm_sum += stars->selection.frame_fwhm_px;
        ++fwhm_n;
      }
    }
    if (names.empty()) {
      guard->fail();
      c.fail("No camera delivered a frame.");
      co_return;
    }
    c.info(Json{{"frame",
                 Json{{"seqno", seqno},
                      {"filenames", names},
                      {"flavour", flavour},
                      {"n_sources", n_sources},
                      {"focus_position", finite_or_null(focus)},
                      {"fwhm", fwhm_n > 0 ? Json(fwhm_sum / fwhm_n *
                                                 unit->telescope_config().plate_scale_arcsec_per_px)
                                          : Json(nullptr)}}}});
  } while (loop && !expose_loop_stop && !c.cancel_requested() && !unit->stop_requested());
  c.finish();
}

// As lvmguider's stop, the reply comes when the loop has ended, so a `guide` sent next does not
// find it still running (gort sends one right after). The wait is bounded by kStopWaitS.
asio::awaitable<void> GuiderActor::Impl::cmd_stop(CommandContext& c) {
  constexpr double kStopWaitS = 120.0;
  const bool soft = c.param("soft", false).get<bool>();
  expose_loop_stop = true;
  if (unit->idle()) co_return c.finish("Guider is not active.");
  unit->stop(soft);
  if (c.param("now", false).get<bool>())
    co_return c.finish(soft ? "Stopping after the current iteration." : "Stopping.");
  const core::TimePoint limit = c.now() + std::chrono::duration_cast<core::Duration>(
                                              std::chrono::duration<double>(kStopWaitS));
  while (!unit->idle() && c.now() < limit) {
    auto op = actor::sleep_for(unit->executor(), std::chrono::milliseconds(100));
    co_await std::move(op);
  }
  if (!unit->idle())
    co_return c.fail(fmt::format("The guider did not stop within {} s ({}).", kStopWaitS,
                                 status_labels(unit->status())));
  c.finish("Guider stopped.");
}

// The command model's vocabulary (actor/parser.hpp).
using actor::argument;
using actor::flag;
using actor::make_command;
using actor::make_sync_command;
using actor::option;
using actor::ParamType;

namespace {

// The parameters guide and acquire share: the target, exposure, reference pixel, fiber.
std::vector<actor::Param> target_param_model() {
  return std::vector<actor::Param>{
      argument("RA", {.type = ParamType::float_type()}),
      argument("DEC", {.type = ParamType::float_type()}),
      argument("PA", {.type = ParamType::float_type(), .required = false, .default_value = 0.0}),
      option({"--exposure-time", "-t"},
             {.type = ParamType::float_type(), .default_value = 5.0, .help = "Exposure time, s."}),
      option({"--reference-pixel"},
             {.type = ParamType::tuple({ParamType::float_type(), ParamType::float_type()}),
              .help = "Full-frame pixel (FITS) to put the target on."}),
      option({"--fiber"}, {.type = ParamType::string_type(),
                           .help = "spec: the fiber to put the target on (e.g. P1-1)."}),
      flag({"--ha"}, {.help = "RA is an hour angle, deg west positive: the field at that hour "
                              "angle now."})};
}

}  // namespace

// guide, acquire, offset, stop.
std::vector<actor::CommandDef> GuiderActor::Impl::guide_commands() {
  std::vector<actor::CommandDef> out;
  {
    auto p = target_param_model();
    p.push_back(option({"--guide-tolerance"},
                       {.type = ParamType::float_type(), .help = "Guide tolerance, arcsec."}));
    p.push_back(flag({"--apply-corrections/--no-apply-corrections"},
                     {.default_value = true, .help = "Apply the corrections."}));
    p.push_back(flag({"--one"}, {.help = "A single iteration."}));
    p.push_back(option({"--sleep"}, {.type = ParamType::float_type(),
                                     .help = "Wait between exposures, s (not used)."}));
    p.push_back(option({"--mode"}, {.type = ParamType::choice({"full", "paper"}),
                                    .default_value = "full",
                                    .help = "Guide mode."}));
    p.push_back(flag({"--no-acquire"}, {.help = "Guide from where the telescope points."}));
    p.push_back(flag({"--slew"}, {.help = "Slew the mount and start the K-mirror first (lvmgort "
                                          "has done both before it sends guide)."}));
    p.push_back(option({"--duration"},
                       {.type = ParamType::float_type(), .help = "Stop after this many seconds."}));
    out.push_back(make_command("guide", "Acquires RA DEC [PA] (deg) and guides until stopped.",
                               std::move(p),
                               [this](CommandContext& c) { return cmd_guide(c, false); }));
  }
  {
    auto p = target_param_model();
    p.push_back(option({"--tolerance"}, {.type = ParamType::float_type(),
                                         .help = "Acquisition tolerance, arcsec."}));
    p.push_back(
        option({"--max-iterations"},
               {.type = ParamType::int_type(), .default_value = 5, .help = "Most corrections."}));
    out.push_back(make_command("acquire", "Acquires RA DEC [PA] (deg) without guiding.",
                               std::move(p),
                               [this](CommandContext& c) { return cmd_guide(c, true); }));
  }
  out.push_back(make_sync_command(
      "offset", "Offsets the guide position while guiding (arcsec / pixels).",
      {option({"--ra"}, {.type = ParamType::float_type(), .default_value = 0.0}),
       option({"--dec"}, {.type = ParamType::float_type(), .default_value = 0.0}),
       option(
           {"--pa"},
           {.type = ParamType::float_type(), .default_value = 0.0, .help = "PA offset, arcsec."}),
       option({"--dx"}, {.type = ParamType::float_type(), .default_value = 0.0}),
       option({"--dy"}, {.type = ParamType::float_type(), .default_value = 0.0})},
      [this](CommandContext& c) {
        GuideOffset o;
        o.ra_arcsec = param_double(c, "ra", 0.0);
        o.dec_arcsec = param_double(c, "dec", 0.0);
        o.pa_arcsec = param_double(c, "pa", 0.0);
        o.dx_px = param_double(c, "dx", 0.0);
        o.dy_px = param_double(c, "dy", 0.0);
        if (auto st = o.validate(); !st) return c.fail(st.error().message);
        if (auto st = unit->offset(o); !st) return c.fail(st.error().message);
        c.finish("Offset accepted.");
      }));
  out.push_back(make_command(
      "stop", "Stops the running sequence and finishes when it has ended (--now: at once).",
      {flag({"--now"}, {.help = "Finish at once, before the sequence has ended."}),
       flag({"--soft"}, {.help = "Stop after the current iteration."})},
      [this](CommandContext& c) { return cmd_stop(c); }));
  return out;
}

// expose, focus, adjust-focus, focus-info.
std::vector<actor::CommandDef> GuiderActor::Impl::focus_commands() {
  std::vector<actor::CommandDef> out;
  out.push_back(make_command(
      "expose", "Exposes the cameras and extracts sources without guiding.",
      {option({"--exposure-time", "-t"}, {.type = ParamType::float_type(), .default_value = 5.0}),
       option({"--flavour", "-f"}, {.type = ParamType::string_type(),
                                    .default_value = "object",
                                    .help = "object, dark or bias."}),
       flag({"--loop"})},
      [this](CommandContext& c) { return cmd_expose(c); }));
  out.push_back(make_command(
      "calibrate-ifu",
      "Registers the IFU on the full frame: rasters the brightest star near RA DEC (deg) over "
      "the fibres and makes the measured pixel the IFU's.",
      {argument("RA", {.type = ParamType::float_type()}),
       argument("DEC", {.type = ParamType::float_type()}),
       option({"--exposure-time", "-t"}, {.type = ParamType::float_type(), .default_value = 5.0})},
      [this](CommandContext& c) { return cmd_calibrate_ifu(c); }));
  out.push_back(make_command(
      "pointing-model",
      "Pointing run: slews to STARS targets over the sky, solves each and adds it to the "
      "mount's model, then measures the blind pointing on VALIDATE fresh targets.",
      {option({"--stars", "-n"}, {.type = ParamType::int_type(), .default_value = 30}),
       option({"--validate", "-v"}, {.type = ParamType::int_type(), .default_value = 20}),
       option({"--exposure-time", "-t"}, {.type = ParamType::float_type(), .default_value = 5.0})},
      [this](CommandContext& c) { return cmd_pointing_model(c); }));
  out.push_back(make_command(
      "focus", "Focus sweep: fits the FWHM curve and moves to the best focus.",
      {option({"--fit-method", "-m"},
              {.type = ParamType::choice({"parabola", "spline"}, false),
               .default_value = "spline",
               .help = "Curve: parabola, or spline (fitted here as a hyperbola, the shape of a "
                       "defocused star's FWHM)."}),
       option({"--guess", "-g"}, {.type = ParamType::float_type(), .help = "Centre, DT."}),
       option({"--step-size", "-s"},
              {.type = ParamType::float_type(), .default_value = 0.2, .help = "Step, DT."}),
       option({"--steps", "-n"},
              {.type = ParamType::float_type(), .default_value = 7, .help = "Steps (odd)."}),
       option({"--exposure-time", "-t"}, {.type = ParamType::float_type(), .default_value = 10.0})},
      [this](CommandContext& c) { return cmd_focus(c); }));
  out.push_back(
      make_command("adjust-focus", "Moves the focus by the temperature model (or to a value).",
                   {argument("FOCUS_VALUE", {.type = ParamType::float_type(), .required = false}),
                    flag({"--relative"}), flag({"--reference"})},
                   [this](CommandContext& c) { return cmd_adjust_focus(c); }));
  out.push_back(make_command("focus-info", "Reference and current focus.", {},
                             [this](CommandContext& c) { return cmd_focus_info(c); }));
  return out;
}

// set-pixel, reset-pixel, corrections, status.
std::vector<actor::CommandDef> GuiderActor::Impl::pixel_commands() {
  std::vector<actor::CommandDef> out;
  out.push_back(make_sync_command("set-pixel", "Sets the guide pixel (reverts to acquisition).",
                                  {argument("PIXEL_X", {.type = ParamType::float_type()}),
                                   argument("PIXEL_Z", {.type = ParamType::float_type()})},
                                  [this](CommandContext& c) {
                                    const double x = c.param("pixel_x").get<double>(),
                                                 z = c.param("pixel_z").get<double>();
                                    if (auto st = unit->set_pixel(x, z); !st)
                                      return c.fail(st.error().message);
                                    c.finish(fmt::format("Guide pixel set to ({}, {}).", x, z));
                                  }));
  out.push_back(
      make_sync_command("reset-pixel", "Resets the guide pixel.", {}, [this](CommandContext& c) {
        if (auto st = unit->reset_pixel(); !st) return c.fail(st.error().message);
        c.finish("Guide pixel reset.");
      }));
  out.push_back(
      make_sync_command("corrections", "Enables or disables the guide corrections.",
                        {argument("MODE", {.type = ParamType::choice({"enable", "disable"})})},
                        [this](CommandContext& c) {
                          const bool on = c.param("mode").get<std::string>() == "enable";
                          unit->set_corrections_enabled(on);
                          c.finish(on ? "Corrections enabled." : "Corrections disabled.");
                        }));
  out.push_back(make_sync_command("status", "The guider status.", {}, [this](CommandContext& c) {
    c.finish(status_keywords(unit->status()));
  }));
  return out;
}

std::vector<actor::CommandDef> GuiderActor::Impl::commands() {
  std::vector<actor::CommandDef> out = guide_commands();
  for (auto part : {focus_commands(), pixel_commands()})
    for (auto& c : part) out.push_back(std::move(c));
  return out;
}

core::Status GuiderActorOptions::validate() const {
  if (!std::isfinite(focus_model.offset_dt) || !std::isfinite(focus_model.dt_per_degc))
    return core::fail(core::ErrorCode::kInvalidArgument, "focus_model must be finite");
  return focus.validate();
}

namespace {

// The focus keywords of the guider's schema.
Json focus_keyword_schema() {
  const Json num = {{"type", {"number", "null"}}};
  return Json{
      {"focus_point",
       {{"type", "object"},
        {"properties",
         {{"focus", {{"type", "number"}}},
          {"n_sources", {{"type", "integer"}}},
          {"fwhm", num},
          {"fwhm_error", num},
          {"sweep", {{"type", "integer"}}}}},
        {"required", {"focus", "n_sources", "fwhm"}}}},
      {"best_focus",
       {{"type", "object"},
        {"properties",
         {{"focus", {{"type", "number"}}},
          {"focus_error", {{"type", "number"}}},
          {"fwhm", {{"type", "number"}}},
          {"r2", {{"type", "number"}}},
          {"initial_guess", {{"type", "number"}}},
          {"bench_temperature", num},
          {"fit_method", {{"type", "string"}}},
          {"sweeps", {{"type", "integer"}}}}},
        {"required", {"focus", "fwhm", "r2", "initial_guess", "fit_method"}}}},
      {"reference_focus",
       {{"type", "object"},
        {"properties",
         {{"focus", num},
          {"fwhm", num},
          {"temperature", num},
          {"timestamp", {{"type", {"string", "null"}}}}}}}},
      {"current_focus",
       {{"type", "object"},
        {"properties",
         {{"focus", {{"type", "number"}}},
          {"temperature", num},
          {"delta_temperature", num},
          {"timestamp", {{"type", "string"}}}}}}},
      {"focus_model",
       {{"type", "object"},
        {"properties", {{"offset", {{"type", "number"}}}, {"slope", {{"type", "number"}}}}}}},
  };
}

// The keywords the operator's page reads beyond lvmguider's (docs/web.md).
Json view_keyword_schema() {
  const Json pair = {
      {"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}};
  return Json{{"sources",
               {{"type", "object"},
                {"properties",
                 {{"frameno", {{"type", "integer"}}},
                  {"camera", {{"type", "string"}}},
                  {"filename", {{"type", "string"}}},
                  {"width", {{"type", "integer"}}},
                  {"height", {{"type", "integer"}}},
                  {"solved", {{"type", "boolean"}}},
                  {"xy", {{"type", "array"}, {"items", {{"type", "array"}}}}},
                  {"ifu", {{"type", {"array", "null"}}}}}},
                {"required", {"frameno", "camera", "xy"}}}},
              {"focus_curve",
               {{"type", "object"},
                {"properties",
                 {{"model", {{"type", "string"}}},
                  {"ok", {{"type", "boolean"}}},
                  {"points", {{"type", "array"}, {"items", pair}}}}},
                {"required", {"points"}}}}};
}

}  // namespace

Json guider_schema() {
  const Json num = {{"type", {"number", "null"}}};
  const Json pair = {
      {"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}};
  Json props = {
      {"status", {{"type", "string"}}},
      {"status_labels", {{"type", "string"}}},
      {"frame",
       {{"type", "object"},
        {"properties",
         {{"seqno", {{"type", "integer"}}},
          {"filenames", {{"type", "array"}, {"items", {{"type", "string"}}}}},
          {"flavour", {{"type", "string"}}},
          {"n_sources", {{"type", "integer"}}},
          {"focus_position", num},
          {"fwhm", num}}},
        {"required", {"seqno", "filenames", "flavour", "n_sources"}}}},
      {"measured_pointing",
       {{"type", "object"},
        {"properties",
         {{"frameno", {{"type", "integer"}}},
          {"ra", num},
          {"dec", num},
          {"radec_offset", pair},
          {"motax_offset", pair},
          {"separation", {{"type", "number"}}},
          {"pa", num},
          {"pa_offset", {{"type", "number"}}},
          {"zero_point", num},
          {"mode", {{"type", "string"}, {"enum", {"acquisition", "guide"}}}},
          {"measured", {{"type", "boolean"}}},
          {"note", {{"type", "string"}}}}},
        {"required", {"frameno", "radec_offset", "separation", "mode"}}}},
      {"correction_applied",
       {{"type", "object"},
        {"properties",
         {{"frameno", {{"type", "integer"}}},
          {"motax_applied", pair},
          {"radec_applied", pair},
          {"rot_applied", {{"type", "number"}}}}},
        {"required", {"frameno", "motax_applied", "rot_applied"}}}},
      {"acquisition_step", {{"type", "object"}}},
      {"acquisition",
       {{"type", "object"},
        {"properties",
         {{"converged", {{"type", "boolean"}}},
          {"corrections", {{"type", "integer"}}},
          {"seconds", {{"type", "number"}}},
          {"final_error", {{"type", "number"}}},
          {"final_pa_error", {{"type", "number"}}}}}}},
      {"guide_summary", {{"type", "object"}}},
      {"ifu_calibration",
       {{"type", "object"},
        {"properties",
         {{"pixel", pair},
          {"believed_pixel", pair},
          {"pixel_sigma", pair},
          {"shift_arcsec", {{"type", "number"}}},
          {"samples", {{"type", "integer"}}},
          {"star", {{"type", "array"}, {"items", {{"type", "number"}}}}}}},
        {"required", {"pixel", "believed_pixel", "shift_arcsec"}}}},
      {"pointing_model",
       {{"type", "object"},
        {"properties",
         {{"telescope", {{"type", "string"}}},
          {"stars", {{"type", "integer"}}},
          {"terms", {{"type", "object"}}},
          {"sigmas", {{"type", "object"}}},
          {"rms_before_arcsec", {{"type", "number"}}},
          {"rms_after_arcsec", {{"type", "number"}}},
          {"validation_rms_arcsec", num},
          {"validation_p95_arcsec", num},
          {"points", {{"type", "array"}}}}},
        {"required", {"telescope", "stars", "terms", "rms_before_arcsec", "rms_after_arcsec"}}}},
  };
  props.update(focus_keyword_schema());
  props.update(view_keyword_schema());
  return Json{{"type", "object"}, {"properties", props}};
}

GuiderActor::GuiderActor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GuiderActor::~GuiderActor() {
  if (impl_) {
    impl_->unit->on_status({});
    impl_->unit->on_guide_iteration({});
    impl_->unit->on_acquisition_step({});
  }
}

core::Result<std::unique_ptr<GuiderActor>> GuiderActor::create(TelescopeUnit& unit,
                                                               actor::Transport& transport,
                                                               GuiderActorOptions options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  auto impl = std::make_unique<Impl>();
  impl->unit = &unit;
  impl->model = options.focus_model;
  actor::ActorOptions ao;
  ao.name = options.name.empty() ? fmt::format("lvm.{}.guider", unit.name()) : options.name;
  ao.version = options.version;
  ao.schema = guider_schema();
  impl->options = std::move(options);
  auto a = actor::Actor::create(std::move(ao), transport, unit.executor());
  if (!a) return tl::unexpected(a.error());
  impl->actor = std::move(*a);
  for (auto& cmd : impl->commands())
    if (auto st = impl->actor->add_command(std::move(cmd)); !st) return tl::unexpected(st.error());
  Impl* p = impl.get();
  unit.on_status([p](std::uint32_t s) {
    if (p->actor) p->actor->broadcast(actor::MessageCode::kDebug, status_keywords(s));
  });
  unit.on_guide_iteration([p](const GuideIteration& it) { p->on_iteration(it); });
  unit.on_acquisition_step([p](const AcquisitionStep& s) { p->on_step(s); });
  return std::unique_ptr<GuiderActor>(new GuiderActor(std::move(impl)));
}

asio::awaitable<core::Status> GuiderActor::start(double time_limit_s) {
  auto op = impl_->actor->start(time_limit_s);
  co_return co_await std::move(op);
}

actor::Actor& GuiderActor::actor() {
  return *impl_->actor;
}
TelescopeUnit& GuiderActor::unit() {
  return *impl_->unit;
}
const std::vector<AutofocusResult>& GuiderActor::focus_results() const {
  return impl_->focus_results;
}
const control::FocusTemperatureModel& GuiderActor::focus_model() const {
  return impl_->model;
}
const std::optional<GuideSummary>& GuiderActor::last_guide() const {
  return impl_->last_guide;
}
const std::optional<AcquisitionResult>& GuiderActor::last_acquisition() const {
  return impl_->last_acquisition;
}

}  // namespace lvmagp::agp
