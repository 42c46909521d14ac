// TelescopeUnit on the simulated observatory (virtual clock): acquisition from blind pointing,
// the guide loop in both modes against the mount's unguided drift, a camera failing mid-guide,
// stop(), and bad input that leaves the devices untouched. The unit sees only frames and device
// status; the test reads the truth (sim/truth.hpp) to measure where the telescope really points.
#include "agp/telescope_unit.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <asio/co_spawn.hpp>

#include "../devices/devices_test_util.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "devices/sim_drivers.hpp"
#include "sim/truth.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {
namespace {

using core::ErrorCode;
using devices::testutil::icrs_at;
using devices::testutil::night_start;
using devices::testutil::run;
using devices::testutil::secs;

struct Fixture {
  explicit Fixture(std::string tel = "sci", sim::SimulatedObservatoryOptions o = {})
      : clock(night_start()), ex(clock), name(tel) {
    auto cat = astrometry::SyntheticCatalog::create({});
    EXPECT_TRUE(cat);
    catalog = *cat;
    auto ob =
        sim::SimulatedObservatory::create(core::default_observatory_config(), o, clock, catalog);
    EXPECT_TRUE(ob) << (ob ? "" : ob.error().brief());
    obs = std::move(*ob);
    auto d = devices::make_sim_devices(*obs, ex, tel);
    EXPECT_TRUE(d);
    auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog);
    EXPECT_TRUE(solver);
    auto u = TelescopeUnit::create(std::move(*d), obs->config(), ex, *solver, catalog);
    EXPECT_TRUE(u) << (u ? "" : u.error().brief());
    unit = std::move(*u);
    sim = *obs->telescope(tel);
  }
  // The true pointing at the IFU centre minus the target, on the sky (east, north) arcsec.
  std::array<double, 2> true_error(core::SkyPosition target) {
    auto m = sim::TruthAccess::mount(*sim->mount, clock.now());
    EXPECT_TRUE(m);
    const core::SkyPosition p = m->true_j2000;
    const double dra = (p.ra - target.ra).wrap_pm180().arcsec() * target.dec.cos();
    const double ddec = (p.dec - target.dec).arcsec();
    return {dra, ddec};
  }
  double true_pa_deg() {
    auto f = sim::TruthAccess::field(*obs, name, clock.now());
    EXPECT_TRUE(f);
    return f->pa.deg();
  }

  core::VirtualClock clock;
  actor::Executor ex;
  std::string name;
  std::shared_ptr<const astrometry::Catalog> catalog;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::unique_ptr<TelescopeUnit> unit;
  sim::TelescopeSim* sim = nullptr;
};

TEST(TelescopeUnit, CreateChecksTheDevicesAgainstTheConfig) {
  Fixture f;
  auto d = devices::make_sim_devices(*f.obs, f.ex, "sci");
  ASSERT_TRUE(d);
  d->kmirror.reset();  // config says sci has a K-mirror
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, f.catalog);
  auto u = TelescopeUnit::create(std::move(*d), f.obs->config(), f.ex, *solver, f.catalog);
  ASSERT_FALSE(u);
  EXPECT_EQ(u.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(f.unit->status(), kIdle);
  EXPECT_EQ(status_labels(kAcquiring | kExposing), "ACQUIRING,EXPOSING");
}

// Issue 7: blind-pointing errors up to 10' (the simulator's default misalignment: 4' rms, 10'
// max) end below 0.2" (true error, read from the truth) in at most 2 corrections.
TEST(TelescopeUnit, AcquiresRandomTargetsFromBlindPointingToBelowPoint2Arcsec) {
  Fixture f;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> az(0, 360), alt(35, 80);
  const int n = 6;  // as many as fit in the test time budget; bench has the larger statistic
  int ok = 0;
  for (int i = 0; i < n; ++i) {
    const core::SkyPosition target = icrs_at(az(rng), alt(rng), f.clock.now() + secs(30));
    AcquireRequest req;
    req.target = target;
    req.pa_deg = 0.0;
    req.tolerance_arcsec = 0.2;
    req.max_iterations = 2;
    auto r = run(f.ex, f.clock, f.unit->acquire(req), 900.0);
    ASSERT_TRUE(r.value);
    ASSERT_TRUE(*r.value) << r.value->error().brief();
    const AcquisitionResult& a = **r.value;
    ASSERT_FALSE(a.steps.empty());
    const auto e = f.true_error(target);
    const double err = std::hypot(e[0], e[1]);
    // The first solve saw the blind-pointing error (more than an arcsec, at most ~10').
    EXPECT_GT(a.steps.front().error_arcsec, 1.0);
    EXPECT_LT(a.steps.front().error_arcsec, 660.0);
    EXPECT_LE(a.corrections, 2);
    if (a.converged && err < 0.2) ++ok;
    EXPECT_LT(err, 0.2) << "target " << i << " true error " << err << "\", solved "
                        << a.final_error_arcsec << "\" after " << a.corrections;
    EXPECT_EQ(f.unit->status(), kIdle);
  }
  EXPECT_EQ(ok, n);
  // Every solved step is a (commanded, solved) pair for the pointing model.
  EXPECT_GE(f.unit->pointing_records().size(), static_cast<std::size_t>(n));
}

TEST(TelescopeUnit, BadTargetsFailClearlyAndLeaveTheDevicesUntouched) {
  Fixture f;
  auto before = run(f.ex, f.clock, f.unit->devices().mount->status());
  ASSERT_TRUE(before.value && *before.value);
  AcquireRequest req;
  req.target = {core::Angle::from_deg(10), core::Angle::from_deg(95)};
  auto r = run(f.ex, f.clock, f.unit->acquire(req));
  ASSERT_TRUE(r.value);
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.value->error().message.find("Dec"), std::string::npos);
  // 10 deg altitude: below the 20 deg limit.
  req.target = icrs_at(90, 10, f.clock.now());
  r = run(f.ex, f.clock, f.unit->acquire(req));
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(r.value->error().message.find("altitude"), std::string::npos);
  // Unknown fiber; fiber on a telescope without a selector.
  req.target = icrs_at(90, 60, f.clock.now());
  req.fiber = "P1-1";
  r = run(f.ex, f.clock, f.unit->acquire(req));
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kInvalidArgument);
  auto after = run(f.ex, f.clock, f.unit->devices().mount->status());
  EXPECT_FALSE((*after.value)->slewing);
  EXPECT_DOUBLE_EQ((*after.value)->j2000.ra.deg(), (*before.value)->j2000.ra.deg());
  EXPECT_DOUBLE_EQ((*after.value)->j2000.dec.deg(), (*before.value)->j2000.dec.deg());
  auto km = run(f.ex, f.clock, f.unit->devices().kmirror->status());
  EXPECT_FALSE((*km.value)->slewing);
  EXPECT_EQ(f.unit->status(), kIdle);
  // Bad guide requests and offsets outside a guide.
  GuideRequest g;
  g.exptime_s = -1;
  auto gr = run(f.ex, f.clock, f.unit->guide(g));
  ASSERT_FALSE(*gr.value);
  EXPECT_EQ(gr.value->error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(f.unit->offset({}).error().code, ErrorCode::kUnavailable);
  GuideOffset big;
  big.ra_arcsec = 5000;
  EXPECT_EQ(big.validate().error().code, ErrorCode::kOutOfRange);
}

struct GuideRun {
  std::vector<double> ra, dec, pa;  // true errors after the first 60 s of guiding
  std::vector<GuideIteration> iterations;
  core::Result<GuideSummary> summary = core::fail(ErrorCode::kInternal, "not run");
};

GuideRun guide_for(Fixture& f, GuideMode mode, double minutes,
                   std::function<void(const GuideIteration&)> extra = {}) {
  GuideRun out;
  const core::SkyPosition target = icrs_at(200, 60, f.clock.now() + secs(30));
  core::TimePoint guiding_since{};
  f.unit->on_guide_iteration([&](const GuideIteration& gi) {
    out.iterations.push_back(gi);
    if (extra) extra(gi);
    if ((gi.status & kGuiding) == 0 || !gi.measured) return;
    if (guiding_since == core::TimePoint{}) guiding_since = gi.time;
    if (gi.time - guiding_since < secs(60)) return;
    const auto e = f.true_error(target);
    out.ra.push_back(e[0]);
    out.dec.push_back(e[1]);
    out.pa.push_back(f.true_pa_deg());
  });
  GuideRequest req;
  req.target = target;
  req.mode = mode;
  req.duration_s = minutes * 60.0;
  auto r = run(f.ex, f.clock, f.unit->guide(req), minutes * 60.0 + 900.0);
  if (r.value) out.summary = std::move(*r.value);
  f.unit->on_guide_iteration({});
  return out;
}

double rms_about(const std::vector<double>& v, double centre) {
  double s = 0;
  for (double x : v) s += (x - centre) * (x - centre);
  return v.empty() ? NAN : std::sqrt(s / v.size());
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / v.size();
}

// Issue 7 / Req. 12-13: 15 virtual minutes against the mount's unguided drift (34" rms over 7
// min by default): true RMS < 0.3" per axis about the target, PA within 0.012 deg of its mean
// (the K-mirror holds the ICRS PA; the truth reports it in the frame of date, a constant offset).
TEST(TelescopeUnit, FullModeGuidesFifteenMinutesBelowPoint3ArcsecRms) {
  Fixture f;
  GuideRun g = guide_for(f, GuideMode::kFull, 15.0);
  ASSERT_TRUE(g.summary) << g.summary.error().brief();
  EXPECT_EQ(g.summary->end_reason, "duration");
  ASSERT_GT(g.ra.size(), 100u);  // ~5 s per frame
  EXPECT_LT(rms_about(g.ra, 0.0), 0.3);
  EXPECT_LT(rms_about(g.dec, 0.0), 0.3);
  const double pa0 = mean(g.pa);
  for (double pa : g.pa) EXPECT_LT(std::abs(pa - pa0), 0.012);
  EXPECT_EQ(f.unit->status(), kIdle);
  // The CSV row has as many columns as the header.
  const std::string row = g.iterations.back().csv_row();
  const std::string header = guide_log_header();
  EXPECT_EQ(std::count(row.begin(), row.end(), ','), std::count(header.begin(), header.end(), ','));
}

// Paper mode (translation only, 3 stars per camera): Req. 12, RMS < 1" per axis.
TEST(TelescopeUnit, PaperModeGuidesFifteenMinutesBelowOneArcsecRms) {
  Fixture f;
  GuideRun g = guide_for(f, GuideMode::kPaper, 15.0);
  ASSERT_TRUE(g.summary) << g.summary.error().brief();
  ASSERT_GT(g.ra.size(), 100u);
  EXPECT_LT(rms_about(g.ra, 0.0), 1.0);
  EXPECT_LT(rms_about(g.dec, 0.0), 1.0);
}

// A camera failing mid-guide is reported in every iteration while it fails; the other camera
// keeps guiding, and the failed one is used again when it returns.
TEST(TelescopeUnit, CameraFailingMidGuideIsReportedAndGuidingRecovers) {
  Fixture f;
  sim::CameraSim* west = *f.obs->camera("sci", "west");
  int n = 0, reported = 0, measured_during = 0, used_after = 0;
  GuideRun g = guide_for(f, GuideMode::kFull, 4.0, [&](const GuideIteration& gi) {
    ++n;
    if (n == 15) west->inject_fault("test: cable unplugged");
    if (n == 30) west->clear_fault();
    if (n > 15 && n <= 30) {
      if (!gi.failed_cameras.empty() && gi.failed_cameras[0] == "west") ++reported;
      if (gi.measured) ++measured_during;
    }
    if (n > 32)
      for (const auto& c : gi.field.cameras)
        if (c.camera == "west" && c.solved) ++used_after;
  });
  ASSERT_TRUE(g.summary) << g.summary.error().brief();
  EXPECT_GE(reported, 14);
  EXPECT_GE(measured_during, 12);
  EXPECT_GT(used_after, 5);
  EXPECT_LT(rms_about(g.ra, 0.0), 0.3);
  EXPECT_LT(rms_about(g.dec, 0.0), 0.3);
}

// stop() ends a running guide at its next await; the unit is idle again and accepts a new one.
TEST(TelescopeUnit, StopEndsTheGuideLoop) {
  Fixture f;
  GuideRequest req;
  req.target = icrs_at(150, 55, f.clock.now() + secs(30));
  int n = 0;
  f.unit->on_guide_iteration([&](const GuideIteration&) {
    if (++n == 3) f.unit->stop();
  });
  auto r = run(f.ex, f.clock, f.unit->guide(req), 1200.0);
  ASSERT_TRUE(r.value);
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  EXPECT_EQ((*r.value)->end_reason, "stopped");
  EXPECT_EQ(n, 3);
  EXPECT_EQ(f.unit->status(), kIdle);
}

}  // namespace
}  // namespace lvmagp::agp
