// lvm.<tel>.foc, .km and lvm.spec.fibsel over fake drivers: lvmtan commands, unit conversions
// (hand-derived from lvmtan's CFG.TRANS lines), streaming while moving, bad input.
#include "instruments/tan_actors.hpp"

#include <gtest/gtest.h>

#include <asio/co_spawn.hpp>

#include "fakes.hpp"
#include "world.hpp"

namespace lvmagp::instruments::testing {
namespace {

// The parameters of `command` in `actor`'s get-command-model, without click's implicit --help.
actor::Json model_params(World& w, const std::string& actor, const std::string& command) {
  auto r = w.send(actor, "get-command-model " + command);
  EXPECT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  actor::Json out = actor::Json::array();
  for (const auto& p : r.replies.back().keywords["command_model"]["params"]) {
    if (p["name"] != "help") out.push_back(p);
  }
  return out;
}

// Each parameter compared field by field with the hand-written click to_info_dict of the
// original.
void expect_params(const actor::Json& got, const actor::Json& want, const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what << ": " << actor::dump_json(got);
  for (std::size_t i = 0; i < want.size(); ++i) {
    for (auto it = want[i].begin(); it != want[i].end(); ++it) {
      EXPECT_EQ(got[i][it.key()], it.value()) << what << " param " << i << " field " << it.key();
    }
  }
}

// lvmtan's click declarations (BasdaMoccaCluPythonServiceWorker.py): POSITION
// click.argument(type=float) (:130, :152) and UNIT click.argument(type=str, default="") (:131,
// :153, :174), as click's to_info_dict gives them.
const actor::Json kPositionArg = actor::Json::parse(R"({
  "name": "position", "param_type_name": "argument", "opts": ["POSITION"],
  "secondary_opts": [], "type": {"param_type": "Float", "name": "float"}, "required": true,
  "nargs": 1, "multiple": false, "default": null, "envvar": null})");
const actor::Json kUnitArg = actor::Json::parse(R"({
  "name": "unit", "param_type_name": "argument", "opts": ["UNIT"], "secondary_opts": [],
  "type": {"param_type": "String", "name": "text"}, "required": false, "nargs": 1,
  "multiple": false, "default": "", "envvar": null})");

TEST(TanUnits, MatchLvmtanTransLines) {
  // Focuser: 0 steps = 40 DT (home), 1 DT = 500 steps, -21000 steps = -2 DT = 0 um.
  auto f = focuser_units();
  EXPECT_EQ(f.front().name, "DT");
  EXPECT_DOUBLE_EQ(f[0].to_unit(0.0), 40.0);
  EXPECT_DOUBLE_EQ(f[0].to_steps(41.0), 500.0);
  EXPECT_DOUBLE_EQ(f[0].to_unit(-21000.0), -2.0);
  EXPECT_DOUBLE_EQ(f[1].to_unit(-21000.0), 0.0);
  // K-mirror: 0 steps = -135 deg (home), 18000 steps per degree, the sky turns twice as fast.
  auto k = kmirror_units();
  EXPECT_DOUBLE_EQ(k[0].to_unit(0.0), -135.0);
  EXPECT_DOUBLE_EQ(k[0].to_steps(0.0), 135.0 * 18000.0);
  EXPECT_DOUBLE_EQ(k[1].to_unit(k[0].to_steps(10.0)), 20.0);
  // Wheel: 49.8296 steps per degree, so FULLTURN 17939 steps is 360 deg to 0.01 deg.
  auto wu = fiber_selector_units();
  EXPECT_NEAR(wu[1].to_unit(17939.0), 360.0, 0.01);
}

class FocTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dev = std::make_shared<FakeFocuser>(w.ex);
    transport = w.connect("lvm.sci.foc");
    auto a = make_focuser_actor({.name = "lvm.sci.foc"}, dev, *transport, w.ex);
    ASSERT_TRUE(a) << a.error().message;
    actor = std::move(*a);
    w.start(*actor);
  }
  actor::CommandResult send(const std::string& c) {
    auto r = w.send("lvm.sci.foc", c);
    expect_schema_valid(actor->actor().schema(), r);
    return r;
  }
  World w;
  std::shared_ptr<FakeFocuser> dev;
  std::unique_ptr<actor::Transport> transport;
  std::unique_ptr<InstrumentActor> actor;
};

TEST_F(FocTest, StatusAndPositions) {
  auto r = send("status");
  ASSERT_EQ(codes(r), ">:");
  for (const char* k :
       {"Reachable", "AtHome", "Moving", "AtLimit", "Position", "DeviceEncoder", "Velocity"}) {
    EXPECT_TRUE(last(r).contains(k)) << k;
  }
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 40.0);
  EXPECT_EQ(last(r)["DeviceEncoder"]["Unit"], "STEPS");
  EXPECT_DOUBLE_EQ(last(r)["DeviceEncoder"]["Position"].get<double>(), 0.0);
  r = send("getPosition");
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 40.0);
  r = send("getPosition STEPS");
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 0.0);
  r = send("getPosition um");
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 21.0);
  r = send("isMoving");
  EXPECT_EQ(last(r), (actor::Json{{"Moving", false}}));
  r = send("isAtHome");
  EXPECT_EQ(last(r), (actor::Json{{"AtHome", true}}));
  r = send("getPosition FURLONGS");
  EXPECT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
}

TEST_F(FocTest, MovesStreamAndFinish) {
  auto r = send("moveAbsolute 45 DT");  // 5 DT at 10 DT/s: 0.5 s, streamed every 0.3 s
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  const std::string move_codes = codes(r);  // one string: begin() and end() of the same object
  EXPECT_GE(std::count(move_codes.begin(), move_codes.end(), 'i'), 1);
  EXPECT_TRUE(r.replies[1].keywords["Moving"].get<bool>());
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 45.0);
  EXPECT_DOUBLE_EQ(dev->position(), 45.0);
  r = send("moveRelative -1000 STEPS");  // -2 DT
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 43.0);
  r = send("moveToHome");
  EXPECT_DOUBLE_EQ(dev->position(), 40.0);
}

TEST_F(FocTest, BeyondTravelAndWhileMovingFail) {
  auto r = send("moveAbsolute 100 DT");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("beyond the travel [-2, 82] DT"), std::string::npos)
      << r.error_text();
  EXPECT_DOUBLE_EQ(dev->position(), 40.0);
  r = send("moveRelative 50");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_DOUBLE_EQ(dev->position(), 40.0);
  // Two moves at once: the second is refused, the first lands.
  actor::CommandResult first, second;
  actor::SendOptions o;
  o.time_limit_s = 60;
  asio::co_spawn(w.ex.io(), w.client().send_command("lvm.sci.foc", "moveAbsolute 60", o),
                 [&](std::exception_ptr, actor::CommandResult r) { first = std::move(r); });
  w.advance(0.5);
  second = w.send("lvm.sci.foc", "moveAbsolute 30");
  w.advance(5.0);
  EXPECT_EQ(second.replies.back().code, actor::MessageCode::kFailed);
  EXPECT_NE(second.error_text().find("LvmTanMotorIsStillMoving"), std::string::npos);
  ASSERT_FALSE(first.replies.empty());
  EXPECT_EQ(first.replies.back().code, actor::MessageCode::kDone);
  EXPECT_DOUBLE_EQ(dev->position(), 60.0);
}

TEST_F(FocTest, CommandModelsAreLvmtans) {
  for (const char* cmd : {"moveAbsolute", "moveRelative"}) {
    expect_params(model_params(w, "lvm.sci.foc", cmd), actor::Json::array({kPositionArg, kUnitArg}),
                  cmd);
  }
  expect_params(model_params(w, "lvm.sci.foc", "moveToHome"), actor::Json::array({kUnitArg}),
                "moveToHome");
  expect_params(model_params(w, "lvm.sci.foc", "getDeviceEncoderPosition"),
                actor::Json::array({kUnitArg}), "getDeviceEncoderPosition");
}

// gort writes string arguments JSON-quoted (`moveAbsolute 41.5 "DT"`); lvmtan takes any case.
TEST_F(FocTest, UnitInAnyCaseAndQuoted) {
  auto r = send("moveAbsolute 41.5 \"DT\"");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_DOUBLE_EQ(dev->position(), 41.5);
  r = send("moveAbsolute 42 dt");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_DOUBLE_EQ(dev->position(), 42.0);
  r = send("moveRelative 1000 steps");
  EXPECT_DOUBLE_EQ(dev->position(), 44.0);
  r = send("getDeviceEncoderPosition");  // lvmtan: STEPS unless told otherwise
  EXPECT_EQ(last(r)["DeviceEncoder"]["Unit"], "STEPS");
  EXPECT_DOUBLE_EQ(last(r)["DeviceEncoder"]["Position"].get<double>(), 2000.0);
  r = send("moveAbsolute 40 furlongs");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("Unknown unit 'furlongs' (known: DT, UM, STEPS"), std::string::npos)
      << r.error_text();
  EXPECT_NE(r.error_text().find("did not move"), std::string::npos) << r.error_text();
  r = send("moveToHome parsecs");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("'parsecs'"), std::string::npos) << r.error_text();
  EXPECT_DOUBLE_EQ(dev->position(), 44.0);
}

class KmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dev = std::make_shared<FakeKMirror>(w.ex);
    transport = w.connect("lvm.sci.km");
    auto a = make_kmirror_actor({.name = "lvm.sci.km"}, dev, *transport, w.ex);
    ASSERT_TRUE(a) << a.error().message;
    actor = std::move(*a);
    w.start(*actor);
  }
  actor::CommandResult send(const std::string& c) {
    auto r = w.send("lvm.sci.km", c);
    expect_schema_valid(actor->actor().schema(), r);
    return r;
  }
  World w;
  std::shared_ptr<FakeKMirror> dev;
  std::unique_ptr<actor::Transport> transport;
  std::unique_ptr<InstrumentActor> actor;
};

TEST_F(KmTest, UnitsSlewAndHome) {
  auto r = send("moveAbsolute 10 DEG");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_DOUBLE_EQ(dev->state().position_deg, 10.0);
  r = send("getPosition SKY");
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 20.0);
  r = send("getPosition STEPS");
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 145.0 * 18000.0);
  r = send("moveAbsolute 30 SKY");  // 15 deg mechanical
  EXPECT_DOUBLE_EQ(dev->state().position_deg, 15.0);
  r = send("moveAbsolute 200 DEG");  // beyond 4868000 steps (135.44 deg)
  ASSERT_EQ(codes(r), ">f");
  EXPECT_DOUBLE_EQ(dev->state().position_deg, 15.0);
  r = send("slewStart 10.5 -30 --offset_angle 5 --seg_time 1 --seg_min_num 3");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_TRUE(last(r)["Slewing"].get<bool>());
  EXPECT_DOUBLE_EQ(last(r)["SkyPA"].get<double>(), 5.0);
  r = send("slewAdjust --offset_angle 0.25");
  ASSERT_EQ(codes(r), ">:");
  EXPECT_DOUBLE_EQ(last(r)["OffsetInSkyDeg"].get<double>(), 0.25);
  // Found by `lvmagp fuzz`: an offset beyond a turn was taken; now refused, the offset kept.
  for (const char* bad : {"slewAdjust --offset_angle -1e308", "slewAdjust --offset_angle 361"}) {
    r = send(bad);
    EXPECT_EQ(codes(r), ">f") << bad;
    EXPECT_NE(r.error_text().find("outside [-360, 360]"), std::string::npos) << r.error_text();
  }
  r = send("status");
  EXPECT_DOUBLE_EQ(last(r)["OffsetInSkyDeg"].get<double>(), 0.25);
  r = send("slewStop");
  EXPECT_FALSE(last(r)["Slewing"].get<bool>());
  r = send("slewAdjust --offset_angle 0.25");  // no slew: the driver refuses
  EXPECT_EQ(codes(r), ">f");
  r = send("slewStart 10.5 95");
  EXPECT_EQ(codes(r), ">f");
  r = send("slewStart 10.5 -30 --offset_angle 1e300");
  EXPECT_EQ(codes(r), ">f");
  EXPECT_FALSE(dev->state().slewing);
  r = send("moveToHome");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone);
  EXPECT_TRUE(last(r)["AtHome"].get<bool>());
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), -135.0);
}

TEST_F(KmTest, CommandModelsAreLvmtans) {
  for (const char* cmd : {"moveAbsolute", "moveRelative"}) {
    expect_params(model_params(w, "lvm.sci.km", cmd), actor::Json::array({kPositionArg, kUnitArg}),
                  cmd);
  }
  expect_params(model_params(w, "lvm.sci.km", "moveToHome"), actor::Json::array({kUnitArg}),
                "moveToHome");
}

// gort's K-mirror park (telescope.py:159-186): moveAbsolute(90, "deg"), written by unclick as
// `moveAbsolute 90 "deg"`.
TEST_F(KmTest, GortsParkInLowerCase) {
  auto r = send("moveAbsolute 90 \"deg\"");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_DOUBLE_EQ(dev->state().position_deg, 90.0);
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 90.0);
  r = send("moveAbsolute 40 Sky");  // 20 deg mechanical
  EXPECT_DOUBLE_EQ(dev->state().position_deg, 20.0);
  r = send("moveRelative -10 deg");
  EXPECT_DOUBLE_EQ(dev->state().position_deg, 10.0);
  r = send("moveAbsolute 90 radians");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("Unknown unit 'radians' (known: DEG, SKY, STEPS"),
            std::string::npos)
      << r.error_text();
  EXPECT_DOUBLE_EQ(dev->state().position_deg, 10.0);
}

class FibselTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dev = std::make_shared<FakeFiberSelector>(w.ex);
    transport = w.connect("lvm.spec.fibsel");
    auto a = make_fiber_selector_actor({.name = "lvm.spec.fibsel"}, dev, *transport, w.ex);
    ASSERT_TRUE(a) << a.error().message;
    actor = std::move(*a);
    w.start(*actor);
  }
  actor::CommandResult send(const std::string& c) {
    auto r = w.send("lvm.spec.fibsel", c);
    expect_schema_valid(actor->actor().schema(), r);
    return r;
  }
  World w;
  std::shared_ptr<FakeFiberSelector> dev;
  std::unique_ptr<actor::Transport> transport;
  std::unique_ptr<InstrumentActor> actor;
};

TEST_F(FibselTest, NamedPositions) {
  auto r = send("moveToNamedPosition P2-3");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_EQ(last(r)["NamedPosition"], "P2-3");
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 12885.0);
  r = send("moveToNamedPosition P9-9");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("Unknown named position 'P9-9'"), std::string::npos);
  EXPECT_EQ(dev->state().named_position, "P2-3");
  r = send("listNamedPositions");
  EXPECT_EQ(last(r)["NamedPositions"].size(), 3u);
  r = send("getNamedPosition P2-3");
  EXPECT_TRUE(last(r)["AtNamedPosition"].get<bool>());
  r = send("getPosition DEG");
  EXPECT_NEAR(last(r)["Position"].get<double>(), 12885.0 / 49.8296, 1e-9);
}

TEST_F(FibselTest, CommandModelsAreLvmtans) {
  for (const char* cmd : {"moveAbsolute", "moveRelative"}) {
    expect_params(model_params(w, "lvm.spec.fibsel", cmd),
                  actor::Json::array({kPositionArg, kUnitArg}), cmd);
  }
}

// gort's mask moves (telescope.py:346-388): `moveAbsolute STEPS` from mask_positions with no
// unit (the wheel's unit is STEPS) and `moveRelative 500`; both stream status and finish with it.
TEST_F(FibselTest, MovesBySteps) {
  auto r = send("moveAbsolute 215");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_EQ(last(r)["NamedPosition"], "P1-2");
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 215.0);
  EXPECT_DOUBLE_EQ(last(r)["DeviceEncoder"]["Position"].get<double>(), 215.0);
  const std::string streamed = codes(r);
  EXPECT_GE(std::count(streamed.begin(), streamed.end(), 'i'), 1);  // 1.4 s of motion
  r = send("moveRelative 500");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_DOUBLE_EQ(last(r)["Position"].get<double>(), 715.0);
  EXPECT_EQ(last(r)["NamedPosition"], "");
  r = send("moveRelative -500 \"STEPS\"");
  EXPECT_EQ(last(r)["NamedPosition"], "P1-2");
  r = send("moveAbsolute 90 deg");  // 90 * 49.8296 steps, to the step
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  EXPECT_DOUBLE_EQ(dev->state().position_steps, 4485.0);
  r = send("moveAbsolute 1650 STEPS");
  EXPECT_EQ(dev->state().named_position, "P1-1");
}

TEST_F(FibselTest, BadStepMovesFailAndNothingMoves) {
  auto r = send("moveAbsolute 17939");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("outside the wheel's turn [0, 17939) STEPS"), std::string::npos)
      << r.error_text();
  r = send("moveAbsolute -5");
  ASSERT_EQ(codes(r), ">f");
  r = send("moveRelative 20000");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("full turn (17939 STEPS)"), std::string::npos) << r.error_text();
  r = send("moveAbsolute nan");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("finite"), std::string::npos) << r.error_text();
  r = send("moveAbsolute 100 furlongs");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("Unknown unit 'furlongs' (known: STEPS, DEG"), std::string::npos)
      << r.error_text();
  EXPECT_DOUBLE_EQ(dev->state().position_steps, 1650.0);
  EXPECT_EQ(dev->state().named_position, "P1-1");
}

}  // namespace
}  // namespace lvmagp::instruments::testing
