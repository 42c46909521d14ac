// `lvmagp demo --array N`'s pure parts (apps/lvmagp/demo_array.hpp): names, the copied config,
// targets checked against ERFA's own ICRS -> Galactic (eraIcrs2g, the inverse of what drew them)
// and the altitude at LCO, the shards and the load arithmetic by hand; and the run itself.
#include "lvmagp/demo_array.hpp"

#include <erfa.h>

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_test_util.hpp"
#include "core/observed.hpp"
#include "core/site.hpp"
#include "optics/focal_plane.hpp"

namespace lvmagp::app {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(DemoArray, NamesAreNumberedFromOne) {
  EXPECT_EQ(array_names(3), (std::vector<std::string>{"sci01", "sci02", "sci03"}));
  EXPECT_EQ(array_names(100).back(), "sci100");
  EXPECT_EQ(array_names(100).front(), "sci001");
}

TEST(DemoArray, TheConfigCopiesSciWithItsPlacementsWrittenOut) {
  const core::ObservatoryConfig base = core::default_observatory_config();
  auto c = array_config(base, 5);
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c->telescopes.size(), 5u);
  const core::TelescopeConfig& t = c->telescopes.at("sci03");
  EXPECT_TRUE(t.has_kmirror);
  EXPECT_EQ(t.cameras, base.telescopes.at("sci").cameras);
  // sci east as lvmguider measured it (optics/focal_plane.cpp).
  ASSERT_TRUE(t.camera_placements.contains("east"));
  EXPECT_DOUBLE_EQ(t.camera_placements.at("east").rotation_deg, 89.98);
  EXPECT_DOUBLE_EQ(t.camera_placements.at("east").shift_x_px, 3512.74);
  auto p = lvmagp::optics::configured_camera_placement("sci03", t, "east");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_DOUBLE_EQ(p->shift_z_px, 447.25);
  EXPECT_EQ(array_config(base, 0).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(array_config(base, 1000).error().code, core::ErrorCode::kInvalidArgument);
  core::ObservatoryConfig no_sci = base;
  no_sci.telescopes.erase("sci");
  EXPECT_EQ(array_config(no_sci, 2).error().code, core::ErrorCode::kNotFound);
  // Without the config's placements, a telescope that is not LVM's has none.
  core::TelescopeConfig bare = base.telescopes.at("sci");
  auto none = lvmagp::optics::configured_camera_placement("sci03", bare, "east");
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("telescopes.sci03.camera_placements"), std::string::npos);
}

TEST(DemoArray, EveryOtherTargetLiesInTheGalacticPlaneAndAllStandHigh) {
  const core::TimePoint when =
      core::Time::from_iso("2026-12-13T04:00:30Z")->to_time_point().value();
  auto targets = array_targets(12, when, 7);
  ASSERT_TRUE(targets) << targets.error().message;
  ASSERT_EQ(targets->size(), 12u);
  const core::Site site = core::lco();
  for (std::size_t i = 0; i < targets->size(); ++i) {
    const ArrayTarget& t = (*targets)[i];
    SCOPED_TRACE(t.name);
    double l = 0, b = 0;
    eraIcrs2g(t.target.ra.rad(), t.target.dec.rad(), &l, &b);
    EXPECT_EQ(t.galactic_plane, i % 2 == 0);
    if (t.galactic_plane)
      EXPECT_LT(std::abs(b / kDeg), 3.0 + 1e-9);
    else
      EXPECT_GT(std::abs(b / kDeg), 20.0 - 1e-9);
    auto obs = core::icrs_to_observed(core::IcrsStar{t.target.ra, t.target.dec},
                                      *core::Time::from_time_point(when), site,
                                      core::ObservingConditions::for_site(site));
    ASSERT_TRUE(obs);
    EXPECT_GE(obs->alt.deg(), 40.0);
    EXPECT_LE(obs->alt.deg(), 80.0);
  }
  auto again = array_targets(12, when, 7);
  EXPECT_EQ((*again)[5].target.ra.deg(), (*targets)[5].target.ra.deg());
  auto other = array_targets(12, when, 8);
  EXPECT_NE((*other)[5].target.ra.deg(), (*targets)[5].target.ra.deg());
}

TEST(DemoArray, ShardsAreRoundRobinAndTheLoadIsCpuOverFrames) {
  EXPECT_EQ(array_shards(5, 2), (std::vector<std::vector<int>>{{0, 2, 4}, {1, 3}}));
  EXPECT_EQ(array_shards(2, 8).size(), 2u);  // no empty shard
  // 3 + 1 CPU s over 40 + 40 frames: 0.05 s a frame; 5 s / 0.05 = 100 per core.
  const ArrayLoad l = array_load({{3.0, 40, 200}, {1.0, 40, 200}}, 5.0, 2);
  EXPECT_DOUBLE_EQ(l.cpu_s_per_frame, 0.05);
  EXPECT_EQ(l.telescopes_per_core, 100);
  EXPECT_EQ(l.telescopes_on_cores, 200);
  EXPECT_TRUE(std::isnan(array_load({{1.0, 0, 0}}, 5.0, 2).cpu_s_per_frame));
}

// Two telescopes of the sci kind, one on each thread, through focus, acquisition and a
// two-minute guide: both finish, and the report carries the array's figures.
TEST(DemoArray, TwoTelescopesOnTwoThreadsGuideAndReportTheirLoad) {
  CliRun r = run_cli({"demo", "--array", "2", "--threads", "2", "--guide-minutes", "2", "--json"});
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const auto j = nlohmann::json::parse(r.out);
  const auto& a = j["array"];
  EXPECT_EQ(a["telescopes"], 2);
  EXPECT_EQ(a["threads"], 2);
  EXPECT_EQ(a["failed"], 0);
  ASSERT_TRUE(a["cpu_s_per_telescope_frame"].is_number()) << a.dump();
  EXPECT_GT(a["cpu_s_per_telescope_frame"].get<double>(), 0.0);
  ASSERT_EQ(j["telescopes"].size(), 2u);
  EXPECT_EQ(j["telescopes"]["sci01"]["role"], "galactic plane");
  EXPECT_EQ(j["telescopes"]["sci02"]["role"], "science field");
  for (const auto& [name, t] : j["telescopes"].items()) {
    SCOPED_TRACE(name);
    EXPECT_GE(t["guide"]["frames"].get<double>(), 15.0);
    EXPECT_LT(t["guide"]["true_rms_ra_arcsec"].get<double>(), 0.5);
    EXPECT_LT(t["guide"]["true_rms_dec_arcsec"].get<double>(), 0.5);
  }
}

TEST(DemoArray, BadArgumentsExitWith2) {
  EXPECT_EQ(run_cli({"demo", "--array", "-1"}).code, 2);
  EXPECT_EQ(run_cli({"demo", "--array", "1000"}).code, 2);
  EXPECT_EQ(run_cli({"demo", "--array", "2", "--threads", "-2"}).code, 2);
  const CliRun f = run_cli({"demo", "--array", "2", "--faults", "x.yaml"});
  EXPECT_EQ(f.code, 2);
  EXPECT_NE(f.err.find("--array runs in-process and alone"), std::string::npos) << f.err;
}

}  // namespace
}  // namespace lvmagp::app
