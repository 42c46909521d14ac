// The guider actor lvm.sci.guider on the in-process bus, driven by an actor::Client on a virtual
// clock over the simulated observatory: lvmguider's command set and keywords, and bad input that
// fails with `f` and leaves the devices as they were (checked on the devices' reported state).
#include "agp/guider_actor.hpp"

#include <cmath>
#include <optional>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/inprocess_bus.hpp"
#include "sim/truth.hpp"
#include "sim_unit_fixture.hpp"

namespace lvmagp::agp {
namespace {

using actor::CommandResult;
using actor::Json;
using actor::MessageCode;
using sim_devices::testutil::icrs_at;
using sim_devices::testutil::night_start;
using sim_devices::testutil::run;
using sim_devices::testutil::secs;

struct Fixture : testutil::SimUnit {
  explicit Fixture(sim::SimulatedObservatoryOptions o = {}) : SimUnit(o) {
    actor_transport = bus.connect("guider");
    auto g = GuiderActor::create(*unit, *actor_transport);
    EXPECT_TRUE(g) << (g ? "" : g.error().brief());
    guider = std::move(*g);
    auto st = run(ex, clock, guider->start());
    EXPECT_TRUE(st.value && *st.value);
    client_transport = bus.connect("tester");
    actor::ClientOptions co;
    co.name = "tester";
    auto c = actor::Client::create(co, *client_transport, ex);
    EXPECT_TRUE(c);
    client = std::move(*c);
    auto cs = run(ex, clock, client->start());
    EXPECT_TRUE(cs.value && *cs.value);
  }
  CommandResult send(const std::string& cmd, double limit_s = 600.0) {
    auto r = run(ex, clock, client->send_command("lvm.sci.guider", cmd), limit_s);
    EXPECT_TRUE(r.value.has_value()) << cmd;
    return r.value ? *r.value : CommandResult{};
  }
  devices::MountState mount_state() {
    auto r = run(ex, clock, unit->devices().mount->status());
    EXPECT_TRUE(r.value && *r.value);
    return **r.value;
  }
  actor::InProcessBus bus;
  std::unique_ptr<actor::Transport> actor_transport, client_transport;
  std::unique_ptr<GuiderActor> guider;
  std::unique_ptr<actor::Client> client;
};

std::vector<Json> keywords(const CommandResult& r, const std::string& name) {
  std::vector<Json> out;
  for (const auto& rep : r.replies)
    if (rep.keywords.contains(name)) out.push_back(rep.keywords[name]);
  return out;
}

bool same_pointing(const devices::MountState& a, const devices::MountState& b) {
  return a.slewing == b.slewing && std::fabs(a.axis0.position_deg - b.axis0.position_deg) < 1e-3 &&
         std::fabs(a.axis1.position_deg - b.axis1.position_deg) < 1e-3;
}

TEST(GuiderActor, StatusReportsTheBitmaskAsLvmguider) {
  Fixture f;
  CommandResult r = f.send("status");
  ASSERT_TRUE(r.ok()) << r.error_text();
  ASSERT_NE(r.keyword("status"), nullptr);
  EXPECT_EQ(r.keyword("status")->get<std::string>(), "0x1");
  EXPECT_EQ(r.keyword("status_labels")->get<std::string>(), "IDLE");
  // The schema carries lvmguider's keywords.
  const Json schema = guider_schema();
  for (const char* k :
       {"frame", "measured_pointing", "correction_applied", "focus_point", "best_focus", "status"})
    EXPECT_TRUE(schema["properties"].contains(k)) << k;
}

TEST(GuiderActor, DecAbove90FailsAndTheMountStays) {
  Fixture f;
  const auto before = f.mount_state();
  CommandResult r = f.send("guide 10.0 95.0");
  EXPECT_EQ(r.status, actor::CommandStatus::kFailed);
  EXPECT_NE(r.error_text().find("Dec"), std::string::npos) << r.error_text();
  EXPECT_TRUE(same_pointing(before, f.mount_state()));
  EXPECT_EQ(f.unit->status(), kIdle);
}

TEST(GuiderActor, TargetBelowTheAltitudeLimitFailsAndTheMountStays) {
  Fixture f;
  const auto before = f.mount_state();
  const core::SkyPosition low = icrs_at(200.0, 10.0, f.clock.now());
  CommandResult r = f.send(fmt::format("acquire {} {}", low.ra.deg(), low.dec.deg()));
  EXPECT_EQ(r.status, actor::CommandStatus::kFailed);
  EXPECT_NE(r.error_text().find("altitude"), std::string::npos) << r.error_text();
  EXPECT_TRUE(same_pointing(before, f.mount_state()));
}

TEST(GuiderActor, OffsetsBeyondTheLimitsOrWhileIdleAndPixelsOffTheFrameFail) {
  Fixture f;
  CommandResult big = f.send("offset --ra 5000");
  EXPECT_EQ(big.status, actor::CommandStatus::kFailed);
  EXPECT_FALSE(big.error_text().empty());
  CommandResult idle = f.send("offset --ra 1");  // valid, but nothing is guiding
  EXPECT_EQ(idle.status, actor::CommandStatus::kFailed);
  // set-pixel while idle is kept for the next guide (lvmguider); outside the full frame it fails.
  EXPECT_TRUE(f.send("set-pixel 2500 1000").ok());
  CommandResult px = f.send("set-pixel 6000 1000");
  EXPECT_EQ(px.status, actor::CommandStatus::kFailed);
  EXPECT_NE(px.error_text().find("full frame"), std::string::npos) << px.error_text();
  CommandResult corr = f.send("corrections disable");
  EXPECT_TRUE(corr.ok());
  EXPECT_FALSE(f.unit->corrections_enabled());
  EXPECT_TRUE(f.send("corrections enable").ok());
  EXPECT_TRUE(f.unit->corrections_enabled());
}

TEST(GuiderActor, GuideWhileAcquiringFailsAndTheAcquisitionGoesOn) {
  Fixture f;
  const core::SkyPosition target = icrs_at(100.0, 60.0, f.clock.now() + secs(30));
  std::optional<CommandResult> acq;
  f.client->send_command("lvm.sci.guider",
                         fmt::format("acquire {} {}", target.ra.deg(), target.dec.deg()), {},
                         [&](CommandResult r) { acq = std::move(r); });
  f.ex.run_virtual(f.clock, f.clock.now() + secs(5));  // the slew is under way
  ASSERT_FALSE(acq.has_value());
  EXPECT_NE(f.unit->status() & kAcquiring, 0u);
  CommandResult g = f.send(fmt::format("guide {} {}", target.ra.deg(), target.dec.deg()));
  EXPECT_EQ(g.status, actor::CommandStatus::kFailed);
  EXPECT_NE(g.error_text().find("not idle"), std::string::npos) << g.error_text();
  CommandResult stop = f.send("stop");
  EXPECT_TRUE(stop.ok());
  for (int i = 0; i < 600 && !acq; ++i) f.ex.run_virtual(f.clock, f.clock.now() + secs(1));
  ASSERT_TRUE(acq.has_value());
  EXPECT_EQ(acq->status, actor::CommandStatus::kFailed);  // stopped
}

TEST(GuiderActor, FocusWithoutStarsFailsAndTheFocuserReturns) {
  sim::SimulatedObservatoryOptions o;
  o.atmosphere.cloud_fraction = 1.0;
  o.atmosphere.cloud_max_extinction_mag = 10.0;
  Fixture f(o);
  f.point(icrs_at(120.0, 60.0, f.clock.now() + secs(30)));
  const double start = f.focuser_dt();
  CommandResult r = f.send(fmt::format("focus -g {} -t 5", start + 0.2), 900.0);
  EXPECT_EQ(r.status, actor::CommandStatus::kFailed);
  EXPECT_NE(r.error_text().find("stars"), std::string::npos) << r.error_text();
  // The sweep, then the scan around the guess that looks for stars further out.
  const AutofocusOptions ao;
  EXPECT_EQ(keywords(r, "focus_point").size(), static_cast<std::size_t>(ao.steps + ao.scan_steps));
  EXPECT_NEAR(f.focuser_dt(), start, 1e-6);
}

// focus -> best_focus near the truth; focus-info then has the reference; adjust-focus moves by
// the model (nothing when the temperature has not changed) or by a relative value.
TEST(GuiderActor, FocusThenFocusInfoAndAdjustFocus) {
  Fixture f;
  f.point(icrs_at(120.0, 60.0, f.clock.now() + secs(30)));
  auto* tel = *f.obs->telescope("sci");
  const double bench = f.obs->weather_at(f.clock.now()).bench_temperature_degc;
  const double truth = sim::TruthAccess::focuser_true_best_focus_dt(*tel->focuser, bench);
  CommandResult r = f.send(fmt::format("focus -g {:.3f} -t 5", truth + 0.2), 900.0);
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_EQ(keywords(r, "focus_point").size(), 7u);
  const Json* best = r.keyword("best_focus");
  ASSERT_NE(best, nullptr);
  // 0.1 DT is a 0.5 px defocus disc: ~2 % in FWHM at 1.5" seeing (autofocus_test checks 2 %).
  EXPECT_NEAR((*best)["focus"].get<double>(), truth, 0.1);
  EXPECT_EQ((*best)["fit_method"].get<std::string>(), "hyperbola");
  EXPECT_NEAR(f.focuser_dt(), (*best)["focus"].get<double>(), 0.002);

  CommandResult info = f.send("focus-info");
  ASSERT_TRUE(info.ok());
  ASSERT_NE(info.keyword("reference_focus"), nullptr);
  EXPECT_NEAR((*info.keyword("reference_focus"))["focus"].get<double>(),
              (*best)["focus"].get<double>(), 1e-9);
  ASSERT_NE(info.keyword("current_focus"), nullptr);

  const double p0 = f.focuser_dt();
  CommandResult rel = f.send("adjust-focus 0.3 --relative");
  ASSERT_TRUE(rel.ok()) << rel.error_text();
  EXPECT_NEAR(f.focuser_dt(), p0 + 0.3, 0.003);
  CommandResult ref = f.send("adjust-focus --reference");
  ASSERT_TRUE(ref.ok()) << ref.error_text();
  EXPECT_NEAR(f.focuser_dt(), p0, 0.003);
  CommandResult bad = f.send("adjust-focus 1000");
  EXPECT_EQ(bad.status, actor::CommandStatus::kFailed);
  EXPECT_NEAR(f.focuser_dt(), p0, 0.003);
}

TEST(GuiderActor, ExposeReportsAFrameKeyword) {
  Fixture f;
  f.point(icrs_at(120.0, 60.0, f.clock.now() + secs(30)));
  CommandResult r = f.send("expose -t 2");
  ASSERT_TRUE(r.ok()) << r.error_text();
  auto frames = keywords(r, "frame");
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]["filenames"].size(), 2u);  // east and west
  EXPECT_GT(frames[0]["n_sources"].get<int>(), 3);
  EXPECT_EQ(f.unit->status(), kIdle);
}

// A short guide run through the actor: measured_pointing and correction_applied every frame,
// the summary at the end.
TEST(GuiderActor, GuideEmitsMeasuredPointingAndCorrections) {
  Fixture f;
  const core::SkyPosition target = icrs_at(140.0, 55.0, f.clock.now() + secs(30));
  CommandResult r = f.send(
      fmt::format("guide {} {} --duration 240 -t 5", target.ra.deg(), target.dec.deg()), 900.0);
  ASSERT_TRUE(r.ok()) << r.error_text();
  const auto mp = keywords(r, "measured_pointing");
  ASSERT_GE(mp.size(), 5u);
  bool guiding = false;
  for (const auto& m : mp) guiding |= m["mode"].get<std::string>() == "guide";
  EXPECT_TRUE(guiding);
  EXPECT_FALSE(keywords(r, "correction_applied").empty());
  ASSERT_NE(r.keyword("guide_summary"), nullptr);
  EXPECT_GT((*r.keyword("guide_summary"))["iterations"].get<int>(), 3);
}

}  // namespace
}  // namespace lvmagp::agp
