#include "sim/observatory.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

#include <erfa.h>
#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/wcs.hpp"
#include "optics/focal_plane.hpp"
#include "sim/truth.hpp"
#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using core::Angle;
using simtest::icrs_at;
using simtest::night_start;
using simtest::secs;

std::shared_ptr<const astrometry::Catalog> sky() {
  auto c = astrometry::SyntheticCatalog::create({});
  EXPECT_TRUE(c);
  return *c;
}

std::unique_ptr<SimulatedObservatory> make(core::VirtualClock& clock,
                                           const SimulatedObservatoryOptions& o = {}) {
  auto obs = SimulatedObservatory::create(core::default_observatory_config(), o, clock, sky());
  EXPECT_TRUE(obs) << (obs ? "" : obs.error().brief());
  return std::move(*obs);
}

double sep_arcsec(const core::SkyPosition& a, const core::SkyPosition& b) {
  return core::separation(a.ra, a.dec, b.ra, b.dec).arcsec();
}

// Points telescope `tel` at (az, alt) now and waits until it has settled.
core::SkyPosition acquire(core::VirtualClock& clock, SimulatedObservatory& obs,
                          const std::string& tel, double az, double alt) {
  const core::SkyPosition target = icrs_at(az, alt, clock.now() + secs(30));
  MountSim& mount = *(*obs.telescope(tel))->mount;
  EXPECT_TRUE(mount.goto_ra_dec_j2000(target));
  clock.advance_to(*mount.settled_at(0.4) + secs(0.1));
  return target;
}

TEST(SimulatedObservatory, BuildsTheLvmTelescopes) {
  EXPECT_TRUE(SimulatedObservatoryOptions{}.validate());
  core::VirtualClock clock(night_start());
  auto obs = make(clock);
  EXPECT_EQ(obs->telescope_names(), (std::vector<std::string>{"sci", "skye", "skyw", "spec"}));
  int cameras = 0;
  for (const auto& name : obs->telescope_names()) {
    TelescopeSim* t = *obs->telescope(name);
    EXPECT_EQ(t->kmirror != nullptr, name != "spec") << name;
    EXPECT_EQ(t->fiber_selector != nullptr, name == "spec") << name;
    cameras += static_cast<int>(t->cameras.size());
  }
  EXPECT_EQ(cameras, 7);
  auto missing = obs->telescope("scii");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, core::ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("sci, skye"), std::string::npos);
}

// Issue 6: with the K-mirror tracking, the field angle stays constant to < 10" over an hour.
TEST(SimulatedObservatory, KMirrorHoldsTheFieldForAnHour) {
  core::VirtualClock clock(night_start());
  auto obs = make(clock);
  TelescopeSim& sci = **obs->telescope("sci");
  const core::SkyPosition target = acquire(clock, *obs, "sci", 80.0, 50.0);
  ASSERT_TRUE(sci.kmirror->slew_start(target.ra.hours(), target.dec.deg(), 0.0));
  // The move to the start (up to 180 deg at 2 deg/s) and the first segments.
  const auto start = sci.kmirror->trajectory_start();
  ASSERT_TRUE(start);
  clock.advance_by((*start - clock.now()) + secs(5));
  ASSERT_TRUE(sci.kmirror->status().slewing) << sci.kmirror->status().last_error;
  const auto f0 = TruthAccess::field(*obs, "sci", clock.now());
  ASSERT_TRUE(f0);
  double worst = 0, mirror_turned = 0;
  const double km0 = sci.kmirror->position_deg();
  for (int i = 1; i <= 360; ++i) {
    clock.advance_by(secs(10));
    const auto f = TruthAccess::field(*obs, "sci", clock.now());
    ASSERT_TRUE(f);
    worst = std::max(worst, std::abs((f->pa - f0->pa).wrap_pm180().arcsec()));
  }
  mirror_turned = std::abs(sci.kmirror->position_deg() - km0);
  EXPECT_LT(worst, 10.0);
  EXPECT_GT(mirror_turned, 1.0);  // it did have to derotate
  // The field sits at the requested PA up to the K-mirror's hidden zero and backlash errors.
  EXPECT_LT(std::abs(f0->pa.wrap_pm180().deg()), 0.2);
}

// Issue 6: without the K-mirror the field rotates as the optics predicts.
TEST(SimulatedObservatory, FieldRotatesAsTheOpticsPredictWithoutTheKMirror) {
  core::VirtualClock clock(night_start());
  // A mount that tracks the (misaligned) sky perfectly: its drift of 34"/7 min would turn the
  // field by ~5 % more than a star fixed on the sky does (measured), which optics does not model.
  SimulatedObservatoryOptions o;
  o.mount.drift_rms_arcsec = 0.0;
  o.mount.periodic_error_arcsec = 0.0;
  o.mount.wind_jitter_rms_arcsec = 0.0;
  auto obs = make(clock, o);
  acquire(clock, *obs, "spec", 80.0, 50.0);
  const optics::Siderostat ideal;
  const core::Angle latitude = core::lco().latitude;
  TelescopeSim& spec = **obs->telescope("spec");
  auto f = TruthAccess::field(*obs, "spec", clock.now());
  ASSERT_TRUE(f);
  const Angle pa0 = f->pa;
  double predicted_deg = 0.0;
  double rate_prev = *ideal.field_rotation_rate(
      TruthAccess::mount_true_direction(*spec.mount, clock.now()), latitude);
  for (int i = 1; i <= 60; ++i) {  // 10 minutes
    clock.advance_by(secs(10));
    const double rate = *ideal.field_rotation_rate(
        TruthAccess::mount_true_direction(*spec.mount, clock.now()), latitude);
    predicted_deg += 0.5 * (rate + rate_prev) * 10.0 * 180.0 / std::numbers::pi;
    rate_prev = rate;
  }
  f = TruthAccess::field(*obs, "spec", clock.now());
  const double rotated_deg = (f->pa - pa0).wrap_pm180().deg();
  EXPECT_GT(std::abs(rotated_deg), 0.1);
  // The true mirrors are misaligned by arcminutes, which changes the rate by ~1e-3 of itself
  // (measured 7e-4); the trapezoid rule over 10 s steps is good to ~1e-5.
  EXPECT_NEAR(rotated_deg, predicted_deg, 0.003 * std::abs(predicted_deg) + 1.0 / 3600.0);
}

// The cameras look ~30' either side of the IFU, and the frame header carries the reported state.
TEST(SimulatedObservatory, CameraSeesItsTrueSkyAndReportsTheReportedOne) {
  core::VirtualClock clock(night_start());
  SimulatedObservatoryOptions o;
  o.camera.noiseless = true;
  auto obs = make(clock, o);
  const core::SkyPosition target = acquire(clock, *obs, "sci", 200.0, 60.0);
  TelescopeSim& sci = **obs->telescope("sci");
  const auto mount_truth = TruthAccess::mount(*sci.mount, clock.now());
  ASSERT_TRUE(mount_truth);
  for (const std::string cam : {"east", "west"}) {
    const auto scene = TruthAccess::camera_scene(*obs, "sci", cam, clock.now());
    ASSERT_TRUE(scene) << scene.error().brief();
    const optics::CameraPlacement& p = sci.placements.at(cam);
    const auto c = optics::camera_to_full_frame(p, 800.5, 550.5);
    const double want = std::hypot(c[0] - 2501.0, c[1] - 1001.0) * 1.00899;
    EXPECT_NEAR(sep_arcsec(scene->true_pointing.centre, mount_truth->true_j2000), want,
                0.005 * want)
        << cam;
    ASSERT_TRUE(scene->reported_pointing);
    // Reported and true chip centres differ by about the mount's blind-pointing error.
    EXPECT_NEAR(sep_arcsec(scene->reported_pointing->centre, scene->true_pointing.centre),
                mount_truth->pointing_error_arcsec, 0.1 * mount_truth->pointing_error_arcsec + 2.0);
  }
  CameraSim& east = **obs->camera("sci", "east");
  ASSERT_TRUE(east.expose(3.0));
  clock.advance_by(secs(4.0));
  auto frame = east.read_frame();
  ASSERT_TRUE(frame) << frame.error().brief();
  EXPECT_NEAR(*frame->header.get_double("RA"), target.ra.deg(), 1e-3 / std::cos(target.dec.rad()));
  EXPECT_NEAR(*frame->header.get_double("DEC"), target.dec.deg(), 1e-3);
  EXPECT_DOUBLE_EQ(*frame->header.get_double("FOCUSDT"), 40.0);
  EXPECT_TRUE(frame->header.contains("KMIRDROT"));
  EXPECT_TRUE(frame->header.contains("BENTEMPI"));
  EXPECT_EQ(*frame->header.get_string("CAMNAME"), "lvm.sci.agcam.east");
  const auto* truth = TruthAccess::camera_frame(east, frame->frame_number);
  ASSERT_NE(truth, nullptr);
  EXPECT_GT(truth->stars.size(), 10u);
  auto wcs = astrometry::Wcs::from_header(frame->header);
  ASSERT_TRUE(wcs);
  // The header's WCS (reported pointing) misses the rendered stars by the pointing error.
  const TruthStar& s = truth->stars.front();
  auto xy = wcs->sky_to_pixel({Angle::from_deg(s.ra_deg), Angle::from_deg(s.dec_deg)});
  ASSERT_TRUE(xy);
  EXPECT_GT(std::hypot((*xy)[0] - s.x_px, (*xy)[1] - s.y_px), 10.0);
}

// Issue 7: the sky truth of the IFU centre is the beam through the real weather's refraction.
// Independent: each camera's true chip pointing (what it renders) extrapolated to the IFU centre
// by the chip's TAN; the two cameras' mean cancels the differential refraction across the
// 1 deg baseline. On a night 14 C warmer than the mount's refraction model, at 45 deg altitude,
// the mount-model truth is ~2" off; the sky truth within 0.1" of the cameras' mean.
TEST(SimulatedObservatory, SkyPointingIsWhereTheCamerasSeeTheIfuCentre) {
  core::VirtualClock clock(night_start());
  SimulatedObservatoryOptions o;
  o.weather.bench_start_degc = 25.0;
  auto obs = make(clock, o);
  acquire(clock, *obs, "sci", 200.0, 45.0);
  TelescopeSim& sci = **obs->telescope("sci");
  const CameraModel& model = obs->options().camera.model;
  const optics::FullFrame ff;
  double x = 0, y = 0, z = 0;
  for (const std::string cam : {"east", "west"}) {
    const auto scene = TruthAccess::camera_scene(*obs, "sci", cam, clock.now());
    ASSERT_TRUE(scene) << scene.error().brief();
    auto wcs = astrometry::Wcs::from_pointing(
        scene->true_pointing.centre, 0.5 * (model.width_px + 1), 0.5 * (model.height_px + 1),
        model.plate_scale_arcsec_per_px(), scene->true_pointing.pa, scene->true_pointing.parity);
    ASSERT_TRUE(wcs) << wcs.error().brief();
    const auto px = optics::full_frame_to_camera(sci.placements.at(cam), ff.centre_x, ff.centre_z);
    auto p = wcs->pixel_to_sky(px[0], px[1]);
    ASSERT_TRUE(p) << p.error().brief();
    x += p->dec.cos() * p->ra.cos();
    y += p->dec.cos() * p->ra.sin();
    z += p->dec.sin();
  }
  const core::SkyPosition cameras{core::Angle::from_rad(std::atan2(y, x)).wrap_0_360(),
                                  core::Angle::from_rad(std::atan2(z, std::hypot(x, y)))};
  auto sky = TruthAccess::sky_pointing(*obs, "sci", clock.now());
  ASSERT_TRUE(sky) << sky.error().brief();
  auto mount = TruthAccess::mount(*sci.mount, clock.now());
  ASSERT_TRUE(mount);
  EXPECT_LT(sep_arcsec(*sky, cameras), 0.1);
  EXPECT_GT(sep_arcsec(mount->true_j2000, cameras), 1.0);
  std::printf("sky truth %.3f\", mount-model truth %.3f\" from the cameras' IFU centre\n",
              sep_arcsec(*sky, cameras), sep_arcsec(mount->true_j2000, cameras));
}

TEST(SimulatedObservatory, DefocusIsFocuserMinusTheTrueBestFocus) {
  core::VirtualClock clock(night_start());
  auto obs = make(clock);
  TelescopeSim& skye = **obs->telescope("skye");
  const double bench = obs->weather_at(clock.now()).bench_temperature_degc;
  const double best = TruthAccess::focuser_true_best_focus_dt(*skye.focuser, bench);
  ASSERT_TRUE(skye.focuser->move_absolute(best));
  clock.advance_by(secs(30));
  // Up to half the lost motion (0.005 DT) and the bench's change in 30 s: the 0.2 C wander
  // (1800 s correlation) moves ~0.04 C, i.e. 0.02 DT at 0.5 DT/C.
  EXPECT_NEAR(*TruthAccess::defocus_dt(*obs, "skye", clock.now()), 0.0, 0.05);
}

TEST(SimulatedObservatory, DeterministicForASeed) {
  auto run = [](std::uint64_t seed) {
    core::VirtualClock clock(night_start());
    SimulatedObservatoryOptions o;
    o.seed = seed;
    auto obs = make(clock, o);
    acquire(clock, *obs, "skyw", 140.0, 45.0);
    CameraSim& cam = **obs->camera("skyw", "west");
    EXPECT_TRUE(cam.expose(1.0));
    clock.advance_by(secs(2.0));
    auto frame = cam.read_frame();
    EXPECT_TRUE(frame);
    const auto truth = TruthAccess::mount(*(*obs->telescope("skyw"))->mount, clock.now());
    return std::make_pair(std::move(frame->image), truth->true_j2000);
  };
  const auto a = run(3), b = run(3), c = run(4);
  EXPECT_TRUE(
      std::equal(a.first.pixels().begin(), a.first.pixels().end(), b.first.pixels().begin()));
  EXPECT_EQ(a.second.ra.rad(), b.second.ra.rad());
  EXPECT_GT(sep_arcsec(a.second, c.second), 1.0);
}

// The chips see the refracted sky: refraction R = A tan z + B tan^3 z (ERFA's eraRefco constants
// for the night's weather; the simulator converts through eraAtco13) compresses the field by
// dR/dz along the vertical and by R / tan z across it, so the chip's CD is anisotropic by
// A t^2 + 2 B t^2 + 3 B t^4 (t = tan z). The annual aberration (v/c ~ 1e-4) adds its own
// differential stretch of a few 1e-5 over a 0.4 deg lever: a 25 % tolerance.
TEST(SimulatedObservatory, ChipsSeeTheDifferentialRefraction) {
  for (double alt : {45.0, 30.0}) {
    core::VirtualClock clock(night_start());
    auto obs = make(clock);
    acquire(clock, *obs, "spec", 160.0, alt);
    auto scene = TruthAccess::camera_scene(*obs, "spec", "east", clock.now());
    ASSERT_TRUE(scene);
    ASSERT_TRUE(scene->true_pointing.cd);
    const auto& cd = *scene->true_pointing.cd;
    Eigen::Matrix2d m;
    m << cd[0], cd[1], cd[2], cd[3];
    const Eigen::Vector2d sv = Eigen::JacobiSVD<Eigen::Matrix2d>(m).singularValues();
    const core::ObservingConditions c = obs->weather_at(clock.now()).conditions();
    double a = 0, b = 0;
    eraRefco(c.pressure_hpa, c.temperature_degc, c.relative_humidity, c.wavelength_um, &a, &b);
    const double t = std::tan((90.0 - alt) * std::numbers::pi / 180.0);
    const double expected = a * t * t + 2.0 * b * t * t + 3.0 * b * t * t * t * t;
    EXPECT_NEAR(1.0 - sv(1) / sv(0), expected, 0.25 * expected) << "alt " << alt;
    // Near the plate scale (the ICRS sky is larger than the refracted one by ~R / tan z).
    const double plate_deg = obs->options().camera.model.plate_scale_arcsec_per_px() / 3600.0;
    EXPECT_NEAR(sv(0) / plate_deg, 1.0, 2e-3);
  }
}

}  // namespace
}  // namespace lvmagp::sim
