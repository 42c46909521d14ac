// The proxies against tiny stand-in actors that answer with the keywords of
// reference/lvm-software.md §4 (lvmpwi, lvmtan, lvmcam): the command strings the proxies send
// (checked through the parsed parameters the actor receives), the keywords they read, the local
// refusal of bad input (nothing is sent), the mapping of actor failures and time limits to
// error codes, and lvmcam's one-expose-at-a-time batching.
#include "devices/proxy_devices.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "../actor/runtime_fixture.hpp"
#include "image/fits.hpp"

namespace lvmagp::devices {
namespace {

using actor::argument;
using actor::CommandContext;
using actor::CommandDef;
using actor::flag;
using actor::Json;
using actor::make_command;
using actor::option;
using actor::ParamType;
using actor::testing::World;
using core::ErrorCode;
using Awaitable = asio::awaitable<void>;

double since(World& w, core::TimePoint t0) {
  return std::chrono::duration<double>(w.clock.now() - t0).count();
}

actor::ActorOptions named(std::string name) {
  actor::ActorOptions o;
  o.name = std::move(name);
  return o;
}

actor::Param real(std::string decl) {
  return argument(std::move(decl), {.type = ParamType::float_type()});
}
actor::Param real_option(std::string decl, double def = NAN) {
  return option({std::move(decl)}, {.type = ParamType::float_type(), .default_value = def});
}

// --- lvm.sci.pwi stand-in -------------------------------------------------------------------
struct FakePwi {
  explicit FakePwi(World& world) : w(world) {}
  World& w;
  double ra_h = 0.0, dec = -30.0;
  bool tracking = false, slewing = false;
  core::TimePoint settle_start{};
  Json last_params;  // of the last command
  int commands = 0;

  // rms error decays as 5" exp(-t / 2 s) after a slew.
  double rms() const {
    const double t = std::chrono::duration<double>(w.clock.now() - settle_start).count();
    return 5.0 * std::exp(-std::max(0.0, t) / 2.0);
  }
  Json status() const {
    const Json axis{
        {"dist_to_target_arcsec", 0.0}, {"is_enabled", true},
        {"position_degs", 12.5},        {"rms_error_arcsec", rms()},
        {"servo_error_arcsec", rms()},  {"position_timestamp", "2026-01-01 00:00:00.0"}};
    return Json{{"is_tracking", tracking},
                {"is_connected", true},
                {"is_slewing", slewing},
                {"is_enabled", true},
                {"ra_j2000_hours", ra_h},
                {"dec_j2000_degs", dec},
                {"ra_apparent_hours", ra_h},
                {"dec_apparent_degs", dec},
                {"altitude_degs", 55.0},
                {"azimuth_degs", 120.0},
                {"field_angle_rate_at_target_degs_per_sec", 0.004},
                {"field_angle_here_degs", 33.0},
                {"field_angle_at_target_degs", 33.0},
                {"axis0", axis},
                {"axis1", axis}};
  }
  CommandDef cmd(std::string name, std::vector<actor::Param> params,
                 std::function<Awaitable(CommandContext&)> body) {
    return make_command(std::move(name), "", std::move(params),
                        [this, body](CommandContext& c) -> Awaitable {
                          ++commands;
                          last_params = c.params();
                          auto op = body(c);
                          co_await std::move(op);
                        });
  }
  std::vector<CommandDef> commands_() {
    std::vector<CommandDef> v;
    v.push_back(cmd("status", {}, [this](CommandContext& c) -> Awaitable {
      c.finish(status());
      co_return;
    }));
    v.push_back(cmd("gotoRaDecJ2000", {real("RA_H"), real("DEG_D")},
                    [this](CommandContext& c) -> Awaitable {
                      const double d = c.param("deg_d").get<double>();
                      if (d > 80.0) {
                        c.fail("target altitude 5.0 deg is below the altitude limit 20 deg");
                        co_return;
                      }
                      slewing = true;
                      c.info(status());
                      co_await c.sleep_for(actor::seconds(10.0));
                      slewing = false;
                      ra_h = c.param("ra_h").get<double>();
                      dec = d;
                      tracking = true;
                      settle_start = w.clock.now();
                      c.finish(status());
                    }));
    v.push_back(cmd("gotoAltAzJ2000", {real("ALT_D"), real("AZ_D")},
                    [this](CommandContext& c) -> Awaitable {
                      co_await c.sleep_for(actor::seconds(5.0));
                      tracking = false;
                      settle_start = w.clock.now();
                      c.finish(status());
                    }));
    v.push_back(cmd("offset",
                    {real_option("--ra_add_arcsec"), real_option("--dec_add_arcsec"),
                     real_option("--axis0_add_arcsec"), real_option("--axis1_add_arcsec"),
                     real_option("--axis_error", 0.4), real_option("--timeout")},
                    [this](CommandContext& c) -> Awaitable {
                      co_await c.sleep_for(actor::seconds(1.0));
                      c.finish(status());
                    }));
    v.push_back(cmd("setTracking", {argument("ENABLE", {.type = ParamType::bool_type()})},
                    [this](CommandContext& c) -> Awaitable {
                      tracking = c.param("enable").get<bool>();
                      c.finish(status());
                      co_return;
                    }));
    v.push_back(cmd("park", {}, [this](CommandContext& c) -> Awaitable {
      co_await c.sleep_for(actor::seconds(20.0));
      tracking = false;
      settle_start = w.clock.now();
      c.finish(status());
    }));
    v.push_back(cmd("stop", {}, [this](CommandContext& c) -> Awaitable {
      tracking = false;
      c.finish(status());
      co_return;
    }));
    for (const char* name : {"modelSave", "modelLoad"})
      v.push_back(cmd(name, {argument("filename")}, [](CommandContext& c) -> Awaitable {
        c.finish(Json{{"model",
                       {{"filename", c.param("filename")},
                        {"num_points_enabled", 3},
                        {"num_points_total", 4},
                        {"rms_error_arcsec", 2.5}}}});
        co_return;
      }));
    return v;
  }
};

struct PwiWorld : World {
  FakePwi fake{*this};
  std::unique_ptr<actor::Actor> act = actor(named("lvm.sci.pwi"), fake.commands_());
  std::unique_ptr<actor::Client> cl = client("guider");
  std::shared_ptr<Mount> mount = make_proxy_mount(*cl, ex, "lvm.sci.pwi");
};

TEST(ProxyMount, GotoSendsLvmpwiCommandAndReadsTheStatusKeywords) {
  PwiWorld w;
  const core::TimePoint t0 = w.clock.now();
  core::Status s = w.run(
      w.mount->goto_ra_dec_j2000({core::Angle::from_hours(-1.5), core::Angle::from_deg(-45.25)}));
  ASSERT_TRUE(s) << s.error().brief();
  EXPECT_NEAR(since(w, t0), 10.0, 1e-6);  // returns when the actor's slew ended
  EXPECT_NEAR(w.fake.last_params["ra_h"].get<double>(), 22.5, 1e-12);  // RA wrapped to [0, 24)
  EXPECT_DOUBLE_EQ(w.fake.last_params["deg_d"].get<double>(), -45.25);

  auto st = w.run(w.mount->status());
  ASSERT_TRUE(st) << st.error().brief();
  EXPECT_TRUE(st->tracking);
  EXPECT_FALSE(st->slewing);
  EXPECT_TRUE(st->connected);
  EXPECT_NEAR(st->j2000.ra.hours(), 22.5, 1e-12);
  EXPECT_NEAR(st->j2000.dec.deg(), -45.25, 1e-12);
  EXPECT_DOUBLE_EQ(st->altitude.deg(), 55.0);
  EXPECT_DOUBLE_EQ(st->azimuth.deg(), 120.0);
  EXPECT_DOUBLE_EQ(st->field_angle.deg(), 33.0);
  EXPECT_DOUBLE_EQ(st->field_angle_rate_deg_per_s, 0.004);
  EXPECT_DOUBLE_EQ(st->axis0.position_deg, 12.5);
  EXPECT_NEAR(st->axis1.rms_error_arcsec, 5.0, 1e-9);
  EXPECT_TRUE(st->axis1.enabled);
}

// A file name with a space and a quote reaches the actor as one argument (shlex's quoting).
TEST(ProxyMount, ModelSaveAndLoadSendTheFileNameAsOneArgument) {
  PwiWorld w;
  const std::string file = "/data/models/sci it's 2026.model";
  auto saved = w.run(w.mount->model_save(file));
  ASSERT_TRUE(saved) << saved.error().brief();
  EXPECT_EQ(w.fake.last_params["filename"], file);
  EXPECT_EQ(saved->filename, file);
  EXPECT_EQ(saved->num_points_total, 4);
  EXPECT_EQ(saved->num_points_enabled, 3);
  EXPECT_DOUBLE_EQ(saved->rms_error_arcsec, 2.5);
  auto loaded = w.run(w.mount->model_load("plain.model"));
  ASSERT_TRUE(loaded) << loaded.error().brief();
  EXPECT_EQ(w.fake.last_params["filename"], "plain.model");
}

TEST(ProxyMount, OffsetOptionsAndSettleWaitAndBookkeeping) {
  PwiWorld w;
  ASSERT_TRUE(w.run(
      w.mount->goto_ra_dec_j2000({core::Angle::from_hours(3.0), core::Angle::from_deg(-30.0)})));
  // wait_settled polls status every 0.5 s: the rms 5" exp(-t/2) drops below 0.4" at
  // t = 2 ln(12.5) = 5.05 s, so the first poll that sees it is at 5.5 s.
  const core::TimePoint t0 = w.clock.now();
  ASSERT_TRUE(w.run(w.mount->wait_settled(0.4, 30.0)));
  EXPECT_NEAR(since(w, t0), 5.5, 1e-6);

  MountOffset o;
  o.ra_arcsec = -12.5;
  o.axis1_arcsec = 3.0;
  o.axis_error_arcsec = 0.3;
  o.timeout_s = 7.0;
  ASSERT_TRUE(w.run(w.mount->offset(o)));
  const Json& p = w.fake.last_params;
  EXPECT_DOUBLE_EQ(p["ra_add_arcsec"].get<double>(), -12.5);  // a negative value as an option
  EXPECT_DOUBLE_EQ(p["axis1_add_arcsec"].get<double>(), 3.0);
  EXPECT_TRUE(std::isnan(p["dec_add_arcsec"].get<double>()));  // not given: lvmpwi's NaN
  EXPECT_TRUE(std::isnan(p["axis0_add_arcsec"].get<double>()));
  EXPECT_DOUBLE_EQ(p["axis_error"].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(p["timeout"].get<double>(), 7.0);
  ASSERT_TRUE(w.run(w.mount->offset(o)));
  auto st = w.run(w.mount->status());
  ASSERT_TRUE(st);
  EXPECT_DOUBLE_EQ(st->offset_ra_arcsec, -25.0);  // summed by the proxy since the goto
  EXPECT_DOUBLE_EQ(st->offset_axis1_arcsec, 6.0);
  ASSERT_TRUE(w.run(w.mount->park()));
  EXPECT_DOUBLE_EQ(w.run(w.mount->status())->offset_ra_arcsec, 0.0);

  const core::TimePoint t1 = w.clock.now();
  core::Status never = w.run(w.mount->wait_settled(0.01, 3.0));
  ASSERT_FALSE(never);
  EXPECT_EQ(never.error().code, ErrorCode::kTimeout);
  EXPECT_NEAR(since(w, t1), 3.0, 1e-6);

  ASSERT_TRUE(w.run(w.mount->set_tracking(true)));
  EXPECT_TRUE(w.fake.tracking);
  ASSERT_TRUE(w.run(w.mount->stop()));
  EXPECT_FALSE(w.fake.tracking);
}

TEST(ProxyMount, BadInputIsRefusedBeforeSendingAndActorFailuresKeepTheirText) {
  PwiWorld w;
  const int before = w.fake.commands;
  core::Status dec = w.run(
      w.mount->goto_ra_dec_j2000({core::Angle::from_hours(1.0), core::Angle::from_deg(95.0)}));
  ASSERT_FALSE(dec);
  EXPECT_EQ(dec.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(dec.error().message.find("95"), std::string::npos);
  MountOffset bad;
  bad.ra_arcsec = NAN;
  EXPECT_EQ(w.run(w.mount->offset(bad)).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(w.fake.commands, before);  // nothing reached the actor

  core::Status low = w.run(
      w.mount->goto_ra_dec_j2000({core::Angle::from_hours(1.0), core::Angle::from_deg(85.0)}));
  ASSERT_FALSE(low);
  EXPECT_EQ(low.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(low.error().message.find("lvm.sci.pwi gotoRaDecJ2000: target altitude"),
            std::string::npos)
      << low.error().message;
  EXPECT_FALSE(w.fake.slewing);

  // No such actor: CLU's routing failure.
  auto other = make_proxy_mount(*w.cl, w.ex, "lvm.skye.pwi");
  auto none = w.run(other->status());
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kUnavailable);
}

TEST(ProxyMount, ASilentActorTimesOut) {
  World w;
  auto act = w.actor(named("lvm.sci.pwi"),
                     {make_command("status", "", {}, [](CommandContext& c) -> Awaitable {
                       co_await c.sleep_for(actor::seconds(3600.0));
                       c.finish();
                     })});
  auto cl = w.client("guider");
  ProxyOptions o;
  o.command_time_limit_s = 2.0;
  auto mount = make_proxy_mount(*cl, w.ex, "lvm.sci.pwi", o);
  const core::TimePoint t0 = w.clock.now();
  auto st = w.run(mount->status());
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kTimeout);
  EXPECT_NEAR(since(w, t0), 2.0, 1e-6);
}

// --- lvmtan stand-ins (focuser, K-mirror, fiber selector) -------------------------------------
struct FakeTan {
  explicit FakeTan(World& world) : w(world) {}
  World& w;
  double steps = 0.0;                                           // device position
  double steps_per_unit = 500.0, unit_offset_steps = -20000.0;  // DT: steps = 500 DT - 20000
  double speed_steps_per_s = 1000.0;
  bool moving = false;
  Json last_params;
  std::vector<std::string> verbs;
  std::map<std::string, double> named;  // fibsel holes

  Json status() const {
    return Json{{"Reachable", true},
                {"AtHome", false},
                {"Moving", moving},
                {"AtLimit", false},
                {"Position", (steps - unit_offset_steps) / steps_per_unit},
                {"DeviceEncoder", {{"Position", steps}, {"Unit", "STEPS"}}},
                {"Velocity", 0.0}};
  }
  asio::awaitable<void> move_to(CommandContext& c, double target_steps) {
    if (moving) {
      c.fail("LvmTanMotorIsStillMoving");
      co_return;
    }
    moving = true;
    co_await c.sleep_for(actor::seconds(std::abs(target_steps - steps) / speed_steps_per_s));
    steps = target_steps;
    moving = false;
    c.finish(status());
  }
  CommandDef cmd(std::string name, std::vector<actor::Param> params,
                 std::function<Awaitable(CommandContext&)> body) {
    return make_command(name, "", std::move(params),
                        [this, name, body](CommandContext& c) -> Awaitable {
                          verbs.push_back(name);
                          last_params = c.params();
                          auto op = body(c);
                          co_await std::move(op);
                        });
  }
  std::vector<CommandDef> commands_() {
    std::vector<CommandDef> v;
    auto units = [this](CommandContext& c, double pos) {
      (void)c;
      return pos * steps_per_unit + unit_offset_steps;
    };
    v.push_back(cmd("status", {}, [this](CommandContext& c) -> Awaitable {
      c.finish(status());
      co_return;
    }));
    v.push_back(cmd("moveAbsolute", {real("POS"), argument("UNIT", {.default_value = "STEPS"})},
                    [this, units](CommandContext& c) -> Awaitable {
                      auto op = move_to(c, units(c, c.param("pos").get<double>()));
                      co_await std::move(op);
                    }));
    v.push_back(cmd("moveRelative", {real("POS"), argument("UNIT", {.default_value = "STEPS"})},
                    [this](CommandContext& c) -> Awaitable {
                      auto op = move_to(c, steps + c.param("pos").get<double>() * steps_per_unit);
                      co_await std::move(op);
                    }));
    v.push_back(cmd("moveToHome", {}, [this, units](CommandContext& c) -> Awaitable {
      auto op = move_to(c, units(c, 40.0));
      co_await std::move(op);
    }));
    v.push_back(cmd("stop", {}, [this](CommandContext& c) -> Awaitable {
      c.finish(status());
      co_return;
    }));
    v.push_back(cmd("slewStart", {real("RA"), real("DEC"), real_option("--offset_angle", 0.0)},
                    [this](CommandContext& c) -> Awaitable {
                      moving = true;
                      c.finish(status());
                      co_return;
                    }));
    v.push_back(cmd("slewAdjust", {real_option("--offset_angle", 0.0)},
                    [this](CommandContext& c) -> Awaitable {
                      c.finish(status());
                      co_return;
                    }));
    v.push_back(cmd("slewStop", {}, [this](CommandContext& c) -> Awaitable {
      moving = false;
      c.finish(status());
      co_return;
    }));
    v.push_back(
        cmd("moveToNamedPosition", {argument("NAME")}, [this](CommandContext& c) -> Awaitable {
          auto it = named.find(c.param("name").get<std::string>());
          if (it == named.end()) {
            c.fail("unknown named position");
            co_return;
          }
          auto op = move_to(c, it->second);
          co_await std::move(op);
        }));
    return v;
  }
};

TEST(ProxyFocuser, MovesInDtAndReadsTheEncoderSteps) {
  World w;
  FakeTan fake{w};
  fake.steps = 0.0;  // 40 DT
  auto act = w.actor(named("lvm.sci.foc"), fake.commands_());
  auto cl = w.client("guider");
  auto foc = make_proxy_focuser(*cl, w.ex, focuser_actor("sci"));

  auto st = w.run(foc->status());
  ASSERT_TRUE(st) << st.error().brief();
  EXPECT_DOUBLE_EQ(st->position_dt, 40.0);  // 0.002 (0 + 20000)
  EXPECT_EQ(st->min_dt, -2.0);
  EXPECT_EQ(st->max_dt, 82.0);

  const core::TimePoint t0 = w.clock.now();
  auto mv = w.run(foc->move_absolute_dt(43.0));
  ASSERT_TRUE(mv) << mv.error().brief();
  EXPECT_EQ(fake.verbs.back(), "moveAbsolute");
  EXPECT_DOUBLE_EQ(fake.last_params["pos"].get<double>(), 43.0);
  EXPECT_EQ(fake.last_params["unit"].get<std::string>(), "DT");
  EXPECT_DOUBLE_EQ(fake.steps, 1500.0);
  EXPECT_DOUBLE_EQ(mv->position_dt, 43.0);
  EXPECT_NEAR(since(w, t0), 1.5, 1e-6);  // 1500 steps at 1000 steps/s

  auto rel = w.run(foc->move_relative_dt(-0.5));
  ASSERT_TRUE(rel);
  EXPECT_DOUBLE_EQ(rel->position_dt, 42.5);
  EXPECT_DOUBLE_EQ(fake.last_params["pos"].get<double>(), -0.5);  // negative argument

  const std::size_t sent = fake.verbs.size();
  auto beyond = w.run(foc->move_absolute_dt(90.0));
  ASSERT_FALSE(beyond);
  EXPECT_EQ(beyond.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(beyond.error().message.find("[-2, 82]"), std::string::npos) << beyond.error().message;
  EXPECT_EQ(fake.verbs.size(), sent);
  EXPECT_DOUBLE_EQ(fake.steps, 1250.0);

  // lvmtan refuses a move while moving: kBusy with its text.
  fake.moving = true;
  auto busy = w.run(foc->move_absolute_dt(41.0));
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().code, ErrorCode::kBusy);
  EXPECT_NE(busy.error().message.find("LvmTanMotorIsStillMoving"), std::string::npos);
}

TEST(ProxyKMirror, SlewStartAdjustStopAndParkCommands) {
  World w;
  FakeTan fake{w};
  fake.steps_per_unit = 18000.0;  // TRANS.DEG = [1/18000, -135]
  fake.unit_offset_steps = 135.0 * 18000.0;
  fake.steps = 34.0 * 18000.0;       // -101 deg
  fake.speed_steps_per_s = 36000.0;  // 2 deg/s
  auto act = w.actor(named("lvm.sci.km"), fake.commands_());
  auto cl = w.client("guider");
  auto km = make_proxy_kmirror(*cl, w.ex, kmirror_actor("sci"));

  auto mv = w.run(km->move_absolute_deg(-100.0));
  ASSERT_TRUE(mv) << mv.error().brief();
  EXPECT_EQ(fake.last_params["unit"].get<std::string>(), "DEG");
  EXPECT_NEAR(mv->position_deg, -100.0, 1e-9);  // 35 * 18000 steps from DeviceEncoder

  ASSERT_TRUE(
      w.run(km->slew_start({core::Angle::from_deg(150.0), core::Angle::from_deg(-60.5)}, -12.0)));
  EXPECT_DOUBLE_EQ(fake.last_params["ra"].get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(fake.last_params["dec"].get<double>(), -60.5);
  EXPECT_DOUBLE_EQ(fake.last_params["offset_angle"].get<double>(), -12.0);
  ASSERT_TRUE(w.run(km->slew_adjust(0.25)));
  EXPECT_DOUBLE_EQ(fake.last_params["offset_angle"].get<double>(), 0.25);
  auto st = w.run(km->status());
  ASSERT_TRUE(st);
  EXPECT_TRUE(st->slewing);
  EXPECT_DOUBLE_EQ(st->sky_pa_deg, -12.0);
  EXPECT_DOUBLE_EQ(st->offset_in_sky_deg, 0.25);
  ASSERT_TRUE(w.run(km->slew_stop()));
  EXPECT_FALSE(w.run(km->status())->slewing);

  const std::size_t sent = fake.verbs.size();
  core::Status bad =
      w.run(km->slew_start({core::Angle::from_deg(10.0), core::Angle::from_deg(91.0)}, 0.0));
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(fake.verbs.size(), sent);

  ASSERT_TRUE(w.run(km->park()));
  EXPECT_EQ(fake.verbs.back(), "moveAbsolute");
  EXPECT_DOUBLE_EQ(fake.last_params["pos"].get<double>(), 90.0);
}

TEST(ProxyFiberSelector, NamedPositionsFromTheLvmTable) {
  World w;
  FakeTan fake{w};
  fake.steps_per_unit = 1.0;
  fake.unit_offset_steps = 0.0;
  fake.steps = 1650.0;  // P1-1
  fake.named = {{"P1-1", 1650.0}, {"P2-3", 12885.0}};
  auto act = w.actor(named("lvm.spec.fibsel"), fake.commands_());
  auto cl = w.client("guider");
  auto fs = make_proxy_fiber_selector(*cl, w.ex);

  auto st = w.run(fs->status());
  ASSERT_TRUE(st);
  EXPECT_EQ(st->named_position, "P1-1");
  auto mv = w.run(fs->move_to("P2-3"));
  ASSERT_TRUE(mv) << mv.error().brief();
  EXPECT_EQ(fake.last_params["name"].get<std::string>(), "P2-3");
  EXPECT_EQ(mv->named_position, "P2-3");
  EXPECT_DOUBLE_EQ(mv->position_steps, 12885.0);
  EXPECT_EQ(w.run(fs->positions())->size(), 24u);

  const std::size_t sent = fake.verbs.size();
  auto bad = w.run(fs->move_to("P9-9"));
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kNotFound);
  EXPECT_NE(bad.error().message.find("P2-12"), std::string::npos);
  EXPECT_EQ(fake.verbs.size(), sent);
}

TEST(ProxyFiberSelector, NamesComeFromTheConfiguredWheel) {
  World w;
  FakeTan fake{w};
  fake.steps_per_unit = 1.0;
  fake.unit_offset_steps = 0.0;
  fake.steps = 1100.0;  // "sky" one turn on: lvmtan's steps need not be wrapped
  fake.named = {{"sky", 100.0}, {"P1-1", 1650.0}};
  auto act = w.actor(named("lvm.spec.fibsel"), fake.commands_());
  auto cl = w.client("guider");
  core::ObservatoryConfig config = core::default_observatory_config();
  config.telescopes.at("spec").fiber_selector = {1000, {{"dark", 900}, {"sky", 100}}};
  auto devs = make_proxy_devices(*cl, w.ex, config, "spec");
  ASSERT_TRUE(devs) << devs.error().brief();
  FiberSelector& fs = *devs->fiber_selector;

  auto st = w.run(fs.status());
  ASSERT_TRUE(st);
  EXPECT_EQ(st->named_position, "sky");
  EXPECT_EQ(*w.run(fs.positions()), (std::vector<std::string>{"dark", "sky"}));
  const std::size_t sent = fake.verbs.size();
  auto lvm = w.run(fs.move_to("P1-1"));  // an LVM hole, but not on this wheel
  ASSERT_FALSE(lvm);
  EXPECT_EQ(lvm.error().code, ErrorCode::kNotFound);
  EXPECT_NE(lvm.error().message.find("known: dark, sky"), std::string::npos);
  EXPECT_EQ(fake.verbs.size(), sent);

  ProxyOptions bad;
  bad.fiber_selector.positions.clear();
  auto b = make_proxy_devices(*cl, w.ex, config, "spec", bad);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("ProxyOptions.fiber_selector.positions"), std::string::npos);
}

// --- lvm.sci.agcam stand-in -------------------------------------------------------------------
struct FakeAgcam {
  explicit FakeAgcam(World& world) : w(world) {}
  World& w;
  std::filesystem::path dir;
  std::vector<std::string> commands;  // the camera lists of each expose
  std::set<std::string> failing;
  int counter = 0;

  std::vector<CommandDef> commands_() {
    std::vector<CommandDef> v;
    actor::CommandOptions unique;
    unique.unique = true;  // lvmcam's expose is @unique
    v.push_back(make_command(
        "expose", "",
        {argument("CAMERA_NAMES", {.nargs = -1}), real("EXPTIME"), flag({"--object"}),
         flag({"--dark"}), flag({"--bias"}), flag({"--flat"})},
        [this](CommandContext& c) -> Awaitable {
          std::string list;
          for (const auto& cam : c.param("camera_names")) list += cam.get<std::string>() + " ";
          if (c.param("dark").get<bool>()) list += "dark";
          if (c.param("object").get<bool>()) list += "object";
          commands.push_back(list);
          const double t = c.param("exptime").get<double>();
          co_await c.sleep_for(actor::seconds(t + 0.5));
          bool failed = false;
          for (const auto& jc : c.param("camera_names")) {
            const std::string cam = jc.get<std::string>();
            if (failing.count(cam)) {
              c.error(Json{{"error", {{"camera", cam}, {"error", "camera not responding"}}}});
              failed = true;
              continue;
            }
            ++counter;
            const std::string file =
                (dir / fmt::format("lvm.sci.agcam.{}_{:08d}.fits", cam, counter)).string();
            image::ImageU16 img(16, 8);
            for (int y = 0; y < 8; ++y)
              for (int x = 0; x < 16; ++x) img.at(x, y) = static_cast<std::uint16_t>(x + 100 * y);
            image::Header h;
            h.set("EXPTIME", t, "");
            h.set("CAMNAME", cam, "");
            h.set("DATE-OBS", "2026-01-01T00:00:37.000", "");
            h.set("TIMESYS", "TAI", "");
            EXPECT_TRUE(image::write_lvmcam_fits(file, img, h, image::Header{}, true));
            c.info(Json{{"filename", {{"camera", cam}, {"filename", file}}}});
          }
          if (failed)
            c.fail("One or more cameras failed to expose.");
          else
            c.finish();
        },
        unique));
    v.push_back(make_command("status", "", {argument("CAMERAS", {.nargs = -1})},
                             [](CommandContext& c) -> Awaitable {
                               for (const auto& cam : c.param("cameras"))
                                 c.info(Json{{"status",
                                              {{"camera", cam},
                                               {"camera_state", "idle"},
                                               {"temperature", 21.5},
                                               {"cooler", NAN}}}});
                               c.finish();
                               co_return;
                             }));
    return v;
  }
};

struct AgcamWorld : World {
  AgcamWorld() {
    fake.dir = std::filesystem::temp_directory_path() /
               fmt::format("lvmagp_proxy_test_{}", static_cast<long>(::getpid()));
    std::filesystem::create_directories(fake.dir);
  }
  ~AgcamWorld() { std::filesystem::remove_all(fake.dir); }
  FakeAgcam fake{*this};
  std::unique_ptr<actor::Actor> act = actor(named("lvm.sci.agcam"), fake.commands_());
  std::unique_ptr<actor::Client> cl = client("guider");
  std::vector<std::shared_ptr<Camera>> cams =
      make_proxy_cameras(*cl, ex, agcam_actor("sci"), {"east", "west"});
};

TEST(ProxyCamera, ConcurrentExposuresGoOutAsOneLvmcamExposeAndFramesComeFromTheFile) {
  AgcamWorld w;
  std::optional<core::Result<Frame>> east, west, again;
  const core::TimePoint t0 = w.clock.now();
  auto spawn = [&](Camera& cam, std::optional<core::Result<Frame>>& out) {
    asio::co_spawn(
        w.ex.io(),
        [&]() -> Awaitable {
          auto op = cam.expose({2.0, ImageType::kObject});
          out = co_await std::move(op);
        },
        asio::detached);
  };
  spawn(*w.cams[0], east);
  spawn(*w.cams[1], west);
  spawn(*w.cams[0], again);  // the same camera while it exposes
  w.ex.poll();
  ASSERT_TRUE(again);
  ASSERT_FALSE(*again);
  EXPECT_EQ(again->error().code, ErrorCode::kBusy);
  w.settle();
  ASSERT_TRUE(east && *east) << (east ? east->error().brief() : "none");
  ASSERT_TRUE(west && *west) << (west ? west->error().brief() : "none");
  EXPECT_EQ(w.fake.commands, (std::vector<std::string>{"east west object"}));
  const Frame& f = **east;
  EXPECT_EQ(f.camera, "east");
  EXPECT_EQ(f.frame_number, 1u);
  EXPECT_EQ((*west)->frame_number, 2u);
  EXPECT_NE(f.filename.find("lvm.sci.agcam.east_00000001.fits"), std::string::npos);
  ASSERT_EQ(f.image.width(), 16);
  ASSERT_EQ(f.image.height(), 8);
  EXPECT_EQ(f.image.at(3, 5), 503);  // the pixels written, FITS order kept
  EXPECT_EQ(f.image.at(15, 0), 15);
  EXPECT_DOUBLE_EQ(f.exptime_s, 2.0);
  // DATE-OBS 00:00:37 TAI is 00:00:00 UTC on 2026-01-01 (TAI - UTC = 37 s).
  EXPECT_EQ(f.start, actor::testing::kT0);
  EXPECT_EQ(f.header.get_string("CAMNAME").value_or(""), "east");
  (void)t0;

  auto st = w.run(w.cams[1]->status());
  ASSERT_TRUE(st) << st.error().brief();
  EXPECT_EQ(st->camera, "west");
  EXPECT_FALSE(st->exposing);
  EXPECT_DOUBLE_EQ(st->temperature_degc, 21.5);
}

TEST(ProxyCamera, DifferentRequestsWaitTheirTurnAndAFailingCameraIsReported) {
  AgcamWorld w;
  w.fake.failing = {"west"};
  std::optional<core::Result<Frame>> east, west;
  core::TimePoint east_end{}, west_end{};
  const core::TimePoint t0 = w.clock.now();
  asio::co_spawn(
      w.ex.io(),
      [&]() -> Awaitable {
        auto op = w.cams[0]->expose({1.0, ImageType::kObject});
        east = co_await std::move(op);
        east_end = w.clock.now();
      },
      asio::detached);
  asio::co_spawn(
      w.ex.io(),
      [&]() -> Awaitable {
        auto op = w.cams[1]->expose({3.0, ImageType::kDark});
        west = co_await std::move(op);
        west_end = w.clock.now();
      },
      asio::detached);
  w.settle();
  EXPECT_EQ(w.fake.commands, (std::vector<std::string>{"east object", "west dark"}));
  ASSERT_TRUE(east && *east);
  EXPECT_NEAR(std::chrono::duration<double>(east_end - t0).count(), 1.5, 1e-6);
  ASSERT_TRUE(west);
  ASSERT_FALSE(*west);
  EXPECT_EQ(west->error().code, ErrorCode::kUnavailable);
  EXPECT_NE(west->error().message.find("camera not responding"), std::string::npos)
      << west->error().message;
  // Serialised: 1.5 s for east, then 3.5 s for west.
  EXPECT_NEAR(std::chrono::duration<double>(west_end - t0).count(), 5.0, 1e-6);

  auto neg = w.run(w.cams[0]->expose({-1.0, ImageType::kObject}));
  ASSERT_FALSE(neg);
  EXPECT_EQ(neg.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(w.fake.commands.size(), 2u);
}

TEST(ProxyDevices, FactoryFollowsTheConfig) {
  World w;
  auto cl = w.client("guider");
  const core::ObservatoryConfig config = core::default_observatory_config();
  auto sci = make_proxy_devices(*cl, w.ex, config, "sci");
  ASSERT_TRUE(sci) << sci.error().brief();
  EXPECT_NE(sci->kmirror, nullptr);
  EXPECT_EQ(sci->fiber_selector, nullptr);
  ASSERT_EQ(sci->cameras.size(), 2u);
  EXPECT_EQ(sci->cameras[1]->name(), "west");
  auto spec = make_proxy_devices(*cl, w.ex, config, "spec");
  ASSERT_TRUE(spec);
  EXPECT_EQ(spec->kmirror, nullptr);
  EXPECT_NE(spec->fiber_selector, nullptr);
  EXPECT_EQ(spec->cameras.size(), 1u);
  auto none = make_proxy_devices(*cl, w.ex, config, "north");
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
  ProxyOptions bad;
  bad.settle_poll_s = 0.0;
  auto b = make_proxy_devices(*cl, w.ex, config, "sci", bad);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("settle_poll_s"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::devices
