// devices_indi::IndiRotator against INDI's rotator simulator (indi_simulator_rotator) under a real
// indiserver: moves in degrees read back with indi_getprop, slew_start/slew_adjust as sky angles
// through the zero point and sense, slew_stop and park, bad input with the rotator left alone, a
// device that is not a rotator; and lvm.sci.km (lvmtan's command set) over it on the in-process
// bus. Skipped without indi-bin.
#include "devices_indi/indi_rotator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "../support/actor_harness.hpp"
#include "../support/real_time_world.hpp"
#include "indi_server.hpp"
#include "instruments/tan_actors.hpp"

namespace lvmagp::devices_indi::testing {
namespace {

using actor::testing::RealTimeWorld;
using core::ErrorCode;

constexpr const char* kRotator = "Rotator Simulator";
constexpr const char* kAngle = "Rotator Simulator.ABS_ROTATOR_ANGLE.ANGLE";

double served_angle(const IndiServer& server) {
  const std::string v = server.getprop(kAngle);
  return v.empty() ? std::nan("") : std::stod(v);
}

class IndiRotatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!IndiServer::installed()) GTEST_SKIP() << kIndiServer << " is not installed";
    ASSERT_TRUE(server.start({"indi_simulator_rotator", "indi_simulator_focus"}));
  }
  void TearDown() override {
    world.on_executor([this] { rotator.reset(); });
  }
  std::unique_ptr<IndiRotator> make(const std::string& device, double zero = 0.0, int sense = 1) {
    IndiRotatorOptions o;
    o.link = server.link(device, 5.0);
    o.zero_point_deg = zero;
    o.sense = sense;
    o.park_deg = 10.0;
    o.move_timeout_s = 60.0;
    auto r = IndiRotator::create(o, world.ex);
    EXPECT_TRUE(r) << r.error().message;
    return r ? std::move(*r) : nullptr;
  }

  IndiServer server;
  RealTimeWorld world;
  std::unique_ptr<IndiRotator> rotator;
};

TEST_F(IndiRotatorTest, MovesInDegreesAndTheServerHoldsTheAngle) {
  rotator = make(kRotator);
  ASSERT_TRUE(rotator);
  auto st = world.run(rotator->status());
  ASSERT_TRUE(st) << st.error().message;
  EXPECT_NEAR(st->position_deg, 0.0, 1e-9);
  EXPECT_FALSE(st->slewing);
  auto moved = world.run(rotator->move_absolute_deg(25.5));
  ASSERT_TRUE(moved) << moved.error().message;
  EXPECT_NEAR(moved->position_deg, 25.5, 0.01);
  EXPECT_FALSE(moved->moving);
  EXPECT_NEAR(served_angle(server), 25.5, 0.01);
  // A negative angle is the device's 360 - it, reported back in [-180, 180).
  moved = world.run(rotator->move_absolute_deg(-20.0));
  ASSERT_TRUE(moved) << moved.error().message;
  EXPECT_NEAR(moved->position_deg, -20.0, 0.01);
  EXPECT_NEAR(served_angle(server), 340.0, 0.01);
  auto home = world.run(rotator->move_to_home());
  ASSERT_TRUE(home) << home.error().message;
  EXPECT_NEAR(served_angle(server), 0.0, 0.01);
}

TEST_F(IndiRotatorTest, SlewsAreSkyAnglesThroughTheZeroPointAndSense) {
  // The image's sky PA is 0 at 100 deg and falls as the angle grows.
  rotator = make(kRotator, 100.0, -1);
  ASSERT_TRUE(rotator);
  // As the K-mirror's: nothing to adjust is kUnavailable, not "restart the derotation".
  auto adjust_first = world.run(rotator->slew_adjust(1.0));
  ASSERT_FALSE(adjust_first);
  EXPECT_EQ(adjust_first.error().code, ErrorCode::kUnavailable);
  auto start = world.run(rotator->slew_start(core::SkyPosition{}, 30.0));
  ASSERT_TRUE(start) << start.error().message;
  EXPECT_NEAR(served_angle(server), 70.0, 0.01);
  auto st = world.run(rotator->status());
  ASSERT_TRUE(st) << st.error().message;
  EXPECT_TRUE(st->slewing);
  EXPECT_DOUBLE_EQ(st->sky_pa_deg, 30.0);
  // Adjustments add up, either way.
  ASSERT_TRUE(world.run(rotator->slew_adjust(2.0)));
  ASSERT_TRUE(world.run(rotator->slew_adjust(-0.5)));
  EXPECT_NEAR(served_angle(server), 100.0 - 31.5, 0.01);
  st = world.run(rotator->status());
  ASSERT_TRUE(st) << st.error().message;
  EXPECT_DOUBLE_EQ(st->offset_in_sky_deg, 1.5);
  ASSERT_TRUE(world.run(rotator->slew_stop()));
  st = world.run(rotator->status());
  ASSERT_TRUE(st) << st.error().message;
  EXPECT_FALSE(st->slewing);
  ASSERT_TRUE(world.run(rotator->park()));
  EXPECT_NEAR(served_angle(server), 10.0, 0.01);
}

TEST_F(IndiRotatorTest, BadInputFailsAndTheRotatorStays) {
  rotator = make(kRotator);
  ASSERT_TRUE(rotator);
  ASSERT_TRUE(world.run(rotator->move_absolute_deg(5.0)));
  auto nan = world.run(rotator->move_absolute_deg(std::nan("")));
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, ErrorCode::kInvalidArgument);
  auto inf = world.run(rotator->slew_start(core::SkyPosition{}, INFINITY));
  ASSERT_FALSE(inf);
  EXPECT_EQ(inf.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NEAR(served_angle(server), 5.0, 0.01);
  // A refused adjustment leaves the running slew as it was.
  ASSERT_TRUE(world.run(rotator->slew_start(core::SkyPosition{}, 5.0)));
  auto bad_adjust = world.run(rotator->slew_adjust(std::nan("")));
  ASSERT_FALSE(bad_adjust);
  auto st = world.run(rotator->status());
  ASSERT_TRUE(st) << st.error().message;
  EXPECT_TRUE(st->slewing);
  EXPECT_DOUBLE_EQ(st->offset_in_sky_deg, 0.0);

  IndiRotatorOptions bad;
  bad.link = server.link(kRotator);
  bad.sense = 2;
  auto refused = IndiRotator::create(bad, world.ex);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("sense"), std::string::npos);
}

TEST_F(IndiRotatorTest, AFocuserIsNotARotator) {
  rotator = make("Focuser Simulator");
  ASSERT_TRUE(rotator);
  auto st = world.run(rotator->status());
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kNotFound);
  EXPECT_NE(st.error().message.find("ABS_ROTATOR_ANGLE"), std::string::npos) << st.error().message;
  EXPECT_NE(st.error().message.find("Focuser Simulator"), std::string::npos) << st.error().message;
}

// lvm.sci.km over the rotator: lvmtan's commands reach the device.
class KmIndiTest : public IndiRotatorTest {
 protected:
  void SetUp() override {
    IndiRotatorTest::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    world.on_executor([this] { shared = make(kRotator, 0.0, 1); });
    ASSERT_TRUE(shared);
    ASSERT_TRUE(harness.start(world, "lvm.sci.km", [this](actor::Transport& t) {
      instruments::TanActorOptions ao;
      ao.name = "lvm.sci.km";
      return instruments::make_kmirror_actor(ao, shared, t, world.ex);
    }));
  }
  void TearDown() override {
    harness.reset();
    world.on_executor([this] { shared.reset(); });
  }
  std::shared_ptr<devices::KMirror> shared;
  actor::testing::ActorHarness harness;
};

TEST_F(KmIndiTest, LvmtanCommandsTurnTheRotator) {
  auto r = harness.send("moveAbsolute 40 deg");
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_NEAR(served_angle(server), 40.0, 0.01);
  r = harness.send("getPosition DEG");
  ASSERT_TRUE(r.ok()) << r.error_text();
  const actor::Json* p = r.keyword("Position");
  ASSERT_NE(p, nullptr);
  EXPECT_NEAR(p->get<double>(), 40.0, 0.01);
  r = harness.send("slewStart 5.5 -30 --offset_angle 12");
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_NEAR(served_angle(server), 12.0, 0.01);
  r = harness.send("slewAdjust --offset_angle -2");
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_NEAR(served_angle(server), 10.0, 0.01);
  r = harness.send("slewStop");
  ASSERT_TRUE(r.ok()) << r.error_text();
  r = harness.send("moveAbsolute nine deg");
  EXPECT_FALSE(r.ok());
  EXPECT_NEAR(served_angle(server), 10.0, 0.01);
}

}  // namespace
}  // namespace lvmagp::devices_indi::testing
