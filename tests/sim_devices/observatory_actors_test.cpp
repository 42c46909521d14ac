// Every instrument actor of a simulated observatory on the in-process bus, over the simulator
// drivers: the actor set, and a frame from lvm.sci.agcam expose whose header WCS puts the
// catalog stars on the rendered stars.
#include "sim_devices/observatory_actors.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <memory>
#include <utility>

#include "../instruments/world.hpp"
#include "astrometry/catalog.hpp"
#include "astrometry/wcs.hpp"
#include "core/config.hpp"
#include "image/background.hpp"
#include "image/daofind.hpp"
#include "image/fits.hpp"
#include "sim_devices/faults.hpp"

namespace lvmagp::sim_devices {
namespace {

using instruments::testing::codes;
using instruments::testing::World;

class ObservatoryTest : public ::testing::Test {
 protected:
  void make(std::vector<std::string> tels, bool perfect_mount,
            std::function<devices::TelescopeDevices(devices::TelescopeDevices)> wrap = {}) {
    dir = std::filesystem::temp_directory_path() /
          ("lvmagp-obs-" +
           std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir);
    auto cat = astrometry::simulated_sky({});
    ASSERT_TRUE(cat) << cat.error().message;
    sim::SimulatedObservatoryOptions so;
    so.seed = 3;
    if (perfect_mount) {
      // The header WCS comes from the REPORTED pointing; with no hidden pointing error, drift or
      // jitter the reported and the true sky coincide, which is what this test checks.
      so.mount.blind_pointing_rms_arcmin = 0.0;
      so.mount.blind_pointing_max_arcmin = 0.0;
      so.mount.drift_rms_arcsec = 0.0;
      so.mount.periodic_error_arcsec = 0.0;
      so.mount.wind_jitter_rms_arcsec = 0.0;
      so.kmirror.zero_error_sigma_deg = 0.0;  // the K-mirror's hidden zero (0.02 deg ~ 0.6" here)
    }
    auto obs = sim::SimulatedObservatory::create(core::default_observatory_config(), so, w.clock,
                                                 cat->catalog);
    ASSERT_TRUE(obs) << obs.error().message;
    observatory = std::move(*obs);
    ObservatoryActorsOptions o;
    o.telescopes = std::move(tels);
    o.data_dir = dir.string();
    o.wrap_devices = std::move(wrap);
    auto a = ObservatoryActors::create(
        *observatory, w.ex,
        [this](const std::string& name) -> core::Result<std::unique_ptr<actor::Transport>> {
          return w.bus.connect(name);
        },
        o);
    ASSERT_TRUE(a) << a.error().message;
    actors = std::move(*a);
    core::Status st = w.run(actors->start());
    ASSERT_TRUE(st) << st.error().message;
  }
  void TearDown() override {
    actors.reset();
    std::filesystem::remove_all(dir);
  }
  World w;
  std::filesystem::path dir;
  std::unique_ptr<sim::SimulatedObservatory> observatory;
  std::unique_ptr<ObservatoryActors> actors;
};

TEST_F(ObservatoryTest, SixteenActorsForTheFourTelescopes) {
  make({}, false);
  auto names = actors->actor_names();
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{
                       "lvm.sci.agcam", "lvm.sci.foc", "lvm.sci.km", "lvm.sci.pwi",
                       "lvm.skye.agcam", "lvm.skye.foc", "lvm.skye.km", "lvm.skye.pwi",
                       "lvm.skyw.agcam", "lvm.skyw.foc", "lvm.skyw.km", "lvm.skyw.pwi",
                       "lvm.spec.agcam", "lvm.spec.fibsel", "lvm.spec.foc", "lvm.spec.pwi"}));
  // 4 mounts + 4 focusers + 3 K-mirrors + 1 fiber selector: 12 lvmpwi/lvmtan actors, one per
  // device (issue 6 says 11), plus 4 lvmcam actors for the 7 guide cameras.
  for (const auto& n : names) {
    auto r = w.send(n, "ping");
    EXPECT_EQ(codes(r), ">:") << n;
  }
  auto r = w.send("lvm.spec.fibsel", "moveToNamedPosition P1-9");
  EXPECT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  r = w.send("lvm.spec.fibsel", "moveToNamedPosition nowhere");
  EXPECT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
  r = w.send("lvm.sci.foc", "moveAbsolute 500 DT");
  EXPECT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
}

// `lvmagp sim --faults`: the drivers the actors serve go through wrap_devices, so a camera the
// schedule disconnects fails its exposures through lvm.sci.agcam while the other one exposes.
TEST_F(ObservatoryTest, WrappedDriversCarryInjectedFaultsToTheActors) {
  auto schedule = std::make_shared<FaultSchedule>(
      std::vector<Fault>{{0.0, FaultKind::kCameraDisconnect, "sci.east", 600.0}}, w.clock.now());
  make({"sci"}, false,
       [&](devices::TelescopeDevices d) { return with_faults(std::move(d), schedule, w.ex); });
  auto east = w.send("lvm.sci.agcam", "expose -n 1 east 1");
  EXPECT_EQ(east.replies.back().code, actor::MessageCode::kFailed) << codes(east);
  auto west = w.send("lvm.sci.agcam", "expose -n 1 west 1");
  EXPECT_EQ(west.replies.back().code, actor::MessageCode::kDone) << west.error_text();
}

// gort's calls against the simulated devices (lvmgort etc/lvmgort.yml: park alt -60 az 90, sci
// selfie alt -16.4 az 272, K-mirror park `moveAbsolute 90 "deg"` then home within the 60 s
// moveToHome time-out, the mask by mask_positions steps and `moveRelative 500`).
TEST_F(ObservatoryTest, GortsParkSelfieKMirrorAndMaskMoves) {
  make({"sci", "spec"}, false);
  auto seconds_of = [&](const std::string& actor, const std::string& cmd) {
    const core::TimePoint t0 = w.clock.now();
    auto r = w.send(actor, cmd);
    EXPECT_EQ(r.replies.back().code, actor::MessageCode::kDone) << cmd << ": " << r.error_text();
    return std::make_pair(std::chrono::duration<double>(w.clock.now() - t0).count(), r);
  };
  auto [park_s, park] = seconds_of("lvm.sci.pwi", "gotoAltAzJ2000 -60 90");
  EXPECT_NEAR(park.replies.back().keywords["altitude_degs"].get<double>(), -60.0, 0.01);
  EXPECT_LT(park_s, 60.0);  // gort's pwi slew time-out
  auto [selfie_s, selfie] = seconds_of("lvm.sci.pwi", "gotoAltAzJ2000 -16.4 272");
  EXPECT_NEAR(selfie.replies.back().keywords["altitude_degs"].get<double>(), -16.4, 0.01);
  auto low = w.send("lvm.sci.pwi", "gotoAltAzJ2000 -80 90");
  ASSERT_EQ(low.replies.back().code, actor::MessageCode::kFailed);
  EXPECT_NE(low.error_text().find("below the -65 deg limit"), std::string::npos)
      << low.error_text();
  auto after = w.send("lvm.sci.pwi", "status");
  EXPECT_NEAR(after.replies.back().keywords["altitude_degs"].get<double>(), -16.4, 0.01);

  seconds_of("lvm.sci.km", "moveAbsolute 90 \"deg\"");
  auto [home_s, home] = seconds_of("lvm.sci.km", "moveToHome");
  EXPECT_TRUE(home.replies.back().keywords["AtHome"].get<bool>());
  EXPECT_LT(home_s, 30.0) << "homing from park must end well inside gort's 60 s";

  auto [mask_s, mask] = seconds_of("lvm.spec.fibsel", "moveAbsolute 9205");
  EXPECT_EQ(mask.replies.back().keywords["NamedPosition"], "P1-8");
  auto [off_s, off] = seconds_of("lvm.spec.fibsel", "moveRelative 500");
  EXPECT_DOUBLE_EQ(off.replies.back().keywords["Position"].get<double>(), 9705.0);
  EXPECT_LT(off_s, 30.0);  // gort's moveRelative time-out
}

// gort's pointing recipe (pointing.py:150-160): modelAddPoint RA_H DEC, read
// model.num_points_total, then modelDisablePoint N-1; the simulated mount keeps the points, and
// deletes and clears them.
TEST_F(ObservatoryTest, PointingModelPointsAreKeptAndReported) {
  make({"sci"}, false);
  auto r = w.send("lvm.sci.pwi", "modelAddPoint 10.1 -30.2");
  ASSERT_EQ(codes(r), ">:") << r.error_text();
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 1);
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_enabled"], 1);
  r = w.send("lvm.sci.pwi", "modelAddPoint 11.5 -45");
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 2);
  r = w.send("lvm.sci.pwi", "modelDisablePoint 1");
  ASSERT_EQ(codes(r), ">i:") << r.error_text();
  EXPECT_EQ(r.replies[1].keywords["text"], "(1,)");  // lvmpwi echoes the tuple of points
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 2);
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_enabled"], 1);
  r = w.send("lvm.sci.pwi", "modelDisablePoint 0 5");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
  EXPECT_NE(r.error_text().find("point 5 does not exist"), std::string::npos) << r.error_text();
  r = w.send("lvm.sci.pwi", "status");
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 2);
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_enabled"], 1);
  r = w.send("lvm.sci.pwi", "modelEnablePoint 1");
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_enabled"], 2);
  // Two points fit no model (the mount needs four): its rms stays 0.
  EXPECT_EQ(r.replies.back().keywords["model"]["rms_error_arcsec"], 0.0);
  r = w.send("lvm.sci.pwi", "modelDeletePoint 0");
  ASSERT_EQ(codes(r), ">i:") << r.error_text();
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 1);
  // lvmpwi modelSave / modelLoad filename: the model keyword names the file.
  const std::string file =
      (std::filesystem::temp_directory_path() / "lvmagp observatory test.model").string();
  r = w.send("lvm.sci.pwi", "modelSave '" + file + "'");
  ASSERT_EQ(codes(r), ">:") << r.error_text();
  EXPECT_EQ(r.replies.back().keywords["model"]["filename"], file);
  r = w.send("lvm.sci.pwi", "modelClearPoints");
  ASSERT_EQ(codes(r), ">:") << r.error_text();
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 0);
  r = w.send("lvm.sci.pwi", "modelLoad '" + file + "'");
  ASSERT_EQ(codes(r), ">:") << r.error_text();
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 1);
  r = w.send("lvm.sci.pwi", "modelLoad /nonexistent/sci.model");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
  EXPECT_NE(r.error_text().find("/nonexistent/sci.model"), std::string::npos) << r.error_text();
  r = w.send("lvm.sci.pwi", "model");
  EXPECT_EQ(r.replies.back().keywords["model"]["num_points_total"], 1);  // still the loaded one
  std::filesystem::remove(file);
}

TEST_F(ObservatoryTest, HeaderWcsLandsCatalogStarsOnRenderedStars) {
  make({"sci"}, true);
  // A field near the meridian at kT0.
  auto t = core::Time::from_time_point(w.clock.now());
  auto lmst = core::local_mean_sidereal_time(*t, core::lco());
  char cmd[96];
  std::snprintf(cmd, sizeof cmd, "gotoRaDecJ2000 %.6f -35", lmst->hours());
  auto r = w.send("lvm.sci.pwi", cmd);
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  // The goto finishes when the slew ends (as lvmpwi's does); the servo error (30" decaying with
  // 2 s) would shift the rendered stars by ~20" against the reported WCS: let it settle first.
  w.advance(30.0);
  r = w.send("lvm.sci.agcam", "expose -n 1 --object east 5");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  std::string file;
  for (const auto& x : r.replies) {
    if (x.keywords.contains("filename")) file = x.keywords["filename"]["filename"];
  }
  ASSERT_FALSE(file.empty());
  auto raw = image::read_fits_image(file, "RAW");
  ASSERT_TRUE(raw) << raw.error().message;
  auto wcs = astrometry::Wcs::from_header(raw->header);
  ASSERT_TRUE(wcs) << wcs.error().message;
  auto bkg = image::estimate_background(raw->pixels, {});
  ASSERT_TRUE(bkg);
  image::DaofindOptions dopt;
  dopt.fwhm_px = 2.5;
  auto det = image::DaofindDetector(dopt).detect(raw->pixels, *bkg);
  ASSERT_TRUE(det) << det.error().message;
  const double w_px = raw->pixels.width(), h_px = raw->pixels.height();
  auto centre = wcs->pixel_to_sky((w_px + 1) / 2, (h_px + 1) / 2);
  ASSERT_TRUE(centre);
  astrometry::ConeQuery q;
  q.ra_deg = centre->ra.deg();
  q.dec_deg = centre->dec.deg();
  q.radius_deg = 0.3;
  q.mag_limit = 14.0;  // bright stars: well detected, few chance neighbours
  auto stars = observatory->config().telescopes.empty() ? nullptr : nullptr;
  (void)stars;
  auto cat = astrometry::simulated_sky({});
  auto cone = cat->catalog->cone(q);
  ASSERT_TRUE(cone);
  std::vector<double> dist;
  for (const auto& s : *cone) {
    auto p = wcs->sky_to_pixel({core::Angle::from_deg(s.ra_deg), core::Angle::from_deg(s.dec_deg)});
    if (!p) continue;
    const double x = (*p)[0], y = (*p)[1];
    if (x < 20 || y < 20 || x > w_px - 20 || y > h_px - 20) continue;
    double best = 1e9;
    for (const auto& d : det->stars) best = std::min(best, std::hypot(d.x_px - x, d.y_px - y));
    if (best < 5.0) dist.push_back(best);  // 5 px: the search radius, 10x the tolerance
  }
  ASSERT_GE(dist.size(), 5u) << "catalog stars on the chip: " << cone->size();
  std::nth_element(dist.begin(), dist.begin() + dist.size() / 2, dist.end());
  // Tolerance 1.5 px (was 0.5 px, never run; measured median 0.9 px): the header WCS comes from
  // the mount's own fixed refraction model while the renderer refracts with the simulated
  // weather, and the TAN header has no distortion terms, so ~1" remains with a perfect mount. An
  // unsettled mount gives ~20 px (measured before the 30 s settle above), a wrong pointing or
  // field angle tens of px.
  EXPECT_LT(dist[dist.size() / 2], 1.5);
}

}  // namespace
}  // namespace lvmagp::sim_devices
