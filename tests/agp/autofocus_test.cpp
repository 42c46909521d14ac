// Autofocus on the simulated observatory (virtual clock): the sweep ends within 2 % of the minimum
// FWHM of the TRUE focus curve, in one sweep when the guess lies within it and in two otherwise;
// clouds give a clear failure with the focuser back at its start. The true curve is the
// simulator's PSF (Moffat seeing convolved with the f/11.4 defocus disc, sim/psf.hpp) at the
// true seeing of the frames, its FWHM found on the continuous profile; the true best focus and
// the true stage position come from sim/truth.hpp (the code under test never reads them).
#include "agp/autofocus.hpp"

#include <algorithm>
#include <cmath>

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
