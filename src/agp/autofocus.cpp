#include "agp/autofocus.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <span>
#include <utility>

#include <fmt/format.h>

#include "image/select.hpp"

// GCC 12 at -O2 inlines asio's awaitable frame deallocation into the caller and then warns that
// the class-specific operator delete does not match the global new (a false positive: asio pairs
// its own operator new/delete for coroutine frames).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace lvmagp::agp {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("autofocus option {} = {} {}", field, value, rule));
}

double seconds_between(core::TimePoint a, core::TimePoint b) {
  return std::chrono::duration<double>(b - a).count();
}

double plate_scale(const image::Header& header, double fallback) {
  for (const char* key : {"PIXSCALE", "SCALE"})
    if (auto s = header.get_double(key); s && std::isfinite(*s) && *s > 0.0) return *s;
  return fallback;
}

// The FWHM of one step from the frames of all cameras.
struct Measured {
  double fwhm_arcsec = kNaN;
  double error_arcsec = 0.0;
  int n_stars = 0;
};

Measured measure_step(TelescopeUnit& unit, const std::vector<devices::Frame>& frames,
                      const AutofocusOptions& o, std::vector<std::string>& failed) {
  std::vector<double> values;  // per-star FWHMs, arcsec (kSelectedStars)
  double weighted = 0.0, var_weighted = 0.0;
  int n_total = 0;
  for (const auto& frame : frames) {
    const image::ImageF img = unit.calibrated(frame);
    auto stars = image::find_stars(img, unit.options().find_stars, unit.mask(frame.camera));
    if (!stars) {
      failed.push_back(frame.camera + ": " + stars.error().message);
      continue;
    }
    const double scale =
        plate_scale(frame.header, o.plate_scale_arcsec_per_px > 0.0
                                      ? o.plate_scale_arcsec_per_px
                                      : unit.telescope_config().plate_scale_arcsec_per_px);
    const auto& sel = stars->selection;
    if (o.estimator == FwhmEstimator::kSelectedStars) {
      for (int i : sel.selected) {
        const auto& s = stars->stars[static_cast<std::size_t>(i)];
        if (s.measured() && std::isfinite(s.fwhm_px) && s.fwhm_px > 0.0)
          values.push_back(s.fwhm_px * scale);
      }
    } else if (sel.n_valid > 0 && std::isfinite(sel.frame_fwhm_px)) {
      const double n = sel.n_valid;
      weighted += n * sel.frame_fwhm_px * scale;
      // Error of the percentile ~ spread / sqrt(n) (x1.25 for a quartile is within the noise).
      const double err = sel.frame_fwhm_spread_px * scale / std::sqrt(n);
      var_weighted += n * n * err * err;
      n_total += sel.n_valid;
    }
  }
  Measured m;
  if (o.estimator == FwhmEstimator::kSelectedStars) {
    m.n_stars = static_cast<int>(values.size());
    if (values.empty()) return m;
    const double mean = std::accumulate(values.begin(), values.end(), 0.0) / values.size();
    double ss = 0.0;
    for (double v : values) ss += (v - mean) * (v - mean);
    m.fwhm_arcsec = mean;
    m.error_arcsec =
        values.size() > 1 ? std::sqrt(ss / (values.size() - 1)) / std::sqrt(values.size()) : 0.0;
  } else {
    m.n_stars = n_total;
    if (n_total == 0) return m;
    m.fwhm_arcsec = weighted / n_total;
    m.error_arcsec = std::sqrt(var_weighted) / n_total;
  }
  return m;
}

// One sweep around `centre_dt`; the steps are appended to `out`.
asio::awaitable<core::Status> sweep(TelescopeUnit& unit, double centre_dt, double step_dt,
                                    int steps, int sweep_no, const AutofocusOptions& o,
                                    std::vector<FocusStep>& out,
                                    const std::function<void(const FocusStep&)>& on_step) {
  const int half = steps / 2;
  for (int i = -half; i <= half; ++i) {
    if (auto st = unit.check_stop(); !st) co_return st;
    const double target = centre_dt + i * step_dt;
    auto move_op = unit.move_focuser(target);
    auto moved = co_await std::move(move_op);
    if (!moved) co_return tl::unexpected(moved.error());
    devices::ExposeRequest req;
    req.exptime_s = o.exptime_s;
    auto frames_op = unit.expose_all(req);
    std::vector<core::Result<devices::Frame>> results = co_await std::move(frames_op);
    if (auto st = unit.check_stop(); !st) co_return st;
    FocusStep step;
    step.sweep = sweep_no;
    step.position_dt = moved->position_dt;
    step.bench_temperature_degc = moved->bench_temperature_degc;
    std::vector<devices::Frame> frames;
    for (std::size_t c = 0; c < results.size(); ++c) {
      if (!results[c]) {
        const std::string name = c < unit.devices().cameras.size()
                                     ? unit.devices().cameras[c]->name()
                                     : fmt::format("camera {}", c);
        step.failed_cameras.push_back(name + ": " + results[c].error().message);
        continue;
      }
      if (!results[c]->filename.empty()) step.filenames.push_back(results[c]->filename);
      frames.push_back(std::move(*results[c]));
    }
    if (frames.empty()) {
      co_return core::fail(core::ErrorCode::kUnavailable,
                           fmt::format("no camera delivered a frame at {:.3f} DT ({})", target,
                                       step.failed_cameras.empty() ? std::string("no cameras")
                                                                   : step.failed_cameras.front()));
    }
    const Measured m = measure_step(unit, frames, o, step.failed_cameras);
    step.fwhm_arcsec = m.fwhm_arcsec;
    step.fwhm_error_arcsec = m.error_arcsec;
    step.n_stars = m.n_stars;
    out.push_back(step);
    if (on_step) on_step(out.back());
  }
  co_return core::ok();
}

control::FocusFit fit_sweep(const std::vector<FocusStep>& steps, int sweep_no,
                            const AutofocusOptions& o, std::string* error) {
  std::vector<control::FocusPoint> points;
  int n_steps = 0;
  for (const auto& s : steps) {
    if (s.sweep == sweep_no) ++n_steps;
    if (s.sweep != sweep_no || !std::isfinite(s.fwhm_arcsec) || s.n_stars < o.min_stars) continue;
    points.push_back({s.position_dt, s.fwhm_arcsec, s.fwhm_error_arcsec, s.n_stars});
  }
  control::FocusFit fit;
  fit.verdict = control::FocusVerdict::kTooFewPoints;
  if (static_cast<int>(points.size()) < o.fit.min_points) {
    fit.message = fmt::format("{} of {} steps had at least {} stars (clouds or no stars?)",
                              points.size(), n_steps, o.min_stars);
    return fit;
  }
  auto r = control::fit_focus_curve(points, o.fit);
  if (!r) {
    *error = r.error().message;
    fit.verdict = control::FocusVerdict::kBadFit;
    fit.message = r.error().message;
    return fit;
  }
  return *r;
}

// The measured points of one sweep, as the search reads them.
struct SweepSummary {
  int n_valid = 0;  // points with a usable FWHM
  bool have_best = false;
  double best_dt = 0.0, best_fwhm = 0.0;
  int end_side = 0;     // the best point is the sweep's lowest (-1) or highest (+1) step
  double slope = kNaN;  // d FWHM / d DT of a line through the valid points, arcsec/DT
  bool have_most = false;
  double most_stars_dt = 0.0;  // the step with the most stars (the sharpest of equals)
};

bool usable(const FocusStep& p, const AutofocusOptions& o) {
  // Far from focus a few noise peaks or fragments of a defocused ring can pass as sharp
  // "stars": points whose FWHM scatter is a quarter of the value or more do not count.
  return std::isfinite(p.fwhm_arcsec) && p.n_stars >= o.min_stars &&
         p.fwhm_error_arcsec < 0.25 * p.fwhm_arcsec;
}

SweepSummary summarize(std::span<const FocusStep> sweep, const AutofocusOptions& o) {
  SweepSummary s;
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_i = 0, first_i = sweep.size(), last_i = 0, most_i = 0;
  int most = 0;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < sweep.size(); ++i) {
    const FocusStep& p = sweep[i];
    // The most stars among the usable points (a defocused ring's fragments are many, sharp and
    // scattered: seed 87's skye scan saw 15 at 4 DT out against 14 near focus), else among all.
    const int score = p.n_stars + (usable(p, o) ? 1 << 20 : 0);
    const bool sharper = score == most && std::isfinite(p.fwhm_arcsec) &&
                         !(sweep[most_i].fwhm_arcsec <= p.fwhm_arcsec);
    if (p.n_stars >= o.min_stars && (score > most || sharper)) {
      most_i = i;
      most = score;
      s.have_most = true;
      s.most_stars_dt = p.position_dt;
    }
    if (!usable(p, o)) continue;
    ++s.n_valid;
    first_i = std::min(first_i, i);
    last_i = i;
    sx += p.position_dt;
    sy += p.fwhm_arcsec;
    sxx += p.position_dt * p.position_dt;
    sxy += p.position_dt * p.fwhm_arcsec;
    if (p.fwhm_arcsec < best) {
      best = p.fwhm_arcsec;
      best_i = i;
    }
  }
  if (s.n_valid == 0) return s;
  s.have_best = true;
  s.best_dt = sweep[best_i].position_dt;
  s.best_fwhm = best;
  // Bracketed only between usable points: an unusable neighbour says nothing about the curve.
  s.end_side = best_i == first_i ? -1 : best_i == last_i ? 1 : 0;
  const double n = s.n_valid, den = n * sxx - sx * sx;
  if (s.n_valid >= 2 && den > 0) s.slope = (n * sxy - sx * sy) / den;
  return s;
}

// A sweep of `step` around `centre` moved inside the travel (narrowed when the travel is short).
void clip_to_travel(double& centre, double& step, int steps, double min_dt, double max_dt) {
  const int half = steps / 2;
  if (2.0 * half * step > max_dt - min_dt) step = (max_dt - min_dt) / (2.0 * half);
  centre = std::clamp(centre, min_dt + half * step, max_dt - half * step);
}

SweepPlan stop_plan(bool failed, std::string reason = {}) {
  SweepPlan p;
  p.stop = true;
  p.failed = failed;
  p.reason = std::move(reason);
  return p;
}

SweepPlan sweep_plan(double centre, double step, int steps) {
  SweepPlan p;
  p.centre_dt = centre;
  p.step_dt = step;
  p.steps = steps;
  return p;
}

// After a sweep with usable FWHMs that did not end the search: refine a bracketed minimum, or
// follow the falling FWHM as far as the FWHM line says focus is (an overestimate: the line
// through a hyperbola's arm meets zero beyond its vertex), so the next sweep brackets it.
SweepPlan follow_fwhm(const SweepSummary& s, const AutofocusOptions& o, double step_dt,
                      double fine) {
  const int half = o.steps / 2;
  if (s.end_side == 0) {
    if (step_dt >= fine - 1e-9 && step_dt <= fine + 1e-9) return stop_plan(true);
    return sweep_plan(s.best_dt, fine, o.steps);
  }
  const int dir = s.end_side;
  const double reach =
      std::isfinite(s.slope) && s.slope * dir < 0 ? s.best_fwhm / std::abs(s.slope) : 0.0;
  const double step = std::clamp(reach / 3.5, fine, std::max(fine, o.max_search_step_dt));
  return sweep_plan(s.best_dt + dir * 0.5 * half * step, step, o.steps);
}

}  // namespace

SweepPlan autofocus_next_sweep(std::span<const FocusStep> sweep, const control::FocusFit& fit,
                               const AutofocusOptions& o, int sweep_no, double centre_dt,
                               double step_dt, double guess_dt, double min_dt, double max_dt,
                               bool scanned) {
  const SweepSummary s = summarize(sweep, o);
  const double fine = o.step_dt * std::max(o.repeat_step_factor, 1.0);
  const bool bracketed = s.have_best && s.end_side == 0;
  // Done on a fine sweep whose fit is good, whose best point lies between usable points and which
  // has as many usable points as the fit needs (a flat row of noisy ~7" values far from focus
  // once fitted a vertex with R^2 0.67).
  if (bracketed && fit.ok() && step_dt <= fine + 1e-9 && s.n_valid >= o.fit.min_points)
    return stop_plan(false);
  if (o.repeat_step_factor <= 0.0)  // no search: the one sweep's fit decides
    return stop_plan(!(fit.ok() && bracketed), fit.ok() && !bracketed
                                                   ? "the best point is an end of the sweep"
                                                   : std::string());
  if (sweep_no >= o.max_sweeps)
    return stop_plan(true, fmt::format("no bracketed fine sweep in {} sweeps", o.max_sweeps));
  const double scan_step = std::max(fine, o.max_search_step_dt);
  const int scan_half = o.scan_steps / 2;
  const bool was_scan = static_cast<int>(sweep.size()) == o.scan_steps && scanned;
  SweepPlan p;
  if (was_scan) {
    // The scan: refine where most stars were seen (a ring far from focus hides its stars).
    if (!s.have_most)
      return stop_plan(true, fmt::format("no stars within {:.2f} DT of the guess {:.3f} DT",
                                         scan_half * scan_step, guess_dt));
    p = sweep_plan(s.most_stars_dt, fine, o.steps);
  } else if (s.n_valid < o.fit.min_points) {
    // Too few usable points to follow: far from focus (or clouds). One scan around the guess.
    if (scanned)
      return stop_plan(true, fmt::format("{} of {} steps had a usable FWHM near {:.3f} DT",
                                         s.n_valid, sweep.size(), centre_dt));
    p = sweep_plan(guess_dt, scan_step, o.scan_steps);
    p.scan = true;
  } else {
    p = follow_fwhm(s, o, step_dt, fine);
    if (p.stop) return p;
  }
  clip_to_travel(p.centre_dt, p.step_dt, p.steps, min_dt, max_dt);
  if (std::abs(p.centre_dt - centre_dt) < 1e-6 && std::abs(p.step_dt - step_dt) < 1e-9)
    return stop_plan(true, fmt::format("the minimum lies beyond the focuser's travel {}..{} DT",
                                       min_dt, max_dt));
  return p;
}

namespace {

std::span<const FocusStep> steps_of_sweep(const std::vector<FocusStep>& steps, int sweep_no) {
  auto first = std::find_if(steps.begin(), steps.end(),
                            [&](const FocusStep& s) { return s.sweep == sweep_no; });
  return {first, steps.end()};
}

asio::awaitable<core::Result<AutofocusResult>> autofocus_body(
    TelescopeUnit& unit, AutofocusRequest request, std::function<void(const FocusStep&)> on_step,
    AutofocusResult& res, double min_dt, double max_dt) {
  const AutofocusOptions& o = request.options;
  const double guess = request.guess_dt.value_or(res.start_dt);
  res.initial_guess_dt = guess;
  double centre = guess, step = o.step_dt;
  int steps = o.steps;
  bool scanned = false;
  std::string error;
  for (int n = 1;; ++n) {
    res.sweeps = n;
    auto sw = sweep(unit, centre, step, steps, n, o, res.steps, on_step);
    if (auto st = co_await std::move(sw); !st) co_return tl::unexpected(st.error());
    res.fit = fit_sweep(res.steps, n, o, &error);
    const SweepPlan plan = autofocus_next_sweep(steps_of_sweep(res.steps, n), res.fit, o, n, centre,
                                                step, guess, min_dt, max_dt, scanned);
    if (plan.stop && (plan.failed || !res.fit.ok())) {
      const std::string why = !plan.reason.empty()       ? plan.reason
                              : !res.fit.message.empty() ? res.fit.message
                                                         : error;
      co_return core::fail(
          core::ErrorCode::kNotConverged,
          fmt::format("focus sweep failed ({}): {}", control::to_string(res.fit.verdict), why));
    }
    if (plan.stop) break;
    scanned = scanned || plan.scan;
    centre = plan.centre_dt;
    step = plan.step_dt;
    steps = plan.steps;
  }
  res.best_focus_dt = res.fit.best_position_dt;
  res.best_focus_error_dt = res.fit.best_position_error_dt;
  res.fwhm_at_best_arcsec = res.fit.fwhm_at_best_arcsec;
  res.r_squared = res.fit.r_squared;
  res.model = res.fit.model;
  auto best_op = unit.move_focuser(res.best_focus_dt);
  auto moved = co_await std::move(best_op);
  if (!moved) co_return tl::unexpected(moved.error());
  res.final_dt = moved->position_dt;
  res.bench_temperature_degc = moved->bench_temperature_degc;
  co_return res;
}

}  // namespace

core::Status AutofocusOptions::validate() const {
  if (steps < 3 || steps % 2 == 0) return invalid("steps", steps, "must be odd and >= 3");
  if (!(std::isfinite(step_dt) && step_dt > 0.0)) return invalid("step_dt", step_dt, "must be > 0");
  if (!(std::isfinite(exptime_s) && exptime_s > 0.0))
    return invalid("exptime_s", exptime_s, "must be > 0");
  if (min_stars < 1) return invalid("min_stars", min_stars, "must be >= 1");
  if (!(std::isfinite(repeat_step_factor) && repeat_step_factor >= 0.0))
    return invalid("repeat_step_factor", repeat_step_factor, "must be >= 0");
  if (!(std::isfinite(max_search_step_dt) && max_search_step_dt > 0.0))
    return invalid("max_search_step_dt", max_search_step_dt, "must be > 0");
  if (max_sweeps < 1) return invalid("max_sweeps", max_sweeps, "must be >= 1");
  if (scan_steps < 3 || scan_steps % 2 == 0 || scan_steps == steps)
    return invalid("scan_steps", scan_steps, "must be odd, >= 3 and differ from steps");
  if (!(std::isfinite(plate_scale_arcsec_per_px) && plate_scale_arcsec_per_px >= 0.0))
    return invalid("plate_scale_arcsec_per_px", plate_scale_arcsec_per_px,
                   "must be >= 0 (0: the telescope's)");
  if (fit.min_points > steps)
    return invalid("fit.min_points", fit.min_points, "must not exceed steps");
  return fit.validate();
}

std::string AutofocusResult::brief() const {
  return fmt::format(
      "best {:.3f}+-{:.3f} DT fwhm {:.2f}\" R2 {:.3f} ({} sweep{}, {} steps, {:.0f} s)",
      best_focus_dt, best_focus_error_dt, fwhm_at_best_arcsec, r_squared, sweeps,
      sweeps == 1 ? "" : "s", steps.size(), seconds);
}

asio::awaitable<core::Result<AutofocusResult>> autofocus(
    TelescopeUnit& unit, AutofocusRequest request, std::function<void(const FocusStep&)> on_step) {
  if (auto st = request.options.validate(); !st) co_return tl::unexpected(st.error());
  if (request.guess_dt && !std::isfinite(*request.guess_dt))
    co_return core::fail(core::ErrorCode::kInvalidArgument, "focus guess must be finite");
  if (!unit.devices().focuser)
    co_return core::fail(core::ErrorCode::kUnavailable, unit.name() + " has no focuser");
  if (unit.devices().cameras.empty())
    co_return core::fail(core::ErrorCode::kUnavailable, unit.name() + " has no cameras");
  auto state_op = unit.focuser_status();
  auto state = co_await std::move(state_op);
  if (!state) co_return tl::unexpected(state.error());
  // The first sweep must lie within the travel (the search clips the later ones to it).
  const double centre = request.guess_dt.value_or(state->position_dt);
  const double half = (request.options.steps / 2) * request.options.step_dt;
  if (centre - half < state->min_dt || centre + half > state->max_dt) {
    co_return core::fail(core::ErrorCode::kOutOfRange,
                         fmt::format("focus sweep {:.3f}..{:.3f} DT leaves the travel {}..{} DT",
                                     centre - half, centre + half, state->min_dt, state->max_dt));
  }
  auto guard = unit.begin_sequence(kFocusing);
  if (!guard) co_return tl::unexpected(guard.error());
  AutofocusResult res;
  res.start_dt = state->position_dt;
  const core::TimePoint t0 = unit.executor().now();
  auto body = autofocus_body(unit, std::move(request), std::move(on_step), res, state->min_dt,
                             state->max_dt);
  auto run = unit.run_cancellable<AutofocusResult>(std::move(body));
  core::Result<AutofocusResult> r = co_await std::move(run);
  if (!r) {
    guard->fail();
    // Back to where it started (not cancellable: the device must be left as it was).
    auto back_op = unit.move_focuser(res.start_dt);
    auto back = co_await std::move(back_op);
    core::Error e = r.error();
    if (!back)
      e.message += "; the focuser could not return to " + fmt::format("{:.3f}", res.start_dt) +
                   " DT: " + back.error().message;
    else
      e.message += fmt::format("; focuser back at {:.3f} DT", back->position_dt);
    co_return tl::unexpected(e);
  }
  r->seconds = seconds_between(t0, unit.executor().now());
  co_return r;
}

asio::awaitable<core::Result<double>> move_focus(TelescopeUnit& unit, double target_dt,
                                                 double deadband_dt) {
  if (!std::isfinite(target_dt))
    co_return core::fail(core::ErrorCode::kInvalidArgument, "focus target must be finite");
  if (!unit.devices().focuser)
    co_return core::fail(core::ErrorCode::kUnavailable, unit.name() + " has no focuser");
  auto state_op = unit.focuser_status();
  auto state = co_await std::move(state_op);
  if (!state) co_return tl::unexpected(state.error());
  if (std::fabs(state->position_dt - target_dt) <= deadband_dt) co_return state->position_dt;
  auto op = unit.move_focuser(target_dt);
  auto moved = co_await std::move(op);
  if (!moved) co_return tl::unexpected(moved.error());
  co_return moved->position_dt;
}

}  // namespace lvmagp::agp
