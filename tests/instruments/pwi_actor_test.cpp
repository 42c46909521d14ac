// lvm.<tel>.pwi over a fake mount: every command through actor::Client, replies against the
// lvmpwi schema, bad input leaves the mount unchanged.
#include "instruments/pwi_actor.hpp"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include <cmath>
#include <set>

#include "core/time.hpp"
#include "fakes.hpp"
#include "world.hpp"

namespace lvmagp::instruments::testing {
namespace {

class PwiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    mount = std::make_shared<FakeMount>(w.ex);
    transport = w.connect("lvm.sci.pwi");
    PwiActorOptions o;
    o.name = "lvm.sci.pwi";
    auto a = make_pwi_actor(o, mount, *transport, w.ex);
    ASSERT_TRUE(a) << a.error().message;
    pwi = std::move(*a);
    w.start(*pwi);
  }
  actor::CommandResult send(const std::string& c) {
    auto r = w.send("lvm.sci.pwi", c);
    expect_schema_valid(pwi->actor().schema(), r);
    return r;
  }
  World w;
  std::shared_ptr<FakeMount> mount;
  std::unique_ptr<actor::Transport> transport;
  std::unique_ptr<InstrumentActor> pwi;
};

TEST_F(PwiTest, StatusHasEveryLvmpwiKeyword) {
  auto r = send("status");
  ASSERT_EQ(codes(r), ">:");
  const auto& k = last(r);
  // reference/lvm-software.md §4.1, `status` finishes with.
  std::set<std::string> want{"is_tracking",
                             "is_connected",
                             "is_slewing",
                             "is_enabled",
                             "ra_j2000_hours",
                             "dec_j2000_degs",
                             "ra_apparent_hours",
                             "dec_apparent_degs",
                             "altitude_degs",
                             "azimuth_degs",
                             "field_angle_rate_at_target_degs_per_sec",
                             "field_angle_here_degs",
                             "field_angle_at_target_degs",
                             "axis0",
                             "axis1",
                             "model",
                             "geometry"};
  std::set<std::string> got;
  for (auto it = k.begin(); it != k.end(); ++it) got.insert(it.key());
  EXPECT_EQ(got, want);
  for (const char* a : {"axis0", "axis1"}) {
    std::set<std::string> ak;
    for (auto it = k[a].begin(); it != k[a].end(); ++it) ak.insert(it.key());
    EXPECT_EQ(ak, (std::set<std::string>{"dist_to_target_arcsec", "is_enabled", "position_degs",
                                         "rms_error_arcsec", "servo_error_arcsec",
                                         "position_timestamp"}));
  }
  EXPECT_TRUE(k["is_connected"].get<bool>());
  // RA 0 h, Dec -60 from the fake; the apparent place of date differs from J2000 by precession
  // (~26 years * 50"/yr ~ 0.36 deg at most): within 0.5 deg, not equal.
  EXPECT_NEAR(k["dec_j2000_degs"].get<double>(), -60.0, 1e-9);
  EXPECT_NEAR(k["dec_apparent_degs"].get<double>(), -60.0, 0.5);
  EXPECT_NE(k["dec_apparent_degs"].get<double>(), -60.0);
}

TEST_F(PwiTest, SchemaRejectsUnknownKeywords) {
  auto schema = actor::Schema::create(pwi->actor().schema());
  ASSERT_TRUE(schema);
  EXPECT_FALSE(schema->validate(actor::Json{{"not_a_keyword", 1}}));
  EXPECT_FALSE(schema->validate(actor::Json{{"axis0", {{"bogus", 1}}}}));
  EXPECT_TRUE(schema->validate(actor::Json{{"is_slewing", true}}));
}

TEST_F(PwiTest, GotoRaDecStreamsStatusAndLands) {
  // RA of the meridian at kT0 from the site's LMST, Dec -30: high in the sky at LCO.
  auto t = core::Time::from_time_point(kT0);
  auto lmst = core::local_mean_sidereal_time(*t, core::lco());
  const double ra_h = lmst->hours();
  auto r = send("gotoRaDecJ2000 " + std::to_string(ra_h) + " -30");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << actor::dump_json(last(r));
  // Slew 5 s, stream every 0.5 s: several `i` replies, some with is_slewing true.
  int slewing = 0;
  for (const auto& x : r.replies) {
    if (x.code == actor::MessageCode::kInfo && x.keywords.value("is_slewing", false)) ++slewing;
  }
  EXPECT_GE(slewing, 5);
  EXPECT_NEAR(last(r)["ra_j2000_hours"].get<double>(), ra_h, 1e-6);
  EXPECT_NEAR(last(r)["dec_j2000_degs"].get<double>(), -30.0, 1e-9);
  EXPECT_FALSE(last(r)["is_slewing"].get<bool>());
  EXPECT_GT(last(r)["altitude_degs"].get<double>(), 80.0);  // near the zenith (lat -29)
}

TEST_F(PwiTest, BadTargetsFailAndLeaveTheMount) {
  const auto before = mount->state().j2000;
  auto r = send("gotoRaDecJ2000 1.0 95");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("Dec 95"), std::string::npos) << r.error_text();
  r = send("gotoRaDecJ2000 25 -30");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("RA"), std::string::npos);
  // Dec +80 never rises above 30 deg at latitude -29.
  r = send("gotoRaDecJ2000 1.0 80");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
  EXPECT_NE(r.error_text().find("altitude limit"), std::string::npos) << r.error_text();
  r = send("gotoAltAzJ2000 10 180");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
  EXPECT_EQ(mount->gotos, 0);
  EXPECT_EQ(mount->state().j2000.dec.deg(), before.dec.deg());
  EXPECT_EQ(mount->state().j2000.ra.deg(), before.ra.deg());
}

TEST_F(PwiTest, OffsetAddsResetsAndWarnsOnTimeout) {
  auto r = send("offset --axis0_add_arcsec 3.5 --axis1_add_arcsec -2 --axis_error 1.0 --timeout 5");
  ASSERT_EQ(codes(r), ">:") << actor::dump_json(last(r));
  EXPECT_DOUBLE_EQ(mount->last_offset.axis0_arcsec, 3.5);
  EXPECT_DOUBLE_EQ(mount->last_offset.axis1_arcsec, -2.0);
  EXPECT_DOUBLE_EQ(mount->last_offset.axis_error_arcsec, 1.0);
  EXPECT_DOUBLE_EQ(mount->last_offset.timeout_s, 5.0);
  r = send("offset --ra_add_arcsec 10");
  ASSERT_EQ(codes(r), ">:");
  EXPECT_DOUBLE_EQ(mount->state().offset_ra_arcsec, 10.0);
  EXPECT_DOUBLE_EQ(mount->last_offset.axis_error_arcsec, 0.4);  // lvmpwi's default
  r = send("offset --ra_reset 0");
  ASSERT_EQ(codes(r), ">:");
  EXPECT_DOUBLE_EQ(mount->state().offset_ra_arcsec, 0.0);
  // Axes that do not settle below --axis_error: lvmpwi warns and still finishes.
  mount->rms_after_offset_arcsec = 2.0;
  r = send("offset --dec_add_arcsec 1");
  ASSERT_EQ(codes(r), ">w:");
  EXPECT_EQ(r.replies[1].keywords["text"], "Timed out applying offset.");
  r = send("offset --path_add_arcsec 1");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("not supported by this driver"), std::string::npos);
  EXPECT_DOUBLE_EQ(mount->state().offset_dec_arcsec, 1.0);
}

TEST_F(PwiTest, ConnectionAndEnableGateMoves) {
  auto r = send("setConnected 0");
  ASSERT_EQ(codes(r), ">:");
  EXPECT_FALSE(last(r)["is_connected"].get<bool>());
  r = send("gotoAltAzJ2000 60 180");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("PwiActorMountNotConnected"), std::string::npos);
  r = send("setConnected 1");
  ASSERT_EQ(codes(r), ">:");
  r = send("setEnabled 1 --axis1 false");
  ASSERT_EQ(codes(r), ">:");
  EXPECT_FALSE(last(r)["is_enabled"].get<bool>());
  EXPECT_TRUE(last(r)["axis0"]["is_enabled"].get<bool>());
  r = send("gotoAltAzJ2000 60 180");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("PwiActorMountAxisNotEnabled"), std::string::npos);
  r = send("setEnabled true");
  ASSERT_EQ(codes(r), ">:");
  r = send("gotoAltAzJ2000 60 180");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone);
  EXPECT_NEAR(last(r)["altitude_degs"].get<double>(), 60.0, 1e-9);
  EXPECT_FALSE(last(r)["is_tracking"].get<bool>());
  r = send("setTracking 1");
  ASSERT_EQ(codes(r), ">:");
  EXPECT_TRUE(last(r)["is_tracking"].get<bool>());
}

TEST_F(PwiTest, ParkHomeStopSiteAndModel) {
  for (const char* c : {"park", "findHome", "stop", "model"}) {
    auto r = send(c);
    EXPECT_EQ(r.replies.back().code, actor::MessageCode::kDone) << c << " " << r.error_text();
  }
  EXPECT_NEAR(mount->state().altitude.deg(), 30.0, 1e-9);  // the fake's park
  auto r = send("site");
  ASSERT_EQ(codes(r), ">:");
  EXPECT_DOUBLE_EQ(last(r)["latitude_degs"].get<double>(), core::lco().latitude.deg());
  EXPECT_DOUBLE_EQ(last(r)["height_meters"].get<double>(), core::lco().height_m);
  auto t = core::Time::from_time_point(w.clock.now());
  auto lmst = core::local_mean_sidereal_time(*t, core::lco());
  EXPECT_NEAR(last(r)["lmst_hours"].get<double>(), lmst->hours(), 1e-6);
  // This driver keeps no model points: deleting, clearing, saving and loading them fail saying so
  // (delete echoes its points first, as lvmpwi's does).
  for (const auto& [c, want] :
       std::vector<std::pair<std::string, std::string>>{{"modelDeletePoint 1 2", ">if"},
                                                        {"modelClearPoints", ">f"},
                                                        {"modelSave x.dat", ">f"},
                                                        {"modelLoad x.dat", ">f"}}) {
    r = send(c);
    ASSERT_EQ(codes(r), want) << c;
    EXPECT_NE(r.error_text().find("keeps no pointing-model points"), std::string::npos) << c;
  }
  for (const char* c : {"parkHere", "setSlewTimeConstant 2"}) {
    r = send(c);
    ASSERT_EQ(codes(r), ">f") << c;
    EXPECT_NE(r.error_text().find("not supported by this driver"), std::string::npos);
  }
}

TEST_F(PwiTest, BroadcastsStatusEverySecond) {
  std::vector<actor::Reply> seen;
  w.client().set_reply_listener([&](const actor::Reply& r) {
    if (r.sender == "lvm.sci.pwi" && !r.command_id) seen.push_back(r);
  });
  w.advance(3.5);
  ASSERT_EQ(seen.size(), 3u);  // at 1, 2, 3 s
  auto schema = actor::Schema::create(pwi->actor().schema());
  for (const auto& r : seen) {
    EXPECT_EQ(r.code, actor::MessageCode::kInfo);
    EXPECT_TRUE(r.keywords.contains("field_angle_rate_at_target_degs_per_sec"));
    EXPECT_TRUE(r.keywords["axis0"].contains("position_timestamp"));
    EXPECT_FALSE(r.keywords.contains("model"));
    EXPECT_TRUE(schema->validate(r.keywords));
  }
}

TEST_F(PwiTest, CommandModelHasLvmpwiOffsetOptions) {
  auto r = send("get-command-model offset");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone);
  std::set<std::string> opts;
  for (const auto& p : last(r)["command_model"]["params"]) {
    for (const auto& o : p["opts"]) opts.insert(o.get<std::string>());
  }
  for (const char* o : {"--ra_add_arcsec", "--dec_add_arcsec", "--axis0_add_arcsec",
                        "--axis1_add_arcsec", "--axis_error", "--timeout", "--ra_reset"}) {
    EXPECT_TRUE(opts.count(o)) << o;
  }
}

// lvmpwi's click declarations (python/lvmpwi/actor/commands/pointing_model.py:45-46 and :119),
// as click's to_info_dict gives them; compared field by field.
TEST_F(PwiTest, PointingModelCommandModelsAreLvmpwis) {
  const actor::Json want_add = actor::Json::parse(R"([
    {"name": "ra_j2000_hours", "param_type_name": "argument", "opts": ["ra_j2000_hours"],
     "secondary_opts": [], "type": {"param_type": "Float", "name": "float"}, "required": true,
     "nargs": 1, "multiple": false, "default": null, "envvar": null},
    {"name": "dec_j2000_degs", "param_type_name": "argument", "opts": ["dec_j2000_degs"],
     "secondary_opts": [], "type": {"param_type": "Float", "name": "float"}, "required": true,
     "nargs": 1, "multiple": false, "default": null, "envvar": null}])");
  const actor::Json want_points = actor::Json::parse(R"([
    {"name": "points", "param_type_name": "argument", "opts": ["POINTS"], "secondary_opts": [],
     "type": {"param_type": "Int", "name": "integer"}, "required": false, "nargs": -1,
     "multiple": false, "default": null, "envvar": null}])");
  auto params = [&](const std::string& cmd) {
    auto r = send("get-command-model " + cmd);
    EXPECT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
    actor::Json out = actor::Json::array();
    for (const auto& p : last(r)["command_model"]["params"]) {
      if (p["name"] != "help") out.push_back(p);
    }
    return out;
  };
  for (const auto& [cmd, want] :
       std::vector<std::pair<std::string, actor::Json>>{{"modelAddPoint", want_add},
                                                        {"modelDisablePoint", want_points},
                                                        {"modelEnablePoint", want_points}}) {
    const actor::Json got = params(cmd);
    ASSERT_EQ(got.size(), want.size()) << cmd << ": " << actor::dump_json(got);
    for (std::size_t i = 0; i < want.size(); ++i) {
      for (auto it = want[i].begin(); it != want[i].end(); ++it) {
        EXPECT_EQ(got[i][it.key()], it.value()) << cmd << " param " << i << " " << it.key();
      }
    }
  }
}

TEST_F(PwiTest, PointingModelBadInputFailsNamingIt) {
  auto r = send("modelAddPoint 25 -30");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("outside [0, 24) hours"), std::string::npos) << r.error_text();
  r = send("modelAddPoint 10 -95");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("outside [-90, 90]"), std::string::npos) << r.error_text();
  // A driver that keeps no model says so.
  r = send("modelAddPoint 10.1 -30.2");
  ASSERT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("keeps no pointing-model points"), std::string::npos)
      << r.error_text();
  r = send("status");
  EXPECT_EQ(last(r)["model"]["num_points_total"], 0);
}

}  // namespace
}  // namespace lvmagp::instruments::testing
