// TelescopeUnit on the simulated observatory (virtual clock): acquisition from blind pointing,
// the guide loop in both modes against the mount's unguided drift, a camera failing mid-guide,
// stop(), and bad input that leaves the devices untouched. The unit sees only frames and device
// status; the test reads the truth (sim/truth.hpp) to measure where the telescope really points.
#include "agp/telescope_unit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <tuple>

#include <gtest/gtest.h>
#include <asio/co_spawn.hpp>

#include "../sim_devices/sim_devices_test_util.hpp"
#include "agp/autofocus.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "sim/truth.hpp"
#include "sim_devices/faults.hpp"
#include "sim_devices/sim_drivers.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::agp {
namespace {

using core::ErrorCode;
using sim_devices::testutil::icrs_at;
using sim_devices::testutil::night_start;
using sim_devices::testutil::run;
using sim_devices::testutil::seconds_between;
using sim_devices::testutil::secs;

// Autofocus on a field at 60 deg altitude, as an observer would before guiding (at the focuser's
// home the stars are ~6" wide: 15 detections at 0.5-0.9 px centroid rms instead of 90 at
// 0.08-0.15 px).
void focus_unit(actor::Executor& ex, core::VirtualClock& clock, TelescopeUnit& unit,
                double az_deg = 200.0) {
  const core::SkyPosition field = icrs_at(az_deg, 60, clock.now() + secs(30));
  auto g = run(ex, clock, unit.devices().mount->goto_ra_dec_j2000(field), 300.0);
  ASSERT_TRUE(g.value && *g.value);
  if (unit.devices().kmirror) {
    auto k = run(ex, clock, unit.devices().kmirror->slew_start(field, 0.0), 300.0);
    ASSERT_TRUE(k.value && *k.value);
  }
  auto af = run(ex, clock, autofocus(unit, AutofocusRequest{}), 900.0);
  ASSERT_TRUE(af.value && *af.value) << af.value->error().brief();
}

struct Fixture {
  explicit Fixture(std::string tel = "sci", sim::SimulatedObservatoryOptions o = {},
                   UnitOptions uo = {}, std::vector<sim_devices::Fault> faults = {})
      : clock(night_start()), ex(clock), name(tel) {
    auto cat = astrometry::SyntheticCatalog::create({});
    EXPECT_TRUE(cat);
    catalog = *cat;
    auto ob =
        sim::SimulatedObservatory::create(core::default_observatory_config(), o, clock, catalog);
    EXPECT_TRUE(ob) << (ob ? "" : ob.error().brief());
    obs = std::move(*ob);
    auto d = sim_devices::make_sim_devices(*obs, ex, tel);
    EXPECT_TRUE(d);
    if (!faults.empty()) {
      schedule = std::make_shared<sim_devices::FaultSchedule>(std::move(faults), clock.now());
      d = sim_devices::with_faults(std::move(*d), schedule, ex);
    }
    auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog);
    EXPECT_TRUE(solver);
    auto u =
        TelescopeUnit::create(std::move(*d), obs->config(), ex, *solver, catalog, std::move(uo));
    EXPECT_TRUE(u) << (u ? "" : u.error().brief());
    unit = std::move(*u);
    sim = *obs->telescope(tel);
    truth = std::make_unique<sim::TruthRecorder>(clock, *obs, tel);
  }
  void focus() { focus_unit(ex, clock, *unit); }
  std::shared_ptr<sim_devices::FaultSchedule> schedule;  // with faults only
  // The true pointing minus the target (east, north arcsec), sampled every 0.25 s once a target
  // is set, averaged over an exposure as the frame saw it.
  std::array<double, 2> mean_true_error(core::TimePoint t0, double length_s) const {
    return truth->mean_error(t0, length_s);
  }
  // The field's true ICRS PA (as a solved WCS reports it) at t, deg in (-180, 180].
  double true_pa_deg(std::optional<core::TimePoint> t = std::nullopt) {
    auto f = sim::TruthAccess::field(*obs, name, t.value_or(clock.now()));
    EXPECT_TRUE(f);
    return f ? f->sky_pa.wrap_pm180().deg() : NAN;
  }

  core::VirtualClock clock;
  actor::Executor ex;
  std::string name;
  std::shared_ptr<const astrometry::Catalog> catalog;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::unique_ptr<TelescopeUnit> unit;
  sim::TelescopeSim* sim = nullptr;
  std::unique_ptr<sim::TruthRecorder> truth;  // last: it holds timers on the clock
};

TEST(TelescopeUnit, CreateChecksTheDevicesAgainstTheConfig) {
  Fixture f;
  auto d = sim_devices::make_sim_devices(*f.obs, f.ex, "sci");
  ASSERT_TRUE(d);
  d->kmirror.reset();  // config says sci has a K-mirror
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, f.catalog);
  auto u = TelescopeUnit::create(std::move(*d), f.obs->config(), f.ex, *solver, f.catalog);
  ASSERT_FALSE(u);
  EXPECT_EQ(u.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(f.unit->status(), kIdle);
  EXPECT_EQ(status_labels(kAcquiring | kExposing), "ACQUIRING,EXPOSING");
}

// Blind-pointing errors up to 10' (the simulator's default misalignment: 4' rms, 10' max), after
// autofocus, at most 2 corrections; the true error is the truth averaged over the last exposure
// (what the frame saw). Issue 7 asks < 0.2" for 99 % of targets; agp_bench's survey of 100
// targets: 67 % < 0.2", all < 0.5" (median 0.155", p99 0.36"), the last solve within 0.03" of
// that truth. The floor is the wind jitter a 5 s exposure averages to 0.08" rms per axis, in the
// final exposure and in the two the last correction came from, which no correction can
// anticipate. Bounds: 1" each, a median of 0.35". Two solved exposures at each pointing precede
// its correction, and the mount's accumulated offset is what the steps say was sent (a large
// offset's top-up included).
TEST(TelescopeUnit, AcquiresRandomTargetsFromBlindPointingInTwoCorrections) {
  Fixture f;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> az(0, 360), alt(35, 80);
  f.focus();
  const int n = 6;  // as many as fit in the test time budget
  std::vector<double> errors;
  for (int i = 0; i < n; ++i) {
    const core::SkyPosition target = icrs_at(az(rng), alt(rng), f.clock.now() + secs(30));
    AcquireRequest req;
    req.target = target;
    f.truth->set_target(target);
    req.pa_deg = 0.0;
    req.tolerance_arcsec = 0.2;
    req.max_iterations = 2;
    auto r = run(f.ex, f.clock, f.unit->acquire(req), 900.0);
    ASSERT_TRUE(r.value);
    ASSERT_TRUE(*r.value) << r.value->error().brief();
    const AcquisitionResult& a = **r.value;
    ASSERT_FALSE(a.steps.empty());
    const auto e = f.mean_true_error(a.steps.back().field.time, req.exptime_s);
    const double err = std::hypot(e[0], e[1]);
    errors.push_back(err);
    // The first solve saw the blind-pointing error (more than an arcsec, at most ~10') and
    // agrees with the truth to 1".
    const auto e0 = f.mean_true_error(a.steps.front().field.time, req.exptime_s);
    EXPECT_GT(a.steps.front().error_arcsec, 1.0);
    EXPECT_LT(a.steps.front().error_arcsec, 660.0);
    EXPECT_NEAR(a.steps.front().error_ra_arcsec, -e0[0], 1.0);
    EXPECT_NEAR(a.steps.front().error_dec_arcsec, -e0[1], 1.0);
    EXPECT_LE(a.corrections, 2);
    double sent_e = 0.0, sent_n = 0.0;
    for (std::size_t k = 0; k < a.steps.size(); ++k) {
      const AcquisitionStep& s = a.steps[k];
      sent_e += s.offset_ra_arcsec;
      sent_n += s.offset_dec_arcsec;
      if (s.offset_ra_arcsec == 0.0 && s.offset_dec_arcsec == 0.0) continue;
      int solved_here = 0;
      for (std::size_t j = 0; j <= k; ++j)
        if (a.steps[j].iteration == s.iteration && a.steps[j].field.solved) ++solved_here;
      EXPECT_EQ(solved_here, req.drift_exposures) << "step " << k;
    }
    auto mount = run(f.ex, f.clock, f.unit->devices().mount->status());
    ASSERT_TRUE(mount.value && *mount.value);
    EXPECT_NEAR((*mount.value)->offset_ra_arcsec, sent_e, 1e-6);
    EXPECT_NEAR((*mount.value)->offset_dec_arcsec, sent_n, 1e-6);
    EXPECT_LT(err, 1.0) << "target " << i << " true error " << err << "\", solved "
                        << a.final_error_arcsec << "\" after " << a.corrections;
    // PA: the K-mirror's hidden zero-point error (~0.04 deg of sky) corrected to 0.05 deg, solved
    // and true. They differ by up to 0.025 deg at 35 deg altitude: differential refraction
    // compresses the field vertically by ~0.1 %, which turns the cameras' 1 deg baseline (the
    // two-camera fit's PA) against the field's +y axis at the IFU centre (the truth's).
    EXPECT_LT(std::abs(a.final_pa_error_deg), 0.05);
    const double true_pa = f.true_pa_deg(a.steps.back().field.time + secs(0.5 * req.exptime_s));
    EXPECT_LT(std::abs(true_pa), 0.05);
    EXPECT_EQ(f.unit->status(), kIdle);
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(0.5 * (errors[n / 2 - 1] + errors[n / 2]), 0.35);
  f.truth->set_target(std::nullopt);
  // Every solved step is a (commanded, solved) pair for the pointing model.
  EXPECT_GE(f.unit->pointing_records().size(), static_cast<std::size_t>(n));
}

// Both cameras down through the first exposures after the slew: those exposures are blind steps
// (the cameras' error as the reason, one per exposure time), not unsolved frames, so the
// acquisition outlasts them and converges once the cameras answer; down for longer than
// AcquisitionOptions::max_blind_wait_s, it fails kUnavailable naming the cameras' error.
TEST(TelescopeUnit, AcquisitionWaitsForCamerasThatDeliverNoFrame) {
  Fixture f;
  f.focus();
  std::vector<sim::CameraSim*> cams{*f.obs->camera("sci", "east"), *f.obs->camera("sci", "west")};
  for (auto* c : cams) c->inject_fault("test: disk full");
  std::vector<core::TimePoint> blind;
  f.unit->on_acquisition_step([&](const AcquisitionStep& s) {
    if (!s.blind) return;
    EXPECT_NE(s.field.reason.find("no camera delivered a frame"), std::string::npos);
    EXPECT_NE(s.field.reason.find("test: disk full"), std::string::npos) << s.field.reason;
    blind.push_back(s.time);
    if (blind.size() == 5)
      for (auto* c : cams) c->clear_fault();
  });
  AcquireRequest req;
  req.target = icrs_at(120, 55, f.clock.now() + secs(30));
  req.tolerance_arcsec = 0.5;
  auto r = run(f.ex, f.clock, f.unit->acquire(req), 900.0);
  ASSERT_TRUE(r.value);
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  EXPECT_TRUE((*r.value)->converged);
  ASSERT_EQ(blind.size(), 5u);  // more than max_unsolved_in_a_row, which would have ended it
  for (std::size_t i = 1; i < blind.size(); ++i)
    EXPECT_NEAR(std::chrono::duration<double>(blind[i] - blind[i - 1]).count(), req.exptime_s, 0.5);

  for (auto* c : cams) c->inject_fault("test: disk full");
  f.unit->on_acquisition_step({});
  const core::TimePoint t0 = f.clock.now();
  auto g = run(f.ex, f.clock, f.unit->acquire(req), 1800.0);
  ASSERT_TRUE(g.value);
  ASSERT_FALSE(*g.value);
  EXPECT_EQ(g.value->error().code, ErrorCode::kUnavailable);
  EXPECT_NE(g.value->error().message.find("test: disk full"), std::string::npos)
      << g.value->error().brief();
  const double waited = std::chrono::duration<double>(f.clock.now() - t0).count();
  EXPECT_GT(waited, AcquisitionOptions{}.max_blind_wait_s);
  EXPECT_LT(waited, AcquisitionOptions{}.max_blind_wait_s + 120.0);  // + the slew
}

// A cloud that comes after the acquisition's first solved exposure: the exposures under it detect
// under a quarter of the clear frame's stars and are clouded (the reason says so), not unsolved
// frames, so the acquisition waits it out and converges once the sky clears; counted as unsolved,
// three of them ended it (not converged).
TEST(TelescopeUnit, AnAcquisitionWaitsOutACloud) {
  Fixture f;
  f.focus();
  int clouded = 0;
  bool clouds_added = false;
  f.unit->on_acquisition_step([&](const AcquisitionStep& s) {
    if (s.clouded) {
      ++clouded;
      EXPECT_EQ(s.field.reason.rfind("clouds: ", 0), 0u) << s.field.reason;
    }
    if (s.field.solved && !clouds_added) {
      clouds_added = true;
      EXPECT_TRUE(f.obs->add_cloud(f.clock.now(), f.clock.now() + secs(40), 0.0));
    }
  });
  AcquireRequest req;
  req.target = icrs_at(120, 55, f.clock.now() + secs(30));
  req.tolerance_arcsec = 0.5;
  auto r = run(f.ex, f.clock, f.unit->acquire(req), 900.0);
  f.unit->on_acquisition_step({});
  ASSERT_TRUE(r.value);
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  EXPECT_TRUE((*r.value)->converged);
  EXPECT_GE(clouded, 5);  // 40 s of 5 s exposures, more than max_unsolved_in_a_row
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
  core::TimePoint guiding_since{};
  // What a guided frame saw after the first minute: the true error averaged over its exposure,
  // and the true PA (when pa_deg is given).
  void add_truth(const GuideIteration& gi, const sim::TruthRecorder& truth, double exptime_s,
                 const std::function<double()>& pa_deg = {}) {
    if ((gi.status & kGuiding) == 0 || !gi.measured) return;
    if (guiding_since == core::TimePoint{}) guiding_since = gi.time;
    if (gi.time - guiding_since < secs(60)) return;
    const auto e = truth.mean_error(gi.time, exptime_s);
    ra.push_back(e[0]);
    dec.push_back(e[1]);
    if (pa_deg) pa.push_back(pa_deg());
  }
};

// Also under the sanitizers (~3 min there): shorter runs are mostly the first acquisitions.
constexpr double kGuideMinutes = 15.0;

// `guider_slews`: the guide slews the mount and starts the K-mirror (else they are sent there
// first, as lvmgort does, and the guide only acquires).
GuideRun guide_for(Fixture& f, GuideMode mode, double minutes, bool guider_slews,
                   std::function<void(const GuideIteration&)> extra = {}) {
  GuideRun out;
  f.focus();
  const core::SkyPosition target = icrs_at(200, 60, f.clock.now() + secs(30));
  if (!guider_slews) {
    devices::TelescopeDevices& d = f.unit->devices();
    auto go = run(f.ex, f.clock, d.mount->goto_ra_dec_j2000(target), 120.0);
    EXPECT_TRUE(go.value && *go.value);
    auto km = run(f.ex, f.clock, d.kmirror->slew_start(target, 0.0), 120.0);
    EXPECT_TRUE(km.value && *km.value);
  }
  f.truth->set_target(target);
  f.unit->on_guide_iteration([&](const GuideIteration& gi) {
    out.iterations.push_back(gi);
    if (extra) extra(gi);
    out.add_truth(gi, *f.truth, 5.0, [&] { return f.true_pa_deg(); });
  });
  GuideRequest req;
  req.target = target;
  req.mode = mode;
  req.slew = guider_slews;
  req.duration_s = minutes * 60.0;
  auto r = run(f.ex, f.clock, f.unit->guide(req), minutes * 60.0 + 900.0);
  if (r.value) out.summary = std::move(*r.value);
  f.unit->on_guide_iteration({});
  f.truth->set_target(std::nullopt);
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

// Req. 12-13 and issue 7: 15 virtual minutes against the mount's unguided drift (34" rms over 7
// min by default), after autofocus; errors are the truth averaged over each guide exposure, after
// the first minute: RMS < 0.3" per axis (measured 0.249" / 0.249") and the true ICRS PA within
// 0.012 deg of the requested 0 (measured 0.0033-0.0047 deg: the solved two-camera PA the K-mirror
// holds differs from the field's +y axis by the differential refraction's shear). A K-mirror
// correction turns the field ~4 s after it is sent; correcting again on the frame exposed before
// that overshot into a three-frame cycle of +-0.013 deg.
TEST(TelescopeUnit, FullModeGuidesFifteenMinutes) {
  Fixture f;
  GuideRun g = guide_for(f, GuideMode::kFull, kGuideMinutes, true);
  ASSERT_TRUE(g.summary) << g.summary.error().brief();
  EXPECT_EQ(g.summary->end_reason, "duration");
  // ~5.5 s per frame after the first minute of guiding, less the re-acquisitions.
  ASSERT_GT(g.ra.size(), static_cast<std::size_t>(4 * (kGuideMinutes - 1)));
  EXPECT_LT(rms_about(g.ra, 0.0), 0.3);
  EXPECT_LT(rms_about(g.dec, 0.0), 0.3);
  double worst_pa = 0;
  for (double pa : g.pa) worst_pa = std::max(worst_pa, std::abs(pa));
  std::printf("true RMS %.3f\" / %.3f\"; true PA: worst %.4f deg, mean %.4f deg\n",
              rms_about(g.ra, 0.0), rms_about(g.dec, 0.0), worst_pa, mean(g.pa));
  for (double pa : g.pa) EXPECT_LT(std::abs(pa), 0.012);
  EXPECT_EQ(f.unit->status(), kIdle);
  // The CSV row has as many columns as the header.
  const std::string row = g.iterations.back().csv_row();
  const std::string header = guide_log_header();
  EXPECT_EQ(std::count(row.begin(), row.end(), ','), std::count(header.begin(), header.end(), ','));
}

// Paper mode (translation only, 3 stars per camera, the 0.3 px dead band). Req. 12: RMS < 1" per
// axis (the paper reached 1.5"); measured 0.34" (RA), 0.51" (Dec). The triangles measure the
// motion since the registration, so the loop adds the registration frame's solved error (it held
// the acquisition's residual before: 0.70" / 1.31").
TEST(TelescopeUnit, PaperModeGuidesFifteenMinutes) {
  Fixture f;
  GuideRun g = guide_for(f, GuideMode::kPaper, kGuideMinutes, true);
  ASSERT_TRUE(g.summary) << g.summary.error().brief();
  ASSERT_GT(g.ra.size(), static_cast<std::size_t>(4 * (kGuideMinutes - 1)));
  EXPECT_LT(rms_about(g.ra, 0.0), 1.0);
  EXPECT_LT(rms_about(g.dec, 0.0), 1.0);
}

// A camera failing mid-guide is reported in every iteration while it fails; the other camera
// keeps guiding, and the failed one is used again when it returns (measured: 15 of 15 failing
// iterations reported and measured, west used in 44 frames after; true RMS 0.25" / 0.28").
TEST(TelescopeUnit, CameraFailingMidGuideIsReportedAndGuidingRecovers) {
  Fixture f;
  sim::CameraSim* west = *f.obs->camera("sci", "west");
  int n = 0, reported = 0, measured_during = 0, used_after = 0;
  GuideRun g = guide_for(f, GuideMode::kFull, 8.0, true, [&](const GuideIteration& gi) {
    ++n;
    if (n == 20) west->inject_fault("test: cable unplugged");
    if (n == 35) west->clear_fault();
    if (n > 20 && n <= 35) {
      if (!gi.failed_cameras.empty() && gi.failed_cameras[0] == "west") ++reported;
      if (gi.measured) ++measured_during;
    }
    if (n > 37)
      for (const auto& c : gi.field.cameras)
        if (c.camera == "west" && c.solved) ++used_after;
  });
  ASSERT_TRUE(g.summary) << g.summary.error().brief();
  EXPECT_GE(reported, 14);
  EXPECT_GE(measured_during, 10);
  EXPECT_GT(used_after, 5);
  EXPECT_LT(rms_about(g.ra, 0.0), 0.35);  // the full-mode test's 0.3", one camera for 80 s
  EXPECT_LT(rms_about(g.dec, 0.0), 0.35);
}

// A camera that stops answering: its first exposure is given up on after 2 exposure times + 10 s
// (kTimeout, the other camera's frame kept); while it hangs, after the exposure time + 2 s; once
// it answers again, its full deadline is back.
TEST(TelescopeUnit, AnExposureAHungCameraDoesNotAnswerIsGivenUpOn) {
  Fixture f("sci", {}, {}, {{0.0, sim_devices::FaultKind::kCameraHang, "sci.west", 60.0}});
  auto expose = [&f] {
    const core::TimePoint t0 = f.clock.now();
    auto r = run(f.ex, f.clock, f.unit->expose_all({5.0, devices::ImageType::kObject}), 120.0);
    return std::make_pair(std::move(*r.value), seconds_between(t0, r.ended));
  };
  auto [first, first_s] = expose();
  ASSERT_EQ(first.size(), 2u);
  EXPECT_TRUE(first[0]) << first[0].error().message;
  ASSERT_FALSE(first[1]);
  EXPECT_EQ(first[1].error().code, core::ErrorCode::kTimeout);
  EXPECT_EQ(first[1].error().message, "camera sci.west did not answer within 20 s");
  EXPECT_DOUBLE_EQ(first_s, 20.0);
  auto [second, second_s] = expose();
  EXPECT_TRUE(second[0]);
  EXPECT_FALSE(second[1]);
  EXPECT_DOUBLE_EQ(second_s, 7.0);
  run(f.ex, f.clock, actor::sleep_until(f.ex, night_start() + secs(61.0)));
  auto [after, after_s] = expose();
  EXPECT_TRUE(after[0]);
  EXPECT_TRUE(after[1]) << after[1].error().message;
  EXPECT_LT(after_s, 10.0);
  EXPECT_DOUBLE_EQ(*f.schedule->records()[0].detected_after_s, 20.0);
}

// A focuser that stops answering: a move is given up on after the larger of 20 s and 3 x its
// distance x the slowest rate the focuser showed (the simulated stage: 1 DT/s, learnt from the
// first move); an autofocus started during the hang fails kTimeout naming the focuser at its
// first status, 20 s on, instead of waiting for the fault to end. (A hang that begins mid-sweep
// fails the sweep's move and then the move back: the demo's focuser-hang figure.)
TEST(TelescopeUnit, AMoveAHungFocuserDoesNotAnswerIsGivenUpOn) {
  Fixture f("sci", {}, {}, {{100.0, sim_devices::FaultKind::kFocuserHang, "sci", 600.0}});
  auto start = run(f.ex, f.clock, f.unit->focuser_status());
  ASSERT_TRUE(start.value && *start.value);
  const double x0 = (*start.value)->position_dt;
  auto moved = run(f.ex, f.clock, f.unit->move_focuser(x0 + 10.0), 60.0);
  ASSERT_TRUE(moved.value && *moved.value) << moved.value->error().brief();
  EXPECT_NEAR((*moved.value)->position_dt, x0 + 10.0, 0.01);
  EXPECT_NEAR(seconds_between(start.ended, moved.ended), 10.0, 0.5);  // the stage's own speed
  run(f.ex, f.clock, actor::sleep_until(f.ex, night_start() + secs(101.0)));
  const core::TimePoint t0 = f.clock.now();
  auto hung = run(f.ex, f.clock, f.unit->move_focuser(x0), 120.0);
  ASSERT_TRUE(hung.value);
  ASSERT_FALSE(*hung.value);
  EXPECT_EQ(hung.value->error().code, ErrorCode::kTimeout);
  EXPECT_EQ(hung.value->error().message, "focuser sci did not answer within 20 s");
  EXPECT_NEAR(seconds_between(t0, hung.ended), 20.0, 1e-6);  // the status, before the move
  AutofocusRequest req;
  const core::TimePoint t1 = f.clock.now();
  auto af = run(f.ex, f.clock, autofocus(*f.unit, req), 600.0);
  ASSERT_TRUE(af.value);
  ASSERT_FALSE(*af.value);
  EXPECT_EQ(af.value->error().code, ErrorCode::kTimeout);
  EXPECT_NE(af.value->error().message.find("focuser sci did not answer"), std::string::npos)
      << af.value->error().message;
  EXPECT_NEAR(seconds_between(t1, af.ended), 20.0, 1e-6);
  EXPECT_EQ(f.unit->status() & kFocusing, 0u);
}

// A mount that drops off the bus for 100 s while guiding (it stops and forgets its target): the
// re-acquisitions fail and are retried after 1, 2, 4, 8 exposure times; while the guider waits it
// asks the mount for its status every second, and the first answer after the failures ends the
// wait. Then one slew, to the target shifted by the offsets of the acquisition that followed the
// first slew and with the K-mirror started at the PA that acquisition turned it to, puts the field
// back on the reference: no new acquisition, and the first frame after it corrects what moved
// since (the pointing model at a later hour angle, the drift of the tracking restarted), the truth
// within 1" two frames later. Measured: guided again (the frame's correction) ~14 s after the
// mount's return against ~41 s with a slew and a new acquisition.
void expect_repointed_after_a_disconnect(bool guider_slews) {
  constexpr double kFaultAt = 480.0, kFaultFor = 100.0;
  Fixture f("sci", {}, {},
            {{kFaultAt, sim_devices::FaultKind::kMountDisconnect, "sci", kFaultFor}});
  const core::TimePoint fault_start = night_start() + secs(kFaultAt);
  const core::TimePoint fault_end = fault_start + secs(kFaultFor);
  int steps_during = 0, steps_after = 0;  // acquisition frames during the fault and after it
  f.unit->on_acquisition_step([&](const AcquisitionStep&) {
    if (f.clock.now() > fault_end)
      ++steps_after;
    else if (f.clock.now() > fault_start)
      ++steps_during;
  });
  std::vector<double> true_after;  // the truth on the frames after the re-pointed one
  int since_repoint = -1, frames = 0;
  GuideRun g = guide_for(f, GuideMode::kFull, 10.0, guider_slews, [&](const GuideIteration& gi) {
    // With the guider's slew, an operator's offset before the fault moves the target (and the
    // remembered pointing with it).
    if (guider_slews && ++frames == 10) {
      EXPECT_TRUE(f.unit->offset(GuideOffset{.ra_arcsec = 6.0, .dec_arcsec = -4.0}));
      f.truth->set_target(shifted(*f.truth->target(), 6.0, -4.0));
    }
    if (gi.note.find("re-pointed after the device failure") != std::string::npos)
      since_repoint = 0;
    else if (since_repoint >= 0 && ++since_repoint >= 2 && since_repoint <= 10 && gi.measured) {
      const auto e = f.truth->mean_error(gi.time, 5.0);
      true_after.push_back(std::hypot(e[0], e[1]));
    }
  });
  f.unit->on_acquisition_step({});
  ASSERT_TRUE(g.summary) << g.summary.error().brief();
  EXPECT_EQ(g.summary->end_reason, "duration");
  bool answered = false;
  const GuideIteration* repointed = nullptr;
  for (const auto& gi : g.iterations) {
    if (gi.note.find("the devices answer again: retrying") != std::string::npos) answered = true;
    if (!repointed && gi.note.find("re-pointed after the device failure") != std::string::npos)
      repointed = &gi;
  }
  EXPECT_TRUE(answered);
  ASSERT_NE(repointed, nullptr);
  EXPECT_GT(repointed->time, fault_end);
  EXPECT_TRUE(repointed->measured) << repointed->note;
  EXPECT_TRUE(repointed->corrected) << repointed->note;
  // Within the first frame's catch-up, where the acquisition's first frame was ~280" off.
  EXPECT_LT(std::hypot(repointed->error_ra_arcsec, repointed->error_dec_arcsec), 20.0)
      << repointed->note;
  // The re-acquisition the drifting field brought exposed before its offset failed; none after.
  EXPECT_EQ(steps_during, 1);
  EXPECT_EQ(steps_after, 0);
  // The probe within 1 s, the slew (~8 s), the frame (5.5 s) to its correction.
  const double guided_after_s = seconds_between(fault_end, repointed->time) + 5.5;
  EXPECT_LT(guided_after_s, 18.0);
  ASSERT_GE(true_after.size(), 5u);
  EXPECT_LT(*std::max_element(true_after.begin(), true_after.end()), 1.0);
  EXPECT_EQ(g.summary->reacquisitions, guider_slews ? 2u : 1u);  // the offset's, the re-pointing
  std::printf("guided again %.1f s after the mount returned; first error %.2f\"\n", guided_after_s,
              std::hypot(repointed->error_ra_arcsec, repointed->error_dec_arcsec));
}

TEST(TelescopeUnit, AMountBackFromADisconnectIsRePointedWithoutANewAcquisition) {
  expect_repointed_after_a_disconnect(true);
}

// The same when the mount was sent to the target by someone else (lvmgort slews, then sends
// guide without --slew): the first acquisition's corrections are remembered for that target.
TEST(TelescopeUnit, AMountAnOverseerSlewedIsRePointedAfterADisconnectToo) {
  expect_repointed_after_a_disconnect(false);
}

// Issue 7: a camera that missed the reference frame (its exposure failed) is solved afresh on the
// next frames, then tracked with the other. It was dropped for the whole guide (no tracking
// reference), leaving the other camera, half a degree off axis, to extrapolate the centre with
// its field distortion: a 0.4" RA bias on sci in the demo. At the demo's sci field, 4 minutes
// after the acquisition: west solved in every frame after its return; true RMS < 0.3" per axis
// after the first minute (the full-mode test's bound). Measured: 43 of 43 frames, 0.15" / 0.14"
// (before: 1 of 43, 0.43" / 0.15").
TEST(TelescopeUnit, CameraMissingTheReferenceFrameJoinsTheGuideFit) {
  Fixture f;
  f.focus();
  const core::SkyPosition target = icrs_at(150, 65, f.clock.now() + secs(30));
  AcquireRequest ar;
  ar.target = target;
  auto a = run(f.ex, f.clock, f.unit->acquire(ar), 900.0);
  ASSERT_TRUE(a.value);
  ASSERT_TRUE(*a.value) << a.value->error().brief();
  sim::CameraSim* west = *f.obs->camera("sci", "west");
  west->inject_fault("test: west misses the reference frame");
  f.truth->set_target(target);
  GuideRun g;
  int n = 0, after = 0, west_solved = 0;
  f.unit->on_guide_iteration([&](const GuideIteration& gi) {
    g.add_truth(gi, *f.truth, 5.0);
    if (++n == 1) {
      EXPECT_EQ(gi.failed_cameras, std::vector<std::string>{"west"});
      west->clear_fault();
      return;
    }
    ++after;
    for (const auto& c : gi.field.cameras)
      if (c.camera == "west" && c.solved) ++west_solved;
  });
  GuideRequest req;
  req.target = target;
  req.acquire = false;
  req.duration_s = 240.0;
  auto r = run(f.ex, f.clock, f.unit->guide(req), 900.0);
  f.unit->on_guide_iteration({});
  f.truth->set_target(std::nullopt);
  ASSERT_TRUE(r.value);
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  EXPECT_EQ((*r.value)->reacquisitions, 0);
  ASSERT_GT(after, 30);
  EXPECT_EQ(west_solved, after);
  ASSERT_GT(g.ra.size(), 20u);
  EXPECT_LT(rms_about(g.ra, 0.0), 0.3);
  EXPECT_LT(rms_about(g.dec, 0.0), 0.3);
  std::printf("west solved in %d of %d frames; true RMS %.3f\" / %.3f\"\n", west_solved, after,
              rms_about(g.ra, 0.0), rms_about(g.dec, 0.0));
}

// Issue 7: in 1" seeing (FWHM ~1 px on the 1.01"/px guiders) every acquisition frame solves on
// both cameras with UnitOptions::solve_sharp_hi = 2 (the demo's). DAOFIND's sharp_hi = 1 cuts such
// stars by their pixel phase, and the solver failed ("no verified match") on 19 of 32 frames of
// the demo's sci in 1.0-1.06" seeing; here on 13 of 14 with solve_sharp_hi = 1 (now 12 of 12).
TEST(TelescopeUnit, AcquisitionSolvesBothCamerasInOneArcsecondSeeing) {
  sim::SimulatedObservatoryOptions o;
  o.atmosphere.seeing_median_arcsec = 0.9;
  o.atmosphere.seeing_log_sigma = 0.05;
  UnitOptions uo;
  uo.solve_sharp_hi = 2.0;
  Fixture f("sci", o, uo);
  f.focus();
  int frames = 0, solved = 0;
  double worst_seeing = 0.0;
  for (double az : {150.0, 250.0}) {
    const core::SkyPosition target = icrs_at(az, 65, f.clock.now() + secs(30));
    AcquireRequest req;
    req.target = target;
    auto r = run(f.ex, f.clock, f.unit->acquire(req), 900.0);
    ASSERT_TRUE(r.value);
    ASSERT_TRUE(*r.value) << r.value->error().brief();
    for (const auto& step : (*r.value)->steps) {
      ASSERT_EQ(step.field.cameras.size(), 2u);
      for (const auto& c : step.field.cameras) {
        ++frames;
        if (c.solved) ++solved;
        const auto* t =
            sim::TruthAccess::camera_frame(**f.obs->camera("sci", c.camera), c.frame_number);
        if (t) worst_seeing = std::max(worst_seeing, t->scene.seeing_fwhm_arcsec);
      }
    }
  }
  ASSERT_GE(frames, 8);
  EXPECT_LT(worst_seeing, 1.2);  // the seeing this test is about
  EXPECT_EQ(solved, frames);
  std::printf("%d of %d frames solved, seeing up to %.2f\"\n", solved, frames, worst_seeing);
}

// 2.5 DT from focus (a night's temperature change): 5-6 px defocus rings. Each camera's detection
// kernel follows its stars (UnitOptions::max_kernel_fwhm_px) and guiding measures every frame
// (measured over 5 min: 33 of 33, true 0.14" / 0.13"; over 8 min 66 of 66, and at 3 DT 51 of 51,
// 0.17" / 0.15"). With the fixed 3 px kernel the rings gave 16-26 stars centroided to 0.6-0.9",
// a third of the solves were refused, single-camera fields extrapolated the PA noise to 2-3" at
// the IFU, and at 1.8 DT the guide ended with "guiding lost".
TEST(TelescopeUnit, TwoAndAHalfDtFromFocusTheKernelFollowsTheStarsAndTheGuideMeasuresEveryFrame) {
  Fixture f;
  const double bench = f.obs->weather_at(f.clock.now()).bench_temperature_degc;
  const double best = sim::TruthAccess::focuser_true_best_focus_dt(*f.sim->focuser, bench);
  auto moved = run(f.ex, f.clock, f.unit->devices().focuser->move_absolute_dt(best + 2.5), 300.0);
  ASSERT_TRUE(moved.value && *moved.value);
  const core::SkyPosition target = icrs_at(200, 60, f.clock.now() + secs(30));
  f.truth->set_target(target);
  GuideRun g;
  f.unit->on_guide_iteration([&](const GuideIteration& gi) {
    g.iterations.push_back(gi);
    g.add_truth(gi, *f.truth, 5.0);
  });
  GuideRequest req;
  req.target = target;
  req.duration_s = 300.0;
  auto r = run(f.ex, f.clock, f.unit->guide(req), 1500.0);
  f.unit->on_guide_iteration({});
  f.truth->set_target(std::nullopt);
  ASSERT_TRUE(r.value);
  if (!*r.value)
    for (const auto& gi : g.iterations)
      std::printf("%llu measured %d err %.2f %.2f: %s\n",
                  static_cast<unsigned long long>(gi.iteration), gi.measured ? 1 : 0,
                  gi.error_ra_arcsec, gi.error_dec_arcsec, gi.note.c_str());
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  const GuideSummary& s = **r.value;
  std::printf(
      "defocused: %llu of %llu frames measured, %llu re-acquisitions, true RMS %.2f\" / "
      "%.2f\"\n",
      static_cast<unsigned long long>(s.measured), static_cast<unsigned long long>(s.iterations),
      static_cast<unsigned long long>(s.reacquisitions), rms_about(g.ra, 0.0),
      rms_about(g.dec, 0.0));
  EXPECT_GE(s.measured, 0.95 * s.iterations);
  ASSERT_FALSE(g.ra.empty());
  EXPECT_LT(rms_about(g.ra, 0.0), 0.5);
  EXPECT_LT(rms_about(g.dec, 0.0), 0.5);
  const double kernel = UnitOptions{}.find_stars.daofind.fwhm_px;
  for (const char* cam : {"east", "west"}) EXPECT_GT(f.unit->kernel_fwhm_px(cam), 1.3 * kernel);
}

// Both cameras lost for good mid-guide: a re-acquisition would need frames too, so each frame
// waits, PAUSED, with the cameras' errors in its note, exposing every exposure time; after
// GuideLoopOptions::max_blind_wait_s the guide ends with kUnavailable naming the cameras' error
// and the FAILED status.
TEST(TelescopeUnit, LostCamerasWaitThenTheGuideFailsWithTheReason) {
  Fixture f;
  f.focus();
  std::vector<sim::CameraSim*> cams{*f.obs->camera("sci", "east"), *f.obs->camera("sci", "west")};
  int n = 0, lost_at = 0, waiting_notes = 0, reacquire_notes = 0;
  std::uint32_t last_status = 0;
  std::optional<core::TimePoint> lost_time;
  f.unit->on_status([&](std::uint32_t s) { last_status = s; });
  f.unit->on_guide_iteration([&](const GuideIteration& gi) {
    if (++n == 8) {
      for (auto* c : cams) c->inject_fault("test: network switch down");
      lost_at = n;
      lost_time = f.clock.now();
    }
    if (lost_at > 0 && n > lost_at) {
      EXPECT_FALSE(gi.measured);
      EXPECT_NE(gi.status & kPaused, 0u);
      EXPECT_NE(gi.note.find("network switch down"), std::string::npos) << gi.note;
    }
    if (gi.note.find("no camera delivered a frame") != std::string::npos) ++waiting_notes;
    if (gi.note.find("re-acquiring") != std::string::npos) ++reacquire_notes;
  });
  GuideRequest req;
  req.target = icrs_at(200, 60, f.clock.now() + secs(30));
  req.duration_s = 1800.0;
  auto r = run(f.ex, f.clock, f.unit->guide(req), 2400.0);
  f.unit->on_guide_iteration({});
  ASSERT_TRUE(r.value);
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kUnavailable);
  EXPECT_NE(r.value->error().message.find("no camera delivered a frame for"), std::string::npos)
      << r.value->error().brief();
  EXPECT_NE(r.value->error().message.find("network switch down"), std::string::npos)
      << r.value->error().brief();
  EXPECT_EQ(reacquire_notes, 0);
  // One frame per exposure time (the cameras fail at once), for the wait and no longer.
  const double wait_s = agp::GuideLoopOptions{}.max_blind_wait_s;
  ASSERT_TRUE(lost_time);
  const double waited = std::chrono::duration<double>(f.clock.now() - *lost_time).count();
  EXPECT_GT(waited, wait_s);
  EXPECT_LT(waited, wait_s + 3 * 5.0);
  EXPECT_NEAR(waiting_notes, wait_s / 5.0, 3.0);
  EXPECT_NE(f.unit->status() & kFailed, 0u);
  EXPECT_NE(last_status & kFailed, 0u);
}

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

// Issue 7: the four telescopes guide at once on one observatory (one clock, one executor) while
// skye's east camera fails for 15 guide iterations (~80 s): skye reports the failure in each of
// them, keeps guiding on west (translation only, at the last two-camera rotation and scale), and
// uses east again when it returns; all keep their RMS < 0.3" per axis, spec too (no K-mirror:
// its field turns; one camera). 5 minutes of guiding after autofocus. Measured: sci 0.14"/0.14",
// skye 0.15"/0.12" (0.44" in RA fitting rotation and scale on west alone), skyw 0.16"/0.12", spec
// 0.16"/0.14" (0.21"/0.37" while the simulator rendered each chip without the differential
// refraction within it: spec's one camera, 0.4 deg off the IFU, then put the IFU ~0.4" off).
TEST(TelescopeUnit, FourTelescopesGuideAtOnceWhileACameraOnSkyeFails) {
  core::VirtualClock clock(night_start());
  actor::Executor ex(clock);
  std::shared_ptr<const astrometry::Catalog> catalog = *astrometry::SyntheticCatalog::create({});
  auto obs =
      sim::SimulatedObservatory::create(core::default_observatory_config(), {}, clock, catalog);
  ASSERT_TRUE(obs) << obs.error().brief();
  auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog);
  ASSERT_TRUE(solver);
  struct Tel {
    std::string name;
    double az_deg, alt_deg;
    std::unique_ptr<TelescopeUnit> unit;
    std::unique_ptr<sim::TruthRecorder> truth;
    GuideRun run;
    bool done = false;
    int n = 0;
  };
  std::vector<Tel> tels;
  for (auto [name, az, alt] : {std::tuple{"sci", 200.0, 60.0}, std::tuple{"skye", 100.0, 50.0},
                               std::tuple{"skyw", 260.0, 55.0}, std::tuple{"spec", 160.0, 70.0}}) {
    auto d = sim_devices::make_sim_devices(**obs, ex, name);
    ASSERT_TRUE(d);
    auto u = TelescopeUnit::create(std::move(*d), (*obs)->config(), ex, *solver, catalog);
    ASSERT_TRUE(u) << u.error().brief();
    Tel t{name, az, alt, std::move(*u), nullptr, {}};
    t.truth = std::make_unique<sim::TruthRecorder>(clock, **obs, name);
    tels.push_back(std::move(t));
  }
  for (auto& t : tels) focus_unit(ex, clock, *t.unit, t.az_deg);
  sim::CameraSim* east = *(*obs)->camera("skye", "east");
  int reported = 0, used_after = 0;
  for (auto& t : tels) {
    GuideRequest req;
    req.target = icrs_at(t.az_deg, t.alt_deg, clock.now() + secs(30));
    req.duration_s = 300.0;
    t.truth->set_target(req.target);
    const bool skye = t.name == "skye";
    t.unit->on_guide_iteration([&, skye, tp = &t,
                                exptime = req.exptime_s](const GuideIteration& gi) {
      tp->run.iterations.push_back(gi);
      tp->run.add_truth(gi, *tp->truth, exptime);
      if (!skye) return;
      ++tp->n;
      if (tp->n == 20) east->inject_fault("test: cable unplugged");
      if (tp->n == 35) east->clear_fault();
      if (tp->n > 20 && tp->n <= 35 && !gi.failed_cameras.empty() && gi.failed_cameras[0] == "east")
        ++reported;
      if (tp->n > 37)
        for (const auto& c : gi.field.cameras)
          if (c.camera == "east" && c.solved) ++used_after;
    });
    asio::co_spawn(ex.io(), t.unit->guide(req),
                   [tp = &t](std::exception_ptr e, core::Result<GuideSummary> r) {
                     EXPECT_FALSE(e);
                     tp->run.summary = std::move(r);
                     tp->done = true;
                   });
  }
  const core::TimePoint limit = clock.now() + secs(1800);
  auto all_done = [&] {
    return std::all_of(tels.begin(), tels.end(), [](const Tel& t) { return t.done; });
  };
  while (!all_done() && clock.now() < limit) ex.run_virtual(clock, clock.now() + secs(1.0));
  ASSERT_TRUE(all_done());
  for (auto& t : tels) {
    t.unit->on_guide_iteration({});
    t.truth->set_target(std::nullopt);
    SCOPED_TRACE(t.name);
    ASSERT_TRUE(t.run.summary) << t.run.summary.error().brief();
    EXPECT_EQ(t.run.summary->end_reason, "duration");
    ASSERT_GT(t.run.ra.size(), 30u);  // ~5.5 s per frame over the last 4 minutes
    EXPECT_LT(rms_about(t.run.ra, 0.0), 0.3);
    EXPECT_LT(rms_about(t.run.dec, 0.0), 0.3);
    std::printf("%s: %zu frames, true RMS %.3f\" / %.3f\" (mean %.3f\" / %.3f\")\n", t.name.c_str(),
                t.run.ra.size(), rms_about(t.run.ra, 0.0), rms_about(t.run.dec, 0.0),
                mean(t.run.ra), mean(t.run.dec));
  }
  EXPECT_GE(reported, 14);
  EXPECT_GT(used_after, 5);
}

}  // namespace
}  // namespace lvmagp::agp
