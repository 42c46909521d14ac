// The guider actor lvm.sci.guider on the in-process bus, driven by an actor::Client on a virtual
// clock over the simulated observatory: lvmguider's command set and keywords, and bad input that
// fails with `f` and leaves the devices as they were (checked on the devices' reported state).
#include "agp/guider_actor.hpp"

#include <fitsio.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/inprocess_bus.hpp"
#include "core/observed.hpp"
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
  explicit Fixture(sim::SimulatedObservatoryOptions o = {}, GuiderActorOptions go = {})
      : SimUnit(o) {
    actor_transport = bus.connect("guider");
    auto g = GuiderActor::create(*unit, *actor_transport, std::move(go));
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

// Found by `lvmagp fuzz`: a fiber on a telescope without a fiber selector, with an explicit
// reference pixel, reached the selector (null) and crashed the guider. It is bad input: refused
// before anything moves, and the FAILED status the last sequence left stays for the operator to
// see.
TEST(GuiderActor, BadFibersAndPixelsAreRefusedAndTheStatusKept) {
  Fixture f;
  f.unit->set_status_bits(kFailed, kIdle);  // as a failed guide leaves it
  const auto before = f.mount_state();
  const core::SkyPosition high = icrs_at(150.0, 60.0, f.clock.now());
  for (const char* extra : {"--reference-pixel 100 100 --fiber P1-1", "--fiber P1-1"}) {
    CommandResult r = f.send(fmt::format("acquire {} {} {}", high.ra.deg(), high.dec.deg(), extra));
    EXPECT_EQ(r.status, actor::CommandStatus::kFailed) << extra;
    EXPECT_NE(r.error_text().find("no fiber selector"), std::string::npos) << r.error_text();
    EXPECT_TRUE(same_pointing(before, f.mount_state())) << extra;
    EXPECT_EQ(f.unit->status(), kFailed) << status_labels(f.unit->status());
  }
  // Found by `lvmagp fuzz`: a reference pixel far off the full frame was taken; now refused.
  for (const char* cmd : {"guide", "acquire"}) {
    CommandResult r = f.send(
        fmt::format("{} {} {} --reference-pixel 1e26 61.4", cmd, high.ra.deg(), high.dec.deg()));
    EXPECT_EQ(r.status, actor::CommandStatus::kFailed) << cmd;
    EXPECT_NE(r.error_text().find("outside the 5000 x 2000 full frame"), std::string::npos)
        << r.error_text();
    EXPECT_TRUE(same_pointing(before, f.mount_state())) << cmd;
    EXPECT_EQ(f.unit->status(), kFailed) << status_labels(f.unit->status());
  }
  // A target below the limit is refused the same way; a good sequence then clears FAILED.
  const core::SkyPosition low = icrs_at(200.0, 10.0, f.clock.now());
  CommandResult r = f.send(fmt::format("acquire {} {}", low.ra.deg(), low.dec.deg()));
  EXPECT_EQ(r.status, actor::CommandStatus::kFailed);
  EXPECT_EQ(f.unit->status(), kFailed) << status_labels(f.unit->status());
  CommandResult e = f.send("expose -t 2");
  ASSERT_TRUE(e.ok()) << e.error_text();
  EXPECT_EQ(f.unit->status(), kIdle) << status_labels(f.unit->status());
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

// The parameter `name` of command `cmd` in a get-command-model reply (null when absent).
Json model_param(const Json& model, const std::string& cmd, const std::string& name) {
  for (const auto& p : model["commands"][cmd]["params"])
    if (p["name"] == name) return p;
  return nullptr;
}

// The command model lvmgort builds its strings from (unclick), as lvmguider 0.8's click
// declarations give it (docs/lvmgort.md part c): the names, kinds, types and defaults of what
// gort sends. A Float with nargs 2 instead of the Tuple would lose its flag in unclick's string;
// a default unlike lvmguider's would be omitted by unclick and replaced by ours.
TEST(GuiderActor, CommandModelIsLvmguiders) {
  Fixture f;
  CommandResult r = f.send("get-command-model");
  ASSERT_TRUE(r.ok()) << r.error_text();
  ASSERT_NE(r.keyword("command_model"), nullptr);
  const Json& m = *r.keyword("command_model");
  const Json pixel = model_param(m, "guide", "reference_pixel");
  ASSERT_TRUE(pixel.is_object());
  EXPECT_EQ(pixel["opts"], Json::array({"--reference-pixel"}));
  EXPECT_EQ(pixel["type"]["param_type"], "Tuple");
  EXPECT_EQ(pixel["nargs"], 2);
  EXPECT_EQ(model_param(m, "guide", "guide_tolerance")["type"]["param_type"], "Float");
  EXPECT_EQ(model_param(m, "guide", "exposure_time")["default"], 5.0);
  EXPECT_EQ(model_param(m, "guide", "apply_corrections")["secondary_opts"],
            Json::array({"--no-apply-corrections"}));
  const Json pa = model_param(m, "guide", "pa");
  EXPECT_EQ(pa["param_type_name"], "argument");
  EXPECT_EQ(pa["required"], false);
  const Json mode = model_param(m, "corrections", "mode");
  EXPECT_EQ(mode["param_type_name"], "argument");
  EXPECT_EQ(mode["type"]["choices"], Json::array({"enable", "disable"}));
  EXPECT_EQ(model_param(m, "focus", "step_size")["default"], 0.2);
  EXPECT_EQ(model_param(m, "focus", "steps")["type"]["param_type"], "Float");
  EXPECT_EQ(model_param(m, "focus", "steps")["default"], 7.0);
  EXPECT_EQ(model_param(m, "focus", "exposure_time")["default"], 10.0);
  EXPECT_EQ(model_param(m, "focus", "fit_method")["type"]["choices"],
            Json::array({"parabola", "spline"}));
  EXPECT_EQ(model_param(m, "focus", "fit_method")["default"], "spline");
  EXPECT_TRUE(model_param(m, "stop", "soft").is_object());
  EXPECT_EQ(model_param(m, "expose", "flavour")["type"]["param_type"], "String");
  CommandResult v = f.send("version");
  ASSERT_NE(v.keyword("version"), nullptr);
  const std::string version = v.keyword("version")->get<std::string>();
  EXPECT_GE(std::stoi(version.substr(0, version.find('.'))) * 100 +
                std::stoi(version.substr(version.find('.') + 1)),
            4)
      << version;  // >= 0.4: gort sends guide's PA
  // Before any sweep focus-info still sends reference_focus as a dict (gort reads .timestamp).
  CommandResult info = f.send("focus-info");
  ASSERT_TRUE(info.ok()) << info.error_text();
  ASSERT_NE(info.keyword("reference_focus"), nullptr);
  EXPECT_TRUE(info.keyword("reference_focus")->is_object());
  EXPECT_TRUE((*info.keyword("reference_focus"))["timestamp"].is_null());
  EXPECT_EQ(f.send("expose -f flat").status, actor::CommandStatus::kFailed);
}

// The pointing run over the bus: a model of 6 points in the lco world's mount, its keyword as
// pointing_run_json writes it, the points in the mount; a bad request fails before any slew.
TEST(GuiderActor, PointingModelFillsTheMountsModelAndReportsItsTerms) {
  auto world = sim::world_preset("lco");
  ASSERT_TRUE(world);
  Fixture f(*world);
  CommandResult bad = f.send("pointing-model --stars 2");
  EXPECT_EQ(bad.status, actor::CommandStatus::kFailed);
  EXPECT_NE(bad.error_text().find("stars is 2"), std::string::npos) << bad.error_text();
  CommandResult r = f.send("pointing-model --stars 6 --validate 2 -t 2", 7200.0);
  ASSERT_TRUE(r.ok()) << r.error_text();
  ASSERT_NE(r.keyword("pointing_model"), nullptr);
  const Json& m = *r.keyword("pointing_model");
  EXPECT_EQ(m["telescope"], "sci");
  EXPECT_EQ(m["stars"], 6);
  EXPECT_EQ(m["points"].size(), 6u);
  EXPECT_EQ(m["mount_model"]["num_points_total"], 6);
  EXPECT_GT(m["rms_before_arcsec"].get<double>(), m["rms_after_arcsec"].get<double>());
  EXPECT_FALSE(m["terms"].empty());
  EXPECT_EQ(m["validated"], 2);
  EXPECT_EQ(f.mount_state().model.num_points_total, 6);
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
  // The fitted curve, sampled for a plot: its lowest sample is the fit's minimum to a sample step,
  // with the fit's FWHM there, and so near the true focus.
  const auto curves = keywords(r, "focus_curve");
  ASSERT_EQ(curves.size(), 1u);
  const Json& pts = curves[0]["points"];
  ASSERT_GE(pts.size(), 20u);
  const double step = pts[1][0].get<double>() - pts[0][0].get<double>();
  const auto lowest = std::min_element(pts.begin(), pts.end(), [](const Json& a, const Json& b) {
    return a[1].get<double>() < b[1].get<double>();
  });
  EXPECT_NEAR((*lowest)[0].get<double>(), (*best)["focus"].get<double>(), step);
  EXPECT_NEAR((*lowest)[1].get<double>(), (*best)["fwhm"].get<double>(), 0.02);
  EXPECT_NEAR((*lowest)[0].get<double>(), truth, 0.1 + step);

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

// A short guide run through the actor, as lvmgort runs it: the mount and K-mirror already on the
// target, guide without --slew. measured_pointing and correction_applied every frame, the frame
// keyword numbered as the AG frames and naming their files, the summary at the end, and a status
// keyword gort's strict Flag reads (lvmguider's bits only).
TEST(GuiderActor, GuideEmitsMeasuredPointingAndCorrections) {
  Fixture f;
  const core::SkyPosition target = icrs_at(140.0, 55.0, f.clock.now() + secs(30));
  f.point(target);
  const double focus = f.focuser_dt();
  std::vector<Json> statuses;
  f.client->set_reply_listener([&](const actor::Reply& r) {
    if (r.keywords.contains("status")) statuses.push_back(r.keywords["status"]);
  });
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
  const auto frames = keywords(r, "frame");
  ASSERT_GE(frames.size(), 5u);
  std::uint64_t last = 0;
  for (const auto& fr : frames) {
    const auto seqno = fr["seqno"].get<std::uint64_t>();
    EXPECT_GT(seqno, last);  // the agcam's frame numbers, not a per-guide count from 1
    last = seqno;
    EXPECT_LE(fr["filenames"].size(), 2u) << fr.dump();  // the files the cameras wrote
    for (const auto& name : fr["filenames"])
      EXPECT_NE(name.get<std::string>().find(fmt::format("{:08d}", seqno)), std::string::npos)
          << name;
    ASSERT_TRUE(fr["focus_position"].is_number()) << fr.dump();
    EXPECT_NEAR(fr["focus_position"].get<double>(), focus, 1e-3);
  }
  // Each camera's detections of each frame, for the operator's view: inside the frame, at most
  // the frame's count, the matched ones marked (a solved camera has at least the 4 a solve needs).
  std::map<std::uint64_t, std::size_t> marked;
  const auto sources = keywords(r, "sources");
  ASSERT_GE(sources.size(), frames.size());
  for (const auto& s : sources) {
    const std::string cam = s["camera"].get<std::string>();
    EXPECT_TRUE(cam == "east" || cam == "west") << cam;
    const double w = s["width"].get<double>();
    const double h = s["height"].get<double>();
    ASSERT_GT(w, 0.0);
    int used = 0;
    for (const auto& xy : s["xy"]) {
      EXPECT_GE(xy[0].get<double>(), -0.5);
      EXPECT_LT(xy[0].get<double>(), w - 0.5);
      EXPECT_GE(xy[1].get<double>(), -0.5);
      EXPECT_LT(xy[1].get<double>(), h - 0.5);
      used += xy[3].get<int>();
    }
    EXPECT_LE(s["xy"].size(), 150u);
    // The IFU, in this camera's pixels: beside the chip on sci (between east and west).
    ASSERT_TRUE(s["ifu"].is_array()) << s.dump();
    const double ix = s["ifu"][0].get<double>();
    EXPECT_TRUE(ix < -0.5 || ix > w - 0.5 || s["ifu"][1].get<double>() < -0.5 ||
                s["ifu"][1].get<double>() > h - 0.5)
        << s.dump();
    if (s["solved"].get<bool>()) {
      EXPECT_GE(used, 4) << s.dump();
    }
    marked[s["frameno"].get<std::uint64_t>()] += s["xy"].size();
  }
  for (const auto& fr : frames)
    EXPECT_LE(marked[fr["seqno"].get<std::uint64_t>()], fr["n_sources"].get<std::size_t>());
  ASSERT_FALSE(statuses.empty());
  for (const auto& st : statuses) {
    const auto bits = std::stoul(st.get<std::string>(), nullptr, 16);
    EXPECT_EQ(bits & ~0x3FFul, 0u) << st;  // IDLE (1) .. DRIFTING (512)
    EXPECT_NE(bits, 0u);
  }
}

// The GUIDERDATA table of one guider frame, read with bare cfitsio as downstream code would.
struct GuiderRow {
  long frameno = 0;
  double ra = 0, dec = 0, pa = 0, ra_off = 0, dec_off = 0, pa_off = 0, separation = 0;
  double ax0_applied = 0, ax1_applied = 0, ra_applied = 0, dec_applied = 0, rot_applied = 0;
  bool measured = false, applied = false;
  std::string mode;
};

std::optional<GuiderRow> read_guider_row(const std::string& path) {
  fitsfile* f = nullptr;
  int status = 0;
  fits_open_table(&f, (path + "[GUIDERDATA]").c_str(), READONLY, &status);
  if (status != 0) return std::nullopt;
  GuiderRow row;
  auto num = [&](const char* name, double& out) {
    int col = 0, anynul = 0;
    fits_get_colnum(f, CASEINSEN, const_cast<char*>(name), &col, &status);
    fits_read_col(f, TDOUBLE, col, 1, 1, 1, nullptr, &out, &anynul, &status);
  };
  auto flag = [&](const char* name, bool& out) {
    int col = 0, anynul = 0;
    char v = 0;
    fits_get_colnum(f, CASEINSEN, const_cast<char*>(name), &col, &status);
    fits_read_col(f, TLOGICAL, col, 1, 1, 1, nullptr, &v, &anynul, &status);
    out = v != 0;
  };
  double frameno = 0;
  num("frameno", frameno);
  row.frameno = static_cast<long>(frameno);
  num("ra", row.ra);
  num("dec", row.dec);
  num("pa", row.pa);
  num("ra_off", row.ra_off);
  num("dec_off", row.dec_off);
  num("pa_off", row.pa_off);
  num("separation", row.separation);
  num("ax0_applied", row.ax0_applied);
  num("ax1_applied", row.ax1_applied);
  num("ra_applied", row.ra_applied);
  num("dec_applied", row.dec_applied);
  num("rot_applied", row.rot_applied);
  flag("measured", row.measured);
  flag("applied", row.applied);
  int col = 0, anynul = 0;
  char mode[32] = {};
  char* modes[1] = {mode};
  fits_get_colnum(f, CASEINSEN, const_cast<char*>("guide_mode"), &col, &status);
  fits_read_col(f, TSTRING, col, 1, 1, 1, nullptr, modes, &anynul, &status);
  row.mode = mode;
  fits_close_file(f, &status);
  if (status != 0) return std::nullopt;
  return row;
}

// With --products-dir: one lvm.sci.guider_<seqno>.fits per iteration, its GUIDERDATA row the
// frame / measured_pointing / correction_applied keywords of that iteration.
TEST(GuiderActor, GuideWritesOneGuiderFramePerIteration) {
  const auto dir =
      std::filesystem::temp_directory_path() / fmt::format("lvmagp_guider_products_{}", ::getpid());
  std::filesystem::remove_all(dir);
  GuiderActorOptions go;
  go.products_dir = dir.string();
  Fixture f({}, go);
  const core::SkyPosition target = icrs_at(140.0, 55.0, f.clock.now() + secs(30));
  f.point(target);
  CommandResult r = f.send(
      fmt::format("guide {} {} --duration 120 -t 5", target.ra.deg(), target.dec.deg()), 900.0);
  ASSERT_TRUE(r.ok()) << r.error_text();
  const auto frames = keywords(r, "frame");
  const auto mp = keywords(r, "measured_pointing");
  const auto ca = keywords(r, "correction_applied");
  ASSERT_GE(frames.size(), 3u);
  ASSERT_EQ(frames.size(), mp.size());
  int corrected = 0;
  for (const auto& m : mp) {
    const auto seqno = m["frameno"].get<std::uint64_t>();
    const auto file = dir / fmt::format("lvm.sci.guider_{:08d}.fits", seqno);
    ASSERT_TRUE(std::filesystem::exists(file)) << file;
    auto row = read_guider_row(file.string());
    ASSERT_TRUE(row) << file;
    EXPECT_EQ(row->frameno, static_cast<long>(seqno));
    EXPECT_EQ(row->mode, m["mode"].get<std::string>());
    EXPECT_EQ(row->measured, m["measured"].get<bool>());
    EXPECT_NEAR(row->separation, m["separation"].get<double>(), 1e-9);
    EXPECT_NEAR(row->ra_off, m["radec_offset"][0].get<double>(), 1e-9);
    EXPECT_NEAR(row->dec_off, m["radec_offset"][1].get<double>(), 1e-9);
    EXPECT_NEAR(row->pa_off, m["pa_offset"].get<double>(), 1e-9);
    if (m["ra"].is_number()) {
      EXPECT_NEAR(row->ra, m["ra"].get<double>(), 1e-12);
      EXPECT_NEAR(row->dec, m["dec"].get<double>(), 1e-12);
      EXPECT_NEAR(row->pa, m["pa"].get<double>(), 1e-12);
    } else {
      EXPECT_TRUE(std::isnan(row->ra));
    }
    const Json* c = nullptr;
    for (const auto& k : ca)
      if (k["frameno"].get<std::uint64_t>() == seqno) c = &k;
    EXPECT_EQ(row->applied, c != nullptr);
    if (c != nullptr) {
      ++corrected;
      EXPECT_NEAR(row->ax0_applied, (*c)["motax_applied"][0].get<double>(), 1e-9);
      EXPECT_NEAR(row->ax1_applied, (*c)["motax_applied"][1].get<double>(), 1e-9);
      EXPECT_NEAR(row->ra_applied, (*c)["radec_applied"][0].get<double>(), 1e-9);
      EXPECT_NEAR(row->dec_applied, (*c)["radec_applied"][1].get<double>(), 1e-9);
      EXPECT_NEAR(row->rot_applied, (*c)["rot_applied"].get<double>(), 1e-9);
    }
  }
  EXPECT_GT(corrected, 0);
  // The per-night CSV is still written beside the frames.
  bool csv = false;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    csv |= e.path().extension() == ".csv";
  EXPECT_TRUE(csv);
  std::filesystem::remove_all(dir);
}

// The position the mount was last sent to: its reported position less the offsets since.
double goto_dec_deg(const devices::MountState& ms) {
  return ms.j2000.dec.deg() - ms.offset_dec_arcsec / 3600.0;
}

// Without --slew the guide starts from where the mount points (the 6' error is taken out by
// offsets; the mount is never sent to the target); --slew slews first.
TEST(GuiderActor, GuideSlewsOnlyWhenAskedTo) {
  Fixture f;
  const core::SkyPosition target = icrs_at(140.0, 55.0, f.clock.now() + secs(30));
  const core::SkyPosition off{target.ra, core::Angle::from_deg(target.dec.deg() + 0.1)};
  f.point(off);
  CommandResult r = f.send(
      fmt::format("guide {} {} --duration 60 -t 5", target.ra.deg(), target.dec.deg()), 900.0);
  ASSERT_TRUE(r.ok()) << r.error_text();
  auto ms = f.mount_state();
  EXPECT_NEAR(goto_dec_deg(ms), off.dec.deg(), 0.01);
  // Acquired by offsets: the reported place moved the 6' to the target, up to the mount's blind
  // error there (4' rms over the sky; 2' here).
  EXPECT_NEAR(ms.j2000.dec.deg(), target.dec.deg(), 0.05);
  CommandResult s = f.send(
      fmt::format("guide {} {} --slew --duration 30 -t 5", target.ra.deg(), target.dec.deg()),
      900.0);
  ASSERT_TRUE(s.ok()) << s.error_text();
  EXPECT_NEAR(goto_dec_deg(f.mount_state()), target.dec.deg(), 0.01);
}

// --ha: the first argument is an observed hour angle (Req. 9, a field at a fixed hour angle):
// the telescope goes to the ICRS place that was at that HA and Dec when the command came, which
// ERFA's forward transform at that instant takes back to the HA asked for.
TEST(GuiderActor, AcquireTakesAnHourAngle) {
  Fixture f;
  const core::TimePoint sent = f.clock.now();
  CommandResult r = f.send("acquire -20.0 -35.0 --ha -t 5", 900.0);
  for (const auto& rep : r.replies) std::cerr << actor::dump_json(rep.keywords) << "\n"; /*DBG*/
  ASSERT_TRUE(r.ok()) << r.error_text();
  // The simulator's truth: where the IFU points on the sky now (the mount's reported position
  // carries its pointing error, ~9').
  auto truth = sim::TruthAccess::sky_pointing(*f.obs, "sci", f.clock.now());
  ASSERT_TRUE(truth) << truth.error().brief();
  auto time = core::Time::from_time_point(sent);
  ASSERT_TRUE(time);
  const core::Site site = f.unit->config().site;
  auto seen = core::icrs_to_observed(core::IcrsStar{truth->ra, truth->dec}, *time, site,
                                     core::ObservingConditions::for_site(site));
  ASSERT_TRUE(seen) << seen.error().brief();
  // The acquisition holds the target to ~1" (0.0003 deg): the HA then is the one asked for.
  EXPECT_NEAR(seen->ha.deg(), -20.0, 0.003);
  EXPECT_NEAR(seen->dec.deg(), -35.0, 0.003);
  EXPECT_EQ(f.send("acquire -20.0 -95.0 --ha").status, actor::CommandStatus::kFailed);
}

// stop answers when the guide loop has ended, so a guide sent right after it is accepted; a
// guide tolerance <= 0 fails before anything moves.
TEST(GuiderActor, StopFinishesWhenTheLoopHasEnded) {
  Fixture f;
  const core::SkyPosition target = icrs_at(140.0, 55.0, f.clock.now() + secs(30));
  f.point(target);
  CommandResult bad =
      f.send(fmt::format("guide {} {} --guide-tolerance 0", target.ra.deg(), target.dec.deg()));
  EXPECT_EQ(bad.status, actor::CommandStatus::kFailed);
  EXPECT_NE(bad.error_text().find("guide tolerance 0"), std::string::npos) << bad.error_text();
  std::optional<CommandResult> guide;
  f.client->send_command("lvm.sci.guider",
                         fmt::format("guide {} {} -t 5", target.ra.deg(), target.dec.deg()), {},
                         [&](CommandResult r) { guide = std::move(r); });
  f.ex.run_virtual(f.clock, f.clock.now() + secs(40));
  ASSERT_FALSE(guide.has_value());
  CommandResult stop = f.send("stop");
  ASSERT_TRUE(stop.ok()) << stop.error_text();
  ASSERT_TRUE(guide.has_value());                   // ended before stop's reply
  EXPECT_TRUE(guide->ok()) << guide->error_text();  // a stopped guide finishes (gort re-raises f)
  EXPECT_TRUE(f.unit->idle());
  CommandResult again =
      f.send(fmt::format("guide {} {} -t 5 --one", target.ra.deg(), target.dec.deg()), 900.0);
  EXPECT_TRUE(again.ok()) << again.error_text();
}

}  // namespace
}  // namespace lvmagp::agp
