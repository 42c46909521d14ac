// lvm.sci.foc (instruments::make_focuser_actor, lvmtan's command set) over an IndiFocuser on
// INDI's focuser simulator, through the in-process bus in real time: lvmtan's moveAbsolute and
// moveRelative in DT reach the device as steps (read back with indi_getprop), getPosition reads
// them, a target beyond the travel fails with `f` and the device stays, and a server that is down
// is an `f` naming it while the actor keeps serving. Skipped without indi-bin.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "../support/actor_harness.hpp"
#include "devices_indi/indi_focuser.hpp"
#include "indi_server.hpp"
#include "instruments/tan_actors.hpp"

namespace lvmagp::devices_indi::testing {
namespace {

using actor::testing::RealTimeWorld;

constexpr const char* kSteps = "Focuser Simulator.ABS_FOCUS_POSITION.FOCUS_ABSOLUTE_POSITION";

class FocIndiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!IndiServer::installed()) GTEST_SKIP() << kIndiServer << " is not installed";
    ASSERT_TRUE(server.start({"indi_simulator_focus"}));
    IndiFocuserOptions o;
    o.link = server.link("Focuser Simulator", 5.0);
    world.on_executor([&, this] {
      auto f = IndiFocuser::create(o, world.ex);
      ASSERT_TRUE(f) << f.error().message;
      focuser = std::move(*f);
    });
    ASSERT_TRUE(focuser);
    ASSERT_TRUE(harness.start(world, "lvm.sci.foc", [this](actor::Transport& t) {
      instruments::TanActorOptions ao;
      ao.name = "lvm.sci.foc";
      return instruments::make_focuser_actor(ao, focuser, t, world.ex);
    }));
  }
  void TearDown() override {
    harness.reset();
    world.on_executor([this] { focuser.reset(); });
  }
  actor::CommandResult send(const std::string& command) { return harness.send(command); }
  static double position(const actor::CommandResult& r) {
    const actor::Json* p = r.keyword("Position");
    return p != nullptr && p->is_number() ? p->get<double>() : std::nan("");
  }

  IndiServer server;
  RealTimeWorld world;
  std::shared_ptr<devices::Focuser> focuser;
  actor::testing::ActorHarness harness;
};

TEST_F(FocIndiTest, LvmtanMovesInDtReachTheDeviceAsSteps) {
  auto r = send("getPosition DT");
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_DOUBLE_EQ(position(r), 100.0);  // 50000 steps at 500 per DT
  r = send("moveAbsolute 130 DT");
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_EQ(server.getprop(kSteps), "65000");
  r = send("moveRelative -10 DT");
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_EQ(server.getprop(kSteps), "60000");
  r = send("getPosition DT");
  EXPECT_DOUBLE_EQ(position(r), 120.0);
  r = send("moveAbsolute 400 DT");
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error_text().find("beyond the travel"), std::string::npos) << r.error_text();
  EXPECT_EQ(server.getprop(kSteps), "60000");
}

TEST_F(FocIndiTest, AServerThatIsDownIsAFailureNamingItAndTheActorServesOn) {
  server.kill_hard();
  auto r = send("getPosition DT");
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error_text().find("127.0.0.1:" + std::to_string(server.port())), std::string::npos)
      << r.error_text();
  ASSERT_TRUE(server.start({"indi_simulator_focus"}));
  r = send("moveAbsolute 90 DT");
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_EQ(server.getprop(kSteps), "45000");
}

}  // namespace
}  // namespace lvmagp::devices_indi::testing
