// Autofocus on the simulated observatory (virtual clock): the sweep ends within 2 % of the minimum
// FWHM of the TRUE focus curve, in one sweep when the guess lies within it and in two otherwise;
// clouds give a clear failure with the focuser back at its start. The true curve is the
// simulator's PSF (Moffat seeing convolved with the f/11.4 defocus disc, sim/psf.hpp) at the
// true seeing of the frames, its FWHM found on the continuous profile; the true best focus and
// the true stage position come from sim/truth.hpp (the code under test never reads them).
#include "agp/autofocus.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "sim/renderer.hpp"
#include "sim/truth.hpp"
#include "sim_unit_fixture.hpp"

namespace lvmagp::agp {
namespace {

using core::ErrorCode;
using sim_devices::testutil::icrs_at;
using sim_devices::testutil::night_start;
using sim_devices::testutil::run;
using sim_devices::testutil::secs;

struct Fixture : testutil::SimUnit {
  explicit Fixture(sim::SimulatedObservatoryOptions o = {}) : SimUnit(o) {}
  void point() { SimUnit::point(icrs_at(120.0, 60.0, clock.now() + secs(30))); }
  double bench_degc() { return obs->weather_at(clock.now()).bench_temperature_degc; }
  double true_best_dt() {
    return sim::TruthAccess::focuser_true_best_focus_dt(*sim->focuser, bench_degc());
  }
  double true_defocus_dt() {
    auto d = sim::TruthAccess::defocus_dt(*obs, "sci", clock.now());
    EXPECT_TRUE(d);
    return *d;
  }
  double true_seeing_arcsec() {
    auto s = sim::TruthAccess::camera_scene(*obs, "sci", "east", clock.now());
    EXPECT_TRUE(s);
    return s->seeing_fwhm_arcsec;
  }
  // FWHM (px) of the simulator's continuous PSF at a defocus, for the true seeing.
  double true_fwhm_px(double defocus_dt, double seeing_arcsec) {
    auto renderer = sim::Renderer::create(obs->options().camera.model);
    EXPECT_TRUE(renderer);
    sim::RenderOptions ro;
    ro.seeing_fwhm_arcsec = seeing_arcsec;
    ro.moffat_beta = obs->options().camera.moffat_beta;
    ro.focus_offset_dt = defocus_dt;
    auto psf = renderer->psf_for(ro);
    EXPECT_TRUE(psf);
    double peak = 0.0;
    for (double r = 0.0; r < psf->radius_px(); r += 0.001) peak = std::max(peak, psf->profile(r));
    double last = 0.0;  // outermost radius above half the peak
    for (double r = 0.0; r < psf->radius_px(); r += 0.001)
      if (psf->profile(r) >= 0.5 * peak) last = r;
    return 2.0 * last;
  }
};

// Where the sweep ended on the true curve: FWHM there over the curve's minimum (at defocus 0).
double true_fwhm_ratio(Fixture& f) {
  const double seeing = f.true_seeing_arcsec();
  return f.true_fwhm_px(f.true_defocus_dt(), seeing) / f.true_fwhm_px(0.0, seeing);
}

TEST(Autofocus, OptionsValidateNamesTheField) {
  AutofocusOptions o;
  EXPECT_TRUE(o.validate());
  o.steps = 6;
  auto st = o.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("steps"), std::string::npos);
  o = {};
  o.step_dt = -0.1;
  EXPECT_FALSE(o.validate());
  o = {};
  o.exptime_s = 0.0;
  EXPECT_FALSE(o.validate());
}

// Guess 0.25 DT off the true best focus: inside the +-0.6 DT sweep, so one sweep.
TEST(Autofocus, GuessInsideTheSweepEndsWithinTwoPercentOfTheTrueMinimumInOneSweep) {
  Fixture f;
  f.point();
  const double truth = f.true_best_dt();
  AutofocusRequest req;
  req.guess_dt = truth + 0.25;
  std::vector<FocusStep> seen;
  auto r = run(f.ex, f.clock,
               autofocus(*f.unit, req, [&](const FocusStep& s) { seen.push_back(s); }), 900.0);
  ASSERT_TRUE(r.value);
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  const AutofocusResult& a = **r.value;
  EXPECT_EQ(a.sweeps, 1);
  EXPECT_EQ(a.steps.size(), 7u);
  EXPECT_EQ(seen.size(), 7u);
  for (const auto& s : a.steps) EXPECT_GE(s.n_stars, 3);
  // Truth: the FWHM at the end lies within 2 % of the true curve's minimum (issue 7).
  const double ratio = true_fwhm_ratio(f);
  EXPECT_LT(ratio, 1.02) << a.brief() << " true best " << truth << " defocus "
                         << f.true_defocus_dt();
  // The reported position is where the fit said (the stage's backlash is hidden, 0.01 DT).
  EXPECT_NEAR(a.final_dt, a.best_focus_dt, 0.002);
  EXPECT_EQ(f.unit->status(), kIdle);
}

// Guess 1.0 DT off: beyond the first sweep, so a second one with 0.4 DT steps.
TEST(Autofocus, GuessOutsideTheSweepTakesTwoSweepsAndStillEndsWithinTwoPercent) {
  Fixture f;
  f.point();
  const double truth = f.true_best_dt();
  AutofocusRequest req;
  req.guess_dt = truth - 1.0;
  auto r = run(f.ex, f.clock, autofocus(*f.unit, req), 1800.0);
  ASSERT_TRUE(r.value);
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  const AutofocusResult& a = **r.value;
  EXPECT_EQ(a.sweeps, 2);
  EXPECT_EQ(a.steps.size(), 14u);
  const double ratio = true_fwhm_ratio(f);
  EXPECT_LT(ratio, 1.02) << a.brief() << " true best " << truth << " defocus "
                         << f.true_defocus_dt();
}

// Guess 0.55 DT below the true best focus: the minimum lies inside the sweep, 0.05 DT from its
// upper end, so the end is the sharpest point measured. Its fit has a vertex inside the sweep,
// but a best point at an end is not bracketed: a second sweep, centred beyond it, brackets it
// (without the rule a curve falling across the whole sweep ended at 4.6x the minimum FWHM).
TEST(Autofocus, BestPointAtAnEndOfTheSweepTakesASecondSweep) {
  Fixture f;
  f.point();
  const double truth = f.true_best_dt();
  AutofocusRequest req;
  req.guess_dt = truth - 0.55;
  auto r = run(f.ex, f.clock, autofocus(*f.unit, req), 1800.0);
  ASSERT_TRUE(r.value);
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  const AutofocusResult& a = **r.value;
  // The first sweep's sharpest point is its upper end.
  const FocusStep* sharpest = nullptr;
  for (const auto& s : a.steps)
    if (s.sweep == 1 && (!sharpest || s.fwhm_arcsec < sharpest->fwhm_arcsec)) sharpest = &s;
  ASSERT_NE(sharpest, nullptr);
  EXPECT_NEAR(sharpest->position_dt, *req.guess_dt + 0.6, 0.02);
  EXPECT_EQ(a.sweeps, 2);
  // The second sweep lies above the first one's end by half its reach (3 x 0.4 / 2 DT).
  double lo2 = 1e9, hi2 = -1e9;
  for (const auto& s : a.steps)
    if (s.sweep == 2) {
      lo2 = std::min(lo2, s.position_dt);
      hi2 = std::max(hi2, s.position_dt);
    }
  EXPECT_NEAR(0.5 * (lo2 + hi2), *req.guess_dt + 0.6 + 0.6, 0.02);
  const double ratio = true_fwhm_ratio(f);
  EXPECT_LT(ratio, 1.02) << a.brief() << " true best " << truth << " defocus "
                         << f.true_defocus_dt();
}

// Far from focus (a night's temperature alone moves it 2-2.5 DT): the first sweep sees a curve
// falling towards one end, or too few stars; the search follows the falling FWHM with larger
// steps until the minimum is bracketed, then a fine sweep fits it. Within 2 % of the true minimum
// from 2.5 and 4.5 DT below and above the true focus, never back at the start.
TEST(Autofocus, FarFromFocusTheSearchBracketsTheMinimumAndEndsWithinTwoPercent) {
  for (double off : {-4.5, -2.5, 2.5, 4.5}) {
    Fixture f;
    f.point();
    const double truth = f.true_best_dt();
    AutofocusRequest req;
    req.guess_dt = truth + off;
    std::vector<FocusStep> seen;
    auto r = run(f.ex, f.clock,
                 autofocus(*f.unit, req, [&](const FocusStep& s) { seen.push_back(s); }), 3600.0);
    ASSERT_TRUE(r.value) << off;
    if (!*r.value || true_fwhm_ratio(f) >= 1.02) {  // the sweeps, to see where it went
      std::string t;
      for (const auto& s : seen)
        t += fmt::format("{} {:.2f} {:.2f}+-{:.2f} n{}\n", s.sweep, s.position_dt, s.fwhm_arcsec,
                         s.fwhm_error_arcsec, s.n_stars);
      std::printf("off %.1f truth %.2f\n%s", off, truth, t.c_str());
    }
    ASSERT_TRUE(*r.value) << off << ": " << r.value->error().brief();
    const AutofocusResult& a = **r.value;
    EXPECT_GE(a.sweeps, 2) << off;
    EXPECT_LE(a.sweeps, AutofocusOptions{}.max_sweeps) << off;
    const double ratio = true_fwhm_ratio(f);
    EXPECT_LT(ratio, 1.02) << off << ": " << a.brief() << " true best " << truth << " defocus "
                           << f.true_defocus_dt();
  }
}

FocusStep point_at(int sweep, double dt, double fwhm, int n_stars = 20) {
  FocusStep s;
  s.sweep = sweep;
  s.position_dt = dt;
  s.fwhm_arcsec = fwhm;
  s.fwhm_error_arcsec = 0.02 * fwhm;
  s.n_stars = n_stars;
  return s;
}

// A V of slope 2"/DT with its vertex at `vertex` (FWHM 1" there), sampled on a sweep.
std::vector<FocusStep> v_sweep(double centre, double step, double vertex, int n_stars = 20) {
  std::vector<FocusStep> out;
  for (int i = -3; i <= 3; ++i) {
    const double x = centre + i * step;
    out.push_back(point_at(1, x, std::hypot(1.0, 2.0 * (x - vertex)), n_stars));
  }
  return out;
}

control::FocusFit fit_of(control::FocusVerdict v) {
  control::FocusFit f;
  f.verdict = v;
  return f;
}

TEST(Autofocus, TheSearchPlanFollowsTheFallingFwhmWithStepsFromItsSlope) {
  const AutofocusOptions o;
  using control::FocusVerdict;
  // Bracketed at the fine step with a good fit: done.
  auto done = autofocus_next_sweep(v_sweep(40, 0.2, 40.1), fit_of(FocusVerdict::kOk), o, 1, 40, 0.2,
                                   40, 0, 80, false);
  EXPECT_TRUE(done.stop);
  EXPECT_FALSE(done.failed);
  // Falling towards the low end, focus 3 DT below it: downwards, a step from the line's reach
  // (the line through the arm meets zero ~ FWHM / slope below the end), clipped to the maximum.
  auto down = autofocus_next_sweep(v_sweep(40, 0.2, 36.4), fit_of(FocusVerdict::kOutsideSweep), o,
                                   1, 40, 0.2, 40, 0, 80, false);
  ASSERT_FALSE(down.stop);
  EXPECT_LT(down.centre_dt, 39.4);
  EXPECT_GT(down.step_dt, 0.4);
  EXPECT_LE(down.step_dt, o.max_search_step_dt);
  EXPECT_LE(down.centre_dt - 3 * down.step_dt, 36.4);  // the next sweep reaches the focus
  // Close beyond the end: the doubled step, half its reach further out.
  auto near = autofocus_next_sweep(v_sweep(40, 0.2, 39.3), fit_of(FocusVerdict::kOutsideSweep), o,
                                   1, 40, 0.2, 40, 0, 80, false);
  ASSERT_FALSE(near.stop);
  EXPECT_NEAR(near.step_dt, 0.4, 1e-9);
  EXPECT_NEAR(near.centre_dt, 39.4 - 0.6, 1e-9);
  // A bracketed coarse sweep is refined at the fine step around its best point.
  auto refine = autofocus_next_sweep(v_sweep(37, 1.0, 36.9), fit_of(FocusVerdict::kOk), o, 2, 37,
                                     1.0, 40, 0, 80, false);
  ASSERT_FALSE(refine.stop);
  EXPECT_NEAR(refine.centre_dt, 37.0, 1e-9);
  EXPECT_NEAR(refine.step_dt, 0.4, 1e-9);
}

TEST(Autofocus, TooFewStarsScanAroundTheGuessThenRefineWhereMostStarsWere) {
  const AutofocusOptions o;
  using control::FocusVerdict;
  auto none = v_sweep(40, 0.2, 40, 0);
  auto scan = autofocus_next_sweep(none, fit_of(FocusVerdict::kTooFewPoints), o, 1, 40, 0.2, 40, 0,
                                   80, false);
  ASSERT_FALSE(scan.stop);
  EXPECT_TRUE(scan.scan);
  EXPECT_EQ(scan.steps, o.scan_steps);
  EXPECT_NEAR(scan.centre_dt, 40.0, 1e-9);
  EXPECT_NEAR(scan.step_dt, o.max_search_step_dt, 1e-9);
  // The scan saw stars 3 DT below the guess only: a fine sweep there.
  std::vector<FocusStep> scanned;
  for (int i = -5; i <= 5; ++i)
    scanned.push_back(point_at(2, 40 + i, 3.0, i == -3 ? 25 : i == -2 ? 12 : 1));
  auto refine = autofocus_next_sweep(scanned, fit_of(FocusVerdict::kTooFewPoints), o, 2, 40, 1.0,
                                     40, 0, 80, true);
  ASSERT_FALSE(refine.stop);
  EXPECT_NEAR(refine.centre_dt, 37.0, 1e-9);
  EXPECT_NEAR(refine.step_dt, 0.4, 1e-9);
  EXPECT_EQ(refine.steps, o.steps);
  // A scan without a star anywhere: no focus, said so.
  std::vector<FocusStep> empty(11, point_at(2, 40, std::nan(""), 0));
  auto fail = autofocus_next_sweep(empty, fit_of(FocusVerdict::kTooFewPoints), o, 2, 40, 1.0, 40, 0,
                                   80, true);
  EXPECT_TRUE(fail.stop);
  EXPECT_TRUE(fail.failed);
  EXPECT_NE(fail.reason.find("no stars"), std::string::npos);
}

// Far from focus a sweep of noisy ~7" values can fit a "minimum" (seed 14's sci: R^2 0.67, 8x the
// true minimum FWHM): with fewer usable points than the fit needs it is not accepted; the scan
// follows.
TEST(Autofocus, AFlatNoisySweepIsNotAFocusEvenWhenItFits) {
  const AutofocusOptions o;
  std::vector<FocusStep> flat;
  const double fwhm[7] = {7.99, 7.27, 7.02, 7.95, 12.4, 8.30, 3.65};
  const double err[7] = {0.74, 2.04, 2.12, 1.97, 0.0, 4.61, 2.57};
  const int n[7] = {11, 6, 7, 8, 1, 3, 2};
  for (int i = 0; i < 7; ++i) {
    flat.push_back(point_at(1, 39.4 + 0.2 * i, fwhm[i], n[i]));
    flat.back().fwhm_error_arcsec = err[i];
  }
  auto p = autofocus_next_sweep(flat, fit_of(control::FocusVerdict::kOk), o, 1, 40, 0.2, 40, 0, 80,
                                false);
  EXPECT_FALSE(p.stop);
  EXPECT_TRUE(p.scan);
}

TEST(Autofocus, TheSearchPlanStaysInsideTheTravelAndStopsAtItsEnd) {
  const AutofocusOptions o;
  using control::FocusVerdict;
  // Falling towards the low end at the bottom of the travel: the next sweep is clipped to it.
  auto clipped = autofocus_next_sweep(v_sweep(2, 0.2, -5), fit_of(FocusVerdict::kOutsideSweep), o,
                                      1, 2, 0.2, 2, 0, 80, false);
  ASSERT_FALSE(clipped.stop);
  EXPECT_GE(clipped.centre_dt - 3 * clipped.step_dt, -1e-9);
  // The same sweep again (already at the travel's end): the minimum is beyond the travel.
  auto beyond = autofocus_next_sweep(v_sweep(clipped.centre_dt, clipped.step_dt, -5),
                                     fit_of(FocusVerdict::kOutsideSweep), o, 2, clipped.centre_dt,
                                     clipped.step_dt, 2, 0, 80, false);
  EXPECT_TRUE(beyond.stop);
  EXPECT_TRUE(beyond.failed);
  EXPECT_NE(beyond.reason.find("travel"), std::string::npos);
  // The sweep budget ends the search.
  auto spent = autofocus_next_sweep(v_sweep(40, 0.2, 30), fit_of(FocusVerdict::kOutsideSweep), o,
                                    o.max_sweeps, 40, 0.2, 40, 0, 80, false);
  EXPECT_TRUE(spent.stop);
  EXPECT_TRUE(spent.failed);
}

// Thick clouds everywhere (10 mag): no stars, a clear failure, the focuser back at its start.
TEST(Autofocus, CloudsFailClearlyAndReturnTheFocuserToItsStart) {
  sim::SimulatedObservatoryOptions o;
  o.atmosphere.cloud_fraction = 1.0;
  o.atmosphere.cloud_max_extinction_mag = 10.0;
  Fixture f(o);
  f.point();
  auto before = run(f.ex, f.clock, f.unit->devices().focuser->status());
  ASSERT_TRUE(before.value && *before.value);
  const double start = (*before.value)->position_dt;
  AutofocusRequest req;
  req.guess_dt = start + 0.3;
  auto r = run(f.ex, f.clock, autofocus(*f.unit, req), 900.0);
  ASSERT_TRUE(r.value);
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kNotConverged);
  EXPECT_NE(r.value->error().message.find("stars"), std::string::npos) << r.value->error().brief();
  auto after = run(f.ex, f.clock, f.unit->devices().focuser->status());
  ASSERT_TRUE(after.value && *after.value);
  EXPECT_NEAR((*after.value)->position_dt, start, 1e-6);
  EXPECT_EQ(f.unit->status() & kFocusing, 0u);
}

// A sweep beyond the travel fails before anything moves.
TEST(Autofocus, SweepBeyondTheTravelFailsWithoutMoving) {
  Fixture f;
  auto before = run(f.ex, f.clock, f.unit->devices().focuser->status());
  ASSERT_TRUE(before.value && *before.value);
  AutofocusRequest req;
  req.guess_dt = (*before.value)->max_dt;
  auto r = run(f.ex, f.clock, autofocus(*f.unit, req), 60.0);
  ASSERT_TRUE(r.value);
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kOutOfRange);
  auto after = run(f.ex, f.clock, f.unit->devices().focuser->status());
  EXPECT_EQ((*after.value)->position_dt, (*before.value)->position_dt);
}

// move_focus: within the deadband it does not move; otherwise it goes there.
TEST(Autofocus, MoveFocusHonoursTheDeadband) {
  Fixture f;
  auto before = run(f.ex, f.clock, f.unit->devices().focuser->status());
  const double p0 = (*before.value)->position_dt;
  auto same = run(f.ex, f.clock, move_focus(*f.unit, p0 + 0.005, 0.01));
  ASSERT_TRUE(same.value && *same.value);
  EXPECT_EQ(**same.value, p0);
  auto moved = run(f.ex, f.clock, move_focus(*f.unit, p0 + 0.5, 0.01));
  ASSERT_TRUE(moved.value && *moved.value);
  EXPECT_NEAR(**moved.value, p0 + 0.5, 0.003);
  auto bad = run(f.ex, f.clock, move_focus(*f.unit, std::nan(""), 0.01));
  ASSERT_TRUE(bad.value);
  EXPECT_FALSE(*bad.value);
}

}  // namespace
}  // namespace lvmagp::agp
