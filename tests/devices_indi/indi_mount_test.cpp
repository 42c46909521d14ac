// devices_indi::IndiMount against INDI's telescope simulator (indi_simulator_telescope) under a
// real indiserver: a J2000 goto reaches the device as ERFA's JNow and the device's JNow comes back
// as J2000; offsets move the target on the sky; a target below the altitude limit sends nothing;
// tracking, abort and park reach the device (read back with indi_getprop); and lvm.sci.pwi
// (lvmpwi's command set) drives it. The site is KHAO (37 deg N), where the simulator's start at the
// celestial pole is above the horizon, so the slews stay short (the simulator turns 6 deg/s).
// Skipped without indi-bin.
#include "devices_indi/indi_mount.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>

#include "../support/actor_harness.hpp"
#include "core/observed.hpp"
#include "core/time.hpp"
#include "indi_server.hpp"
#include "instruments/pwi_actor.hpp"

namespace lvmagp::devices_indi::testing {
namespace {

using actor::testing::RealTimeWorld;
using core::Angle;
using core::ErrorCode;

constexpr const char* kCoordRa = "Telescope Simulator.EQUATORIAL_EOD_COORD.RA";
constexpr const char* kCoordDec = "Telescope Simulator.EQUATORIAL_EOD_COORD.DEC";
constexpr const char* kTargetRa = "Telescope Simulator.TARGET_EOD_COORD.RA";
constexpr const char* kTargetDec = "Telescope Simulator.TARGET_EOD_COORD.DEC";

double sep_arcsec(const core::SkyPosition& a, const core::SkyPosition& b) {
  return core::separation(a.ra, a.dec, b.ra, b.dec).arcsec();
}

class IndiMountTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!IndiServer::installed()) GTEST_SKIP() << kIndiServer << " is not installed";
    ASSERT_TRUE(server.start({"indi_simulator_telescope"}));
    auto m = IndiMount::create(options(), world.ex);
    ASSERT_TRUE(m) << m.error().message;
    mount = std::move(*m);
  }
  IndiMountOptions options() const {
    IndiMountOptions o;
    o.link = server.link("Telescope Simulator");
    o.site = core::khao();
    o.slew_timeout_s = 120.0;
    return o;
  }
  void TearDown() override {
    harness.reset();
    world.on_executor([this] { mount.reset(); });
  }
  // The ICRS place at Dec 80 on the meridian below the pole now: 27 deg up at KHAO.
  core::SkyPosition near_the_pole() {
    auto t = core::Time::from_time_point(world.clock.now());
    auto lst = core::local_mean_sidereal_time(*t, core::khao());
    return {(*lst + Angle::from_deg(180.0)).wrap_0_360(), Angle::from_deg(80.0)};
  }
  double getprop(const char* what) {
    const std::string v = server.getprop(what);
    return v.empty() ? std::nan("") : std::stod(v);
  }
  // ERFA's geocentric apparent place (JNow) now, as core::icrs_to_observed gives it.
  core::SkyPosition apparent(const core::SkyPosition& p) {
    auto t = core::Time::from_time_point(world.clock.now());
    auto o = core::icrs_to_observed(core::IcrsStar{p.ra, p.dec}, *t, core::khao());
    return {o->ra_app, o->dec_app};
  }

  IndiServer server;
  RealTimeWorld world;
  std::shared_ptr<IndiMount> mount;
  actor::testing::ActorHarness harness;
};

// What the device was sent (TARGET_EOD_COORD) is ERFA's apparent place of the J2000 target at
// the injected clock; what it reports (EQUATORIAL_EOD_COORD: the simulator drifts at the sidereal
// rate) comes back as the J2000 place whose apparent place it is.
TEST_F(IndiMountTest, AJ2000GotoIsSentAsJNowAndReportedBackAsJ2000) {
  const core::SkyPosition target = near_the_pole();
  core::Status s = world.run(mount->goto_ra_dec_j2000(target));
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_NEAR(getprop(kTargetRa), apparent(target).ra.hours(), 2e-6);  // within ~0.1 s of time
  EXPECT_NEAR(getprop(kTargetDec), apparent(target).dec.deg(), 1e-5);
  auto st = world.run(mount->status());
  ASSERT_TRUE(st) << st.error().message;
  const core::SkyPosition reported{Angle::from_hours(getprop(kCoordRa)),
                                   Angle::from_deg(getprop(kCoordDec))};
  EXPECT_LT(sep_arcsec(apparent(st->j2000), reported), 1.0);
  EXPECT_LT(sep_arcsec(st->j2000, target), 60.0);
  EXPECT_TRUE(st->tracking);
  EXPECT_FALSE(st->slewing);
  // At its lower culmination: latitude - (90 - Dec) = 27.2 deg (refraction adds 0.03).
  EXPECT_NEAR(st->altitude.deg(), core::khao().latitude.deg() - 10.0, 0.3);
  // Offsets: 60" east and 30" south on the sky, from where the mount points (which a long slew
  // of the simulator leaves off its target).
  const core::SkyPosition before = st->j2000;
  devices::MountOffset off;
  off.ra_arcsec = 60.0;
  off.dec_arcsec = -30.0;
  ASSERT_TRUE(world.run(mount->offset(off)));
  const core::SkyPosition sent{Angle::from_hours(getprop(kTargetRa)),
                               Angle::from_deg(getprop(kTargetDec))};
  EXPECT_NEAR(sep_arcsec(sent, apparent(before)), std::hypot(60.0, 30.0), 1.0);
  EXPECT_LT(sent.dec.deg(), apparent(before).dec.deg());
  EXPECT_GT(std::fmod(sent.ra.deg() - apparent(before).ra.deg() + 540.0, 360.0) - 180.0, 0.0);
  st = world.run(mount->status());
  ASSERT_TRUE(st);
  EXPECT_DOUBLE_EQ(st->offset_ra_arcsec, 60.0);
  EXPECT_DOUBLE_EQ(st->offset_dec_arcsec, -30.0);
}

// Offsets up to pulse_guide_max_arcsec are timed guide pulses, as PHD2 and Ekos guide: no goto
// is sent (the target stays), and the mount's reported place moves by the offset on the sky.
// Below the pole the simulator's Dec axis runs the other way (a German mount's does): the first
// pulse goes south for north, the reported place shows it and the mount learns the sense.
// A goto the mount cuts short (here another client aborts it 1 s into the simulator's 3 s slew
// from the pole) is reported settled far from its target: the mount sends it again. Without the
// check (a tolerance of 180 deg) the same abort leaves the mount degrees away.
TEST_F(IndiMountTest, AGotoCutShortIsSentAgain) {
  auto cut_short = [this](IndiMount& m, const core::SkyPosition& target) {
    std::thread other_client([this] {
      std::this_thread::sleep_for(std::chrono::milliseconds(1000));
      EXPECT_TRUE(server.setprop("Telescope Simulator.TELESCOPE_ABORT_MOTION.ABORT=On"));
    });
    core::Status s = world.run(m.goto_ra_dec_j2000(target));
    other_client.join();
    EXPECT_TRUE(s) << s.error().message;
    auto st = world.run(m.status());
    EXPECT_TRUE(st) << st.error().message;
    return st ? sep_arcsec(st->j2000, target) : std::nan("");
  };
  IndiMountOptions o = options();
  o.goto_tolerance_deg = 180.0;
  auto unchecked = IndiMount::create(o, world.ex);
  ASSERT_TRUE(unchecked) << unchecked.error().message;
  EXPECT_GT(cut_short(**unchecked, near_the_pole()), 3600.0);
  world.on_executor([&unchecked] { unchecked->reset(); });
  // Back at the pole, then the checked mount.
  core::SkyPosition pole{Angle::from_deg(0.0), Angle::from_deg(89.0)};
  ASSERT_TRUE(world.run(mount->goto_ra_dec_j2000(pole)));
  EXPECT_LT(cut_short(*mount, near_the_pole()), 60.0);
}

TEST_F(IndiMountTest, SmallOffsetsAreGuidePulses) {
  ASSERT_TRUE(world.run(mount->goto_ra_dec_j2000(near_the_pole())));
  const double target_ra = getprop(kTargetRa), target_dec = getprop(kTargetDec);
  const core::SkyPosition before{Angle::from_hours(getprop(kCoordRa)),
                                 Angle::from_deg(getprop(kCoordDec))};
  devices::MountOffset off;
  off.ra_arcsec = 8.0;
  off.dec_arcsec = -6.0;
  ASSERT_TRUE(world.run(mount->offset(off)));
  const core::SkyPosition after{Angle::from_hours(getprop(kCoordRa)),
                                Angle::from_deg(getprop(kCoordDec))};
  EXPECT_DOUBLE_EQ(getprop(kTargetRa), target_ra);
  EXPECT_DOUBLE_EQ(getprop(kTargetDec), target_dec);
  const double east = Angle::from_deg(after.ra.deg() - before.ra.deg()).wrap_pm180().arcsec() *
                      std::cos(before.dec.rad());
  // INDI's telescope publishes RA in steps of 0.1 s of time (0.26" on the sky at Dec 80).
  EXPECT_NEAR(east, 8.0, 0.4);
  EXPECT_NEAR(after.dec.arcsec() - before.dec.arcsec(), -6.0, 0.2);
  auto st = world.run(mount->status());
  ASSERT_TRUE(st);
  EXPECT_DOUBLE_EQ(st->offset_ra_arcsec, 8.0);
  EXPECT_DOUBLE_EQ(st->offset_dec_arcsec, -6.0);
}

TEST_F(IndiMountTest, BelowTheAltitudeLimitNothingIsSent) {
  ASSERT_TRUE(world.run(mount->status()));
  const double dec_before = getprop(kCoordDec);
  core::Status s =
      world.run(mount->goto_ra_dec_j2000({Angle::from_hours(3.0), Angle::from_deg(-70.0)}));
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(s.error().message.find("below the altitude limit"), std::string::npos)
      << s.error().message;
  EXPECT_DOUBLE_EQ(getprop(kCoordDec), dec_before);
  s = world.run(mount->goto_ra_dec_j2000({Angle::from_hours(3.0), Angle::from_deg(95.0)}));
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
}

TEST_F(IndiMountTest, TrackingAbortAndParkReachTheDevice) {
  ASSERT_TRUE(world.run(mount->goto_ra_dec_j2000(near_the_pole())));
  core::Status off = world.run(mount->set_tracking(false));
  ASSERT_TRUE(off) << off.error().message;
  EXPECT_EQ(server.getprop("Telescope Simulator.TELESCOPE_TRACK_STATE.TRACK_OFF"), "On");
  core::Status on = world.run(mount->set_tracking(true));
  ASSERT_TRUE(on) << on.error().message;
  EXPECT_EQ(server.getprop("Telescope Simulator.TELESCOPE_TRACK_STATE.TRACK_ON"), "On");
  ASSERT_TRUE(world.run(mount->stop()));
  core::Status parked = world.run(mount->park());
  ASSERT_TRUE(parked) << parked.error().message;
  EXPECT_EQ(server.getprop("Telescope Simulator.TELESCOPE_PARK.PARK"), "On");
}

TEST_F(IndiMountTest, LvmPwiDrivesIt) {
  ASSERT_TRUE(harness.start(world, "lvm.sci.pwi", [this](actor::Transport& t) {
    instruments::PwiActorOptions o;
    o.name = "lvm.sci.pwi";
    o.site = core::khao();
    return instruments::make_pwi_actor(o, mount, t, world.ex);
  }));
  const core::SkyPosition target = near_the_pole();
  auto r = harness.send(
      fmt::format("gotoRaDecJ2000 {:.8f} {:.8f}", target.ra.hours(), target.dec.deg()));
  ASSERT_TRUE(r.ok()) << r.error_text();
  r = harness.send("status");
  ASSERT_TRUE(r.ok()) << r.error_text();
  const actor::Json* ra = r.keyword("ra_j2000_hours");
  const actor::Json* dec = r.keyword("dec_j2000_degs");
  ASSERT_TRUE(ra && dec);
  const core::SkyPosition sent{Angle::from_hours(getprop(kTargetRa)),
                               Angle::from_deg(getprop(kTargetDec))};
  EXPECT_LT(sep_arcsec(sent, apparent(target)), 1.0)
      << "sent " << sent.ra.hours() << " " << sent.dec.deg() << " target " << target.ra.hours()
      << " " << target.dec.deg() << " replies " << r.replies.size() << " "
      << server.getprop("Telescope Simulator.EQUATORIAL_EOD_COORD.DEC");
  EXPECT_LT(sep_arcsec({Angle::from_hours(ra->get<double>()), Angle::from_deg(dec->get<double>())},
                       target),
            60.0);
  r = harness.send("gotoRaDecJ2000 3 -70");
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error_text().find("altitude"), std::string::npos) << r.error_text();
}

}  // namespace
}  // namespace lvmagp::devices_indi::testing
