// The simulator drivers: device calls on a VirtualClock end when the simulated motion ends (one
// clock timer per wait, no polling), land where the simulator reports, and refuse bad input
// with clear errors and the device unchanged. The truth (sim/truth.hpp) is read by the test
// only, to check that a slew lands within the blind-pointing error but not on the target.
#include "sim_devices/sim_drivers.hpp"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <asio/bind_cancellation_slot.hpp>
#include <asio/cancellation_signal.hpp>
#include <asio/detached.hpp>

#include "sim/kmirror_sim.hpp"
#include "sim/truth.hpp"
#include "sim_devices_test_util.hpp"

namespace lvmagp::sim_devices {
namespace {

using core::ErrorCode;
using devices::Camera;
using devices::FiberSelector;
using devices::FiberSelectorState;
using devices::Focuser;
using devices::FocuserState;
using devices::Frame;
using devices::ImageType;
using devices::KMirror;
using devices::KMirrorState;
using devices::Mount;
using devices::MountOffset;
using devices::MountState;
using devices::TelescopeDevices;
using testutil::icrs_at;
using testutil::night_start;
using testutil::run;
using testutil::seconds_between;
using testutil::secs;
using testutil::sep_arcsec;

struct Fixture {
  explicit Fixture(const sim::SimulatedObservatoryOptions& o = {}, std::string tel = "sci")
      : clock(night_start()), ex(clock), obs(testutil::make_observatory(clock, o)) {
    auto d = make_sim_devices(*obs, ex, tel);
    EXPECT_TRUE(d) << (d ? "" : d.error().brief());
    devices = std::move(*d);
    sim = *obs->telescope(tel);
  }
  core::VirtualClock clock;
  actor::Executor ex;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  TelescopeDevices devices;
  sim::TelescopeSim* sim = nullptr;
};

TEST(SimDevices, BuildsEachTelescopesDevicesInConfigOrder) {
  Fixture f;
  EXPECT_EQ(f.devices.telescope, "sci");
  ASSERT_TRUE(f.devices.mount && f.devices.focuser && f.devices.kmirror);
  EXPECT_EQ(f.devices.fiber_selector, nullptr);
  ASSERT_EQ(f.devices.cameras.size(), 2u);
  EXPECT_EQ(f.devices.cameras[0]->name(), "east");
  EXPECT_EQ(f.devices.cameras[1]->name(), "west");

  auto spec = make_sim_devices(*f.obs, f.ex, "spec");
  ASSERT_TRUE(spec);
  EXPECT_EQ(spec->kmirror, nullptr);
  EXPECT_NE(spec->fiber_selector, nullptr);
  ASSERT_EQ(spec->cameras.size(), 1u);
  EXPECT_EQ(spec->cameras[0]->name(), "east");

  auto none = make_sim_devices(*f.obs, f.ex, "scii");
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
}

// Issue 6: a slew lands within the configured blind-pointing error of the target, not on it.
TEST(SimMount, SlewLandsWithinTheBlindPointingErrorButNotOnTheTarget) {
  sim::SimulatedObservatoryOptions o;
  o.mount.blind_pointing_rms_arcmin = 4.0;
  o.mount.blind_pointing_max_arcmin = 10.0;
  Fixture f(o);
  Mount& mount = *f.devices.mount;
  int landed = 0;
  for (auto [az, alt] : {std::pair{120.0, 60.0}, {250.0, 45.0}, {10.0, 75.0}}) {
    const core::SkyPosition target = icrs_at(az, alt, f.clock.now() + secs(20));
    const core::TimePoint t0 = f.clock.now();
    auto slew = run(f.ex, f.clock, mount.goto_ra_dec_j2000(target));
    ASSERT_TRUE(slew.value && *slew.value) << slew.value->error().brief();
    // The call returned when the simulated slew ended: no longer slewing, and time has passed
    // (a slew of tens of degrees at 5 deg/s, 2 deg/s^2 takes seconds).
    EXPECT_FALSE(f.sim->mount->is_slewing());
    EXPECT_GT(seconds_between(t0, slew.ended), 2.0);
    // One clock timer per known end, not a polling loop: a handful of events, not hundreds.
    EXPECT_LT(slew.events, 20u);

    auto settle = run(f.ex, f.clock, mount.wait_settled(0.4, 60.0));
    ASSERT_TRUE(settle.value && *settle.value) << settle.value->error().brief();
    auto st = run(f.ex, f.clock, mount.status());
    ASSERT_TRUE(st.value && *st.value);
    EXPECT_TRUE((*st.value)->tracking);
    EXPECT_LT((*st.value)->axis0.rms_error_arcsec, 0.4);
    EXPECT_LT((*st.value)->axis1.rms_error_arcsec, 0.4);
    // The mount REPORTS the target (encoders through its model; 1" covers the settled servo
    // error and the refraction round trip).
    EXPECT_LT(sep_arcsec((*st.value)->j2000, target), 1.0);

    auto truth = sim::TruthAccess::mount(*f.sim->mount, f.clock.now());
    ASSERT_TRUE(truth);
    const double err = sep_arcsec(truth->true_j2000, target);
    // Within the configured maximum (10'; + 1' for the unguided drift over the settle time).
    EXPECT_LT(err, 11.0 * 60.0) << az << " " << alt;
    // Not on it: a 4' rms misalignment leaves more than 10" almost everywhere on the sky.
    if (err > 10.0) ++landed;
  }
  EXPECT_EQ(landed, 3);
}

TEST(SimMount, BadTargetsFailClearlyAndLeaveTheMountAsItWas) {
  Fixture f;
  Mount& mount = *f.devices.mount;
  const core::SkyPosition target = icrs_at(200.0, 60.0, f.clock.now() + secs(20));
  ASSERT_TRUE(*run(f.ex, f.clock, mount.goto_ra_dec_j2000(target)).value);
  ASSERT_TRUE(*run(f.ex, f.clock, mount.wait_settled(0.4, 60.0)).value);
  const MountState before = **run(f.ex, f.clock, mount.status()).value;

  auto dec =
      run(f.ex, f.clock,
          mount.goto_ra_dec_j2000({core::Angle::from_hours(3.0), core::Angle::from_deg(95)}));
  ASSERT_TRUE(dec.value);
  ASSERT_FALSE(*dec.value);
  EXPECT_EQ(dec.value->error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(dec.value->error().message.find("95"), std::string::npos) << dec.value->error().message;

  const core::SkyPosition low = icrs_at(90.0, 10.0, f.clock.now());
  auto below = run(f.ex, f.clock, mount.goto_ra_dec_j2000(low));
  ASSERT_FALSE(*below.value);
  EXPECT_EQ(below.value->error().code, ErrorCode::kOutOfRange) << below.value->error().brief();

  // Fixed positions go below the horizon (gort parks at -60) but not below the mount's -65.
  auto alt = run(f.ex, f.clock,
                 mount.goto_alt_az(core::Angle::from_deg(-70.0), core::Angle::from_deg(90.0)));
  ASSERT_FALSE(*alt.value);
  EXPECT_EQ(alt.value->error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(alt.value->error().message.find("-65 deg limit"), std::string::npos)
      << alt.value->error().message;

  const MountState after = **run(f.ex, f.clock, mount.status()).value;
  EXPECT_TRUE(after.tracking);
  EXPECT_FALSE(after.slewing);
  // Still tracking the old target (1": servo error).
  EXPECT_LT(sep_arcsec(after.j2000, before.j2000), 1.0);
  EXPECT_LT(sep_arcsec(after.j2000, target), 1.0);
}

TEST(SimMount, OffsetAccumulatesAndReturnsSettled) {
  Fixture f;
  Mount& mount = *f.devices.mount;
  const core::SkyPosition target = icrs_at(160.0, 55.0, f.clock.now() + secs(20));
  ASSERT_TRUE(*run(f.ex, f.clock, mount.goto_ra_dec_j2000(target)).value);
  MountOffset off;
  off.ra_arcsec = 30.0;
  off.dec_arcsec = -20.0;
  off.axis_error_arcsec = 0.4;
  off.timeout_s = 60.0;
  auto r = run(f.ex, f.clock, mount.offset(off));
  ASSERT_TRUE(*r.value) << r.value->error().brief();
  EXPECT_LT(r.events, 20u);
  auto again = run(f.ex, f.clock, mount.offset(off));
  ASSERT_TRUE(*again.value);
  const MountState st = **run(f.ex, f.clock, mount.status()).value;
  EXPECT_NEAR(st.offset_ra_arcsec, 60.0, 1e-9);
  EXPECT_NEAR(st.offset_dec_arcsec, -40.0, 1e-9);
  EXPECT_LT(st.axis0.rms_error_arcsec, 0.4);
  EXPECT_LT(st.axis1.rms_error_arcsec, 0.4);

  // A threshold below the servo floor never settles: the offset still succeeds (lvmpwi's
  // warning) after the time-out, and wait_settled reports kTimeout.
  MountOffset tight = off;
  tight.axis_error_arcsec = 0.01;
  tight.timeout_s = 5.0;
  const core::TimePoint t0 = f.clock.now();
  auto timed = run(f.ex, f.clock, mount.offset(tight));
  EXPECT_TRUE(*timed.value);
  EXPECT_NEAR(seconds_between(t0, timed.ended), 5.0, 1e-6);
  auto ws = run(f.ex, f.clock, mount.wait_settled(0.01, 2.0));
  ASSERT_FALSE(*ws.value);
  EXPECT_EQ(ws.value->error().code, ErrorCode::kTimeout);

  MountOffset bad = off;
  bad.axis_error_arcsec = -1.0;
  auto b = run(f.ex, f.clock, mount.offset(bad));
  ASSERT_FALSE(*b.value);
  EXPECT_EQ(b.value->error().code, ErrorCode::kInvalidArgument);
  const MountState unchanged = **run(f.ex, f.clock, mount.status()).value;
  EXPECT_NEAR(unchanged.offset_ra_arcsec, st.offset_ra_arcsec + 30.0, 1e-9);  // only `tight`
}

TEST(SimFocuser, MovesTakeTheirTimeAndBadTargetsChangeNothing) {
  Fixture f;
  Focuser& foc = *f.devices.focuser;
  const FocuserState home = **run(f.ex, f.clock, foc.status()).value;
  EXPECT_NEAR(home.position_dt, 40.0, 1e-9);  // homed at 40 DT
  EXPECT_EQ(home.min_dt, -2.0);
  EXPECT_EQ(home.max_dt, 82.0);
  EXPECT_TRUE(std::isfinite(home.bench_temperature_degc));

  const core::TimePoint t0 = f.clock.now();
  auto mv = run(f.ex, f.clock, foc.move_absolute_dt(43.0));
  ASSERT_TRUE(*mv.value) << mv.value->error().brief();
  EXPECT_NEAR((*mv.value)->position_dt, 43.0, 1e-6);
  EXPECT_FALSE((*mv.value)->moving);
  // 3 DT at 1 DT/s plus the 0.2 s controller overhead (FocuserSimOptions defaults).
  EXPECT_NEAR(seconds_between(t0, mv.ended), 3.2, 1e-6);

  auto rel = run(f.ex, f.clock, foc.move_relative_dt(-1.5));
  ASSERT_TRUE(*rel.value);
  EXPECT_NEAR((*rel.value)->position_dt, 41.5, 1e-6);

  for (double bad : {90.0, -5.0}) {
    auto r = run(f.ex, f.clock, foc.move_absolute_dt(bad));
    ASSERT_FALSE(*r.value);
    EXPECT_EQ(r.value->error().code, ErrorCode::kOutOfRange) << r.value->error().brief();
  }
  auto r = run(f.ex, f.clock, foc.move_relative_dt(50.0));
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kOutOfRange);
  const FocuserState after = **run(f.ex, f.clock, foc.status()).value;
  EXPECT_NEAR(after.position_dt, 41.5, 1e-6);
  EXPECT_FALSE(after.moving);

  auto h = run(f.ex, f.clock, foc.move_to_home());
  ASSERT_TRUE(*h.value);
  EXPECT_NEAR((*h.value)->position_dt, 40.0, 1e-6);
  EXPECT_TRUE((*h.value)->at_home);
}

TEST(SimFocuser, MoveWhileMovingIsBusy) {
  Fixture f;
  Focuser& foc = *f.devices.focuser;
  bool first_done = false;
  asio::co_spawn(
      f.ex.io(),
      [&]() -> asio::awaitable<void> {
        auto op = foc.move_absolute_dt(50.0);
        auto r = co_await std::move(op);
        EXPECT_TRUE(r);
        first_done = true;
      },
      asio::detached);
  f.ex.poll();
  auto second = run(f.ex, f.clock, foc.move_absolute_dt(30.0));
  ASSERT_FALSE(*second.value);
  EXPECT_EQ(second.value->error().code, ErrorCode::kBusy);
  f.ex.run_virtual(f.clock);
  EXPECT_TRUE(first_done);
  EXPECT_NEAR((**run(f.ex, f.clock, foc.status()).value).position_dt, 50.0, 1e-6);
}

// devices/async.hpp: a cancelled call ends with kCancelled at once; the motion goes on and
// status() says where the device is.
TEST(SimFocuser, ACancelledMoveEndsAtOnceAndTheStageGoesOn) {
  Fixture f;
  Focuser& foc = *f.devices.focuser;
  asio::cancellation_signal signal;
  std::optional<core::Result<FocuserState>> result;
  asio::co_spawn(
      f.ex.io(),
      [&]() -> asio::awaitable<void> {
        auto op = foc.move_absolute_dt(50.0);  // 10 DT: 10.2 s
        result = co_await std::move(op);
      },
      asio::bind_cancellation_slot(signal.slot(), asio::detached));
  const core::TimePoint t0 = f.clock.now();
  f.ex.run_virtual(f.clock, t0 + secs(3.0));
  ASSERT_FALSE(result);
  signal.emit(asio::cancellation_type::terminal);
  f.ex.poll();
  ASSERT_TRUE(result);
  ASSERT_FALSE(*result);
  EXPECT_EQ(result->error().code, ErrorCode::kCancelled);
  EXPECT_EQ(f.clock.now(), t0 + secs(3.0));  // ended at the cancellation, not at the motion end
  const FocuserState moving = **run(f.ex, f.clock, foc.status()).value;
  EXPECT_TRUE(moving.moving);
  EXPECT_GT(moving.position_dt, 40.0);
  EXPECT_LT(moving.position_dt, 50.0);
  f.clock.advance_to(t0 + secs(20.0));  // no timer is left: the sim moves on its own
  EXPECT_NEAR((**run(f.ex, f.clock, foc.status()).value).position_dt, 50.0, 1e-6);
}

TEST(SimKMirror, MovesAndSlewsAndRefusesBadInput) {
  Fixture f;
  KMirror& km = *f.devices.kmirror;
  const core::TimePoint t0 = f.clock.now();
  auto mv = run(f.ex, f.clock, km.move_absolute_deg(5.0));
  ASSERT_TRUE(*mv.value) << mv.value->error().brief();
  EXPECT_NEAR((*mv.value)->position_deg, 5.0, 1e-4);
  // From home (-135) 140 deg at the speed + 0.2 s overhead (KMirrorSimOptions defaults).
  const sim::KMirrorSimOptions ko;
  EXPECT_NEAR(seconds_between(t0, mv.ended), ko.move_overhead_s + 140.0 / ko.speed_deg_per_s, 1e-6);

  auto beyond = run(f.ex, f.clock, km.move_absolute_deg(200.0));
  ASSERT_FALSE(*beyond.value);
  EXPECT_EQ(beyond.value->error().code, ErrorCode::kOutOfRange);
  auto bad_dec =
      run(f.ex, f.clock, km.slew_start({core::Angle::from_hours(1), core::Angle::from_deg(91)}, 0));
  ASSERT_FALSE(*bad_dec.value);
  EXPECT_EQ(bad_dec.value->error().code, ErrorCode::kInvalidArgument);
  auto adjust = run(f.ex, f.clock, km.slew_adjust(0.1));  // no slew running
  ASSERT_FALSE(*adjust.value);
  EXPECT_EQ(adjust.value->error().code, ErrorCode::kUnavailable);
  const KMirrorState still = **run(f.ex, f.clock, km.status()).value;
  EXPECT_NEAR(still.position_deg, 5.0, 1e-4);
  EXPECT_FALSE(still.slewing);

  const core::SkyPosition target = icrs_at(100.0, 60.0, f.clock.now() + secs(20));
  ASSERT_TRUE(*run(f.ex, f.clock, f.devices.mount->goto_ra_dec_j2000(target)).value);
  auto slew = run(f.ex, f.clock, km.slew_start(target, 30.0));
  ASSERT_TRUE(*slew.value) << slew.value->error().brief();
  f.ex.run_virtual(f.clock, f.clock.now() + secs(60));
  const KMirrorState slewing = **run(f.ex, f.clock, km.status()).value;
  EXPECT_TRUE(slewing.slewing);
  EXPECT_DOUBLE_EQ(slewing.sky_pa_deg, 30.0);
  ASSERT_TRUE(*run(f.ex, f.clock, km.slew_stop()).value);
  EXPECT_FALSE((**run(f.ex, f.clock, km.status()).value).slewing);

  auto park = run(f.ex, f.clock, km.park());
  ASSERT_TRUE(*park.value);
  EXPECT_NEAR((**run(f.ex, f.clock, km.status()).value).position_deg, 90.0, 1e-4);
}

TEST(SimFiberSelector, MovesToNamedPositionsAndRefusesUnknownOnes) {
  Fixture f({}, "spec");
  FiberSelector& fs = *f.devices.fiber_selector;
  auto names = run(f.ex, f.clock, fs.positions());
  ASSERT_TRUE(*names.value);
  EXPECT_EQ((*names.value)->size(), 24u);
  const FiberSelectorState start = **run(f.ex, f.clock, fs.status()).value;
  EXPECT_EQ(start.named_position, "P1-1");

  auto mv = run(f.ex, f.clock, fs.move_to("P2-3"));
  ASSERT_TRUE(*mv.value) << mv.value->error().brief();
  EXPECT_EQ((*mv.value)->named_position, "P2-3");
  EXPECT_EQ((*mv.value)->position_steps, 12885.0);  // lvmtan's table
  EXPECT_FALSE((*mv.value)->moving);

  auto bad = run(f.ex, f.clock, fs.move_to("P3-1"));
  ASSERT_FALSE(*bad.value);
  EXPECT_EQ(bad.value->error().code, ErrorCode::kNotFound);
  EXPECT_NE(bad.value->error().message.find("P1-1"), std::string::npos)
      << bad.value->error().message;
  const FiberSelectorState after = **run(f.ex, f.clock, fs.status()).value;
  EXPECT_EQ(after.named_position, "P2-3");
  EXPECT_EQ(after.position_steps, 12885.0);
}

// lvmgort's telescopes.mask_positions (etc/lvmgort.yml:83-107), copied by hand: gort moves the
// mask with `moveAbsolute STEPS`, so each step count must land on the configured hole of that
// name, and the configured wheel must be exactly this table, in this order.
TEST(SimFiberSelector, LvmgortsMaskPositionsLandOnTheNamedHoles) {
  const std::vector<std::pair<std::string, int>> gort = {
      {"P1-1", 1650},  {"P1-2", 215},   {"P1-3", 16610}, {"P1-4", 15180}, {"P1-5", 13640},
      {"P1-6", 12205}, {"P1-7", 10645}, {"P1-8", 9205},  {"P1-9", 7665},  {"P1-10", 6205},
      {"P1-11", 4645}, {"P1-12", 3210}, {"P2-1", 15885}, {"P2-2", 14335}, {"P2-3", 12885},
      {"P2-4", 11375}, {"P2-5", 9915},  {"P2-6", 8395},  {"P2-7", 6940},  {"P2-8", 5405},
      {"P2-9", 3945},  {"P2-10", 2395}, {"P2-11", 935},  {"P2-12", 17340}};
  const core::FiberSelectorConfig wheel;
  ASSERT_EQ(wheel.positions.size(), gort.size());
  for (std::size_t i = 0; i < gort.size(); ++i) {
    EXPECT_EQ(wheel.positions[i].name, gort[i].first) << i;
    EXPECT_EQ(wheel.positions[i].steps, gort[i].second) << gort[i].first;
  }
  EXPECT_EQ(wheel.full_turn_steps, 17939);  // lvm.spec.fibsel-dev.conf:19

  Fixture f({}, "spec");
  FiberSelector& fs = *f.devices.fiber_selector;
  for (const auto& [name, steps] : gort) {
    auto mv = run(f.ex, f.clock, fs.move_absolute_steps(steps));
    ASSERT_TRUE(*mv.value) << name << ": " << mv.value->error().brief();
    EXPECT_EQ((*mv.value)->position_steps, steps) << name;
    EXPECT_EQ((*mv.value)->named_position, name) << name;
    EXPECT_EQ((*mv.value)->full_turn_steps, 17939);
  }
  // gort's `moveRelative 500` between standards: off any hole, then back.
  auto off = run(f.ex, f.clock, fs.move_relative_steps(500));
  ASSERT_TRUE(*off.value);
  EXPECT_EQ((*off.value)->position_steps, (17340 + 500) % 17939);
  EXPECT_EQ((*off.value)->named_position, "");
  auto back = run(f.ex, f.clock, fs.move_relative_steps(-500));
  EXPECT_EQ((*back.value)->named_position, "P2-12");

  auto nan = run(f.ex, f.clock, fs.move_absolute_steps(std::nan("")));
  ASSERT_FALSE(*nan.value);
  EXPECT_EQ(nan.value->error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ((**run(f.ex, f.clock, fs.status()).value).named_position, "P2-12");
}

// Issue 6: a frame arrives after exptime + readout of virtual time; expose while exposing fails.
TEST(SimCamera, FrameArrivesAfterExposureAndReadoutAndASecondExposeIsBusy) {
  Fixture f;
  Camera& cam = *f.devices.cameras[0];
  const core::TimePoint t0 = f.clock.now();
  std::optional<core::Result<Frame>> first;
  core::TimePoint first_end{};
  asio::co_spawn(
      f.ex.io(),
      [&]() -> asio::awaitable<void> {
        auto op = cam.expose({2.0, ImageType::kObject});
        first = co_await std::move(op);
        first_end = f.clock.now();
      },
      asio::detached);
  f.ex.poll();
  auto busy_state = run(f.ex, f.clock, cam.status());
  EXPECT_TRUE((*busy_state.value)->exposing);
  auto second = run(f.ex, f.clock, cam.expose({1.0, ImageType::kObject}));
  ASSERT_FALSE(*second.value);
  EXPECT_EQ(second.value->error().code, ErrorCode::kBusy);
  f.ex.run_virtual(f.clock);
  ASSERT_TRUE(first && *first) << (first ? first->error().brief() : "no frame");
  // 2 s exposure + 0.5 s read-out (CameraSimOptions default), to the nanosecond.
  EXPECT_NEAR(seconds_between(t0, first_end), 2.5, 1e-9);
  const Frame& frame = **first;
  EXPECT_EQ(frame.camera, "east");
  EXPECT_EQ(frame.frame_number, 1u);  // the refused expose did not take a frame
  EXPECT_EQ(frame.start, t0);
  EXPECT_DOUBLE_EQ(frame.exptime_s, 2.0);
  EXPECT_EQ(frame.image.width(), 1600);
  EXPECT_EQ(frame.image.height(), 1100);
  auto exptime = frame.header.get_double("EXPTIME");
  ASSERT_TRUE(exptime);
  EXPECT_DOUBLE_EQ(*exptime, 2.0);
  EXPECT_FALSE((**run(f.ex, f.clock, cam.status()).value).exposing);

  auto neg = run(f.ex, f.clock, cam.expose({-1.0, ImageType::kObject}));
  ASSERT_FALSE(*neg.value);
  EXPECT_EQ(neg.value->error().code, ErrorCode::kInvalidArgument);

  const core::TimePoint t1 = f.clock.now();
  auto bias = run(f.ex, f.clock, cam.expose({5.0, ImageType::kBias}));
  ASSERT_TRUE(*bias.value);
  EXPECT_NEAR(seconds_between(t1, bias.ended), 0.5, 1e-9);  // a bias forces exptime 0
  EXPECT_EQ((*bias.value)->frame_number, 2u);
}

TEST(SimCamera, AFaultyCameraFailsNamingIt) {
  Fixture f;
  f.sim->cameras.at("west")->inject_fault("link down");
  auto r = run(f.ex, f.clock, f.devices.cameras[1]->expose({1.0, ImageType::kObject}));
  ASSERT_FALSE(*r.value);
  EXPECT_EQ(r.value->error().code, ErrorCode::kUnavailable);
  EXPECT_NE(r.value->error().message.find("west"), std::string::npos) << r.value->error().message;
  EXPECT_EQ((**run(f.ex, f.clock, f.devices.cameras[1]->status()).value).fault, "link down");
}

}  // namespace
}  // namespace lvmagp::sim_devices
