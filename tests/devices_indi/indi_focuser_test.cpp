// devices_indi::IndiFocuser against INDI's focuser simulator (indi_simulator_focus) under a real
// indiserver (indi_server.hpp): positions in DT over the device's steps, what the server then
// holds read back with indi_getprop, a target beyond the travel, a device that does not exist or
// is not a focuser, and a server that dies and comes back. Skipped without indi-bin.
#include "devices_indi/indi_focuser.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "../support/real_time_world.hpp"
#include "indi_server.hpp"

namespace lvmagp::devices_indi::testing {
namespace {

using actor::testing::RealTimeWorld;
using core::ErrorCode;

constexpr const char* kFocuser = "Focuser Simulator";
constexpr const char* kSteps = "Focuser Simulator.ABS_FOCUS_POSITION.FOCUS_ABSOLUTE_POSITION";

class IndiFocuserTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!IndiServer::installed()) GTEST_SKIP() << kIndiServer << " is not installed";
    ASSERT_TRUE(server.start({"indi_simulator_focus", "indi_simulator_rotator"}));
    focuser = make(kFocuser);
    ASSERT_TRUE(focuser);
  }
  void TearDown() override {
    world.on_executor([this] { focuser.reset(); });
  }
  std::unique_ptr<IndiFocuser> make(const std::string& device, double timeout_s = 10.0) {
    IndiFocuserOptions o;
    o.link = server.link(device, timeout_s);
    o.move_timeout_s = 60.0;
    auto f = IndiFocuser::create(o, world.ex);
    EXPECT_TRUE(f) << f.error().message;
    return f ? std::move(*f) : nullptr;
  }

  IndiServer server;
  RealTimeWorld world;
  std::unique_ptr<IndiFocuser> focuser;
};

TEST_F(IndiFocuserTest, MovesInDtAndTheServerHoldsTheSteps) {
  auto st = world.run(focuser->status());
  ASSERT_TRUE(st) << st.error().message;
  // The simulator starts at 50000 of 0-100000 steps: 100 of 0-200 DT at 500 steps per DT.
  EXPECT_DOUBLE_EQ(st->position_dt, 100.0);
  EXPECT_DOUBLE_EQ(st->min_dt, 0.0);
  EXPECT_DOUBLE_EQ(st->max_dt, 200.0);
  EXPECT_FALSE(st->moving);
  auto moved = world.run(focuser->move_absolute_dt(120.0));
  ASSERT_TRUE(moved) << moved.error().message;
  EXPECT_DOUBLE_EQ(moved->position_dt, 120.0);
  EXPECT_FALSE(moved->moving);
  EXPECT_EQ(server.getprop(kSteps), "60000");
  auto rel = world.run(focuser->move_relative_dt(-5.5));
  ASSERT_TRUE(rel) << rel.error().message;
  EXPECT_DOUBLE_EQ(rel->position_dt, 114.5);
  EXPECT_EQ(server.getprop(kSteps), "57250");
  auto home = world.run(focuser->move_to_home());
  ASSERT_TRUE(home) << home.error().message;
  EXPECT_DOUBLE_EQ(home->position_dt, 0.0);
  EXPECT_TRUE(home->at_home);
}

TEST_F(IndiFocuserTest, BeyondTheTravelFailsAndTheStageStays) {
  auto far = world.run(focuser->move_absolute_dt(250.0));
  ASSERT_FALSE(far);
  EXPECT_EQ(far.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(far.error().message.find("beyond the travel [0, 200] DT"), std::string::npos)
      << far.error().message;
  EXPECT_EQ(server.getprop(kSteps), "50000");
  auto nan = world.run(focuser->move_absolute_dt(std::nan("")));
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, ErrorCode::kInvalidArgument);
}

TEST_F(IndiFocuserTest, AMissingDeviceOrOneThatIsNoFocuserIsNamed) {
  auto none = make("No Such Focuser", 2.0);
  auto st = world.run(none->status());
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kNotFound);
  EXPECT_NE(st.error().message.find("'No Such Focuser'"), std::string::npos) << st.error().message;
  auto rotator = make("Rotator Simulator", 2.0);
  st = world.run(rotator->status());
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kNotFound);
  EXPECT_NE(st.error().message.find("has no ABS_FOCUS_POSITION"), std::string::npos)
      << st.error().message;
  world.on_executor([&] {
    none.reset();
    rotator.reset();
  });
}

TEST_F(IndiFocuserTest, AServerThatDiesIsUnavailableAndTheNextCallReconnects) {
  ASSERT_TRUE(world.run(focuser->move_absolute_dt(80.0)));
  server.kill_hard();
  auto gone = world.run(focuser->status());
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(gone.error().message.find("127.0.0.1:" + std::to_string(server.port())),
            std::string::npos)
      << gone.error().message;
  ASSERT_TRUE(server.start({"indi_simulator_focus"}));
  auto back = world.run(focuser->status());
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_DOUBLE_EQ(back->position_dt, 100.0);  // a fresh simulator
  EXPECT_TRUE(world.run(focuser->move_absolute_dt(90.0)));
  EXPECT_EQ(server.getprop(kSteps), "45000");
}

}  // namespace
}  // namespace lvmagp::devices_indi::testing
