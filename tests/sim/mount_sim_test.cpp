#include "sim/mount_sim.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Dense>

#include <gtest/gtest.h>

#include "optics/siderostat.hpp"
#include "sim/truth.hpp"
#include "sim_test_util.hpp"

namespace lvmagp::sim {
namespace {

using core::Angle;
using simtest::icrs_at;
using simtest::night_start;
using simtest::secs;

double sep_arcsec(const core::SkyPosition& a, const core::SkyPosition& b) {
  return core::separation(a.ra, a.dec, b.ra, b.dec).arcsec();
}

double angle_arcsec(const optics::Vector3& a, const optics::Vector3& b) {
  return Angle::from_rad(std::atan2(a.cross(b).norm(), a.dot(b))).arcsec();
}

MountOptions ideal_options() {
  MountOptions o;
  o.blind_pointing_rms_arcmin = 0.0;
  o.blind_pointing_max_arcmin = 0.0;
  o.drift_rms_arcsec = 0.0;
  o.periodic_error_arcsec = 0.0;
  o.wind_jitter_rms_arcsec = 0.0;
  return o;
}

// Advances until the mount has settled below lvmpwi's 0.4" axis_error.
void settle(core::VirtualClock& clock, const MountSim& mount) {
  auto when = mount.settled_at(0.4);
  ASSERT_TRUE(when);
  clock.advance_to(*when + secs(0.1));
}

TEST(MountSim, DefaultsAreValid) {
  EXPECT_TRUE(MountOptions{}.validate());
}

TEST(MountSim, BadOptionsNameTheField) {
  MountOptions o;
  o.blind_pointing_max_arcmin = 1.0;  // below the rms of 4'
  auto s = o.validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("blind_pointing_max_arcmin"), std::string::npos);
}

// With every error switched off, the traced mirrors are the ideal siderostat: an independent
// check of the reflection code against optics::Siderostat (composition and field map).
TEST(MountSim, WithoutMisalignmentTruthIsTheIdealSiderostat) {
  core::VirtualClock clock(night_start());
  MountOptions o = ideal_options();
  o.settle_amplitude_arcsec = 0.0;
  auto mount = MountSim::create(o, core::lco(), clock, 7);
  ASSERT_TRUE(mount);
  const optics::Siderostat ideal(o.geometry);
  for (double az : {10.0, 95.0, 200.0, 300.0}) {
    ASSERT_TRUE(mount->goto_alt_az(Angle::from_deg(55.0), Angle::from_deg(az)));
    clock.advance_by(secs(60));
    const auto truth = TruthAccess::mount(*mount, clock.now());
    ASSERT_TRUE(truth);
    EXPECT_LT(truth->pointing_error_arcsec, 1e-6);
    const auto want = ideal.sky_to_focal_plane(truth->reported_direction, core::lco().latitude);
    const auto got = TruthAccess::mount_true_sky_to_focal_plane(*mount, clock.now());
    ASSERT_TRUE(want && got);
    EXPECT_LT((*want - *got).cwiseAbs().maxCoeff(), 1e-12) << "az " << az;
  }
}

// Issue 6: a slew lands within the configured blind-pointing error of the target, not on it.
TEST(MountSim, SlewLandsWithinTheBlindPointingError) {
  core::VirtualClock clock(night_start());
  const MountOptions o;  // 4' rms, 10' max
  auto mount = MountSim::create(o, core::lco(), clock, 11);
  ASSERT_TRUE(mount);
  std::vector<double> errors;
  for (auto [az, alt] : std::vector<std::pair<double, double>>{
           {20, 40}, {80, 60}, {150, 35}, {200, 75}, {250, 45}, {300, 30}, {340, 55}, {120, 80}}) {
    const core::SkyPosition target = icrs_at(az, alt, clock.now() + secs(30));
    ASSERT_TRUE(mount->goto_ra_dec_j2000(target));
    EXPECT_TRUE(mount->is_slewing());
    settle(clock, *mount);
    const MountStatus s = mount->status();
    EXPECT_FALSE(s.is_slewing);
    EXPECT_TRUE(s.is_tracking);
    // Reported: on the target (the mount believes it), up to the servo error left when the rms
    // drops below 0.4" per axis (its ringing peaks at sqrt(2) x 0.4" per axis).
    EXPECT_LT(sep_arcsec(s.j2000, target), 1.0);
    const auto truth = TruthAccess::mount(*mount, clock.now());
    ASSERT_TRUE(truth);
    const double err = sep_arcsec(truth->true_j2000, target);
    EXPECT_GT(err, 10.0) << "az " << az << " alt " << alt;     // not exactly on it
    EXPECT_LT(err, o.blind_pointing_max_arcmin * 60.0 + 5.0);  // + drift over the settle
    errors.push_back(err);
  }
  double sum2 = 0;
  for (double e : errors) sum2 += e * e;
  const double rms_arcmin = std::sqrt(sum2 / errors.size()) / 60.0;
  // Eight directions sample the sky-wide 4' rms: loose bounds, a factor 2 either way.
  EXPECT_GT(rms_arcmin, 2.0);
  EXPECT_LT(rms_arcmin, 8.0);
}

TEST(MountSim, BlindPointingScalesWithTheOption) {
  core::VirtualClock clock(night_start());
  MountOptions o = ideal_options();
  o.blind_pointing_rms_arcmin = 1.0;
  o.blind_pointing_max_arcmin = 2.0;
  auto mount = MountSim::create(o, core::lco(), clock, 11);
  ASSERT_TRUE(mount);
  double worst = 0;
  for (double az = 0; az < 360; az += 45) {
    ASSERT_TRUE(mount->goto_alt_az(Angle::from_deg(50), Angle::from_deg(az)));
    clock.advance_by(secs(60));
    worst = std::max(worst, TruthAccess::mount(*mount, clock.now())->pointing_error_arcsec);
  }
  EXPECT_GT(worst, 20.0);
  EXPECT_LT(worst, 2.0 * 60.0 + 1e-6);
}

// The default mount (4' rms blind misalignment) without drift, periodic error or wind: what
// is left of the pointing error is the misalignment's.
MountOptions misalignment_only() {
  MountOptions o;
  o.drift_rms_arcsec = 0.0;
  o.periodic_error_arcsec = 0.0;
  o.wind_jitter_rms_arcsec = 0.0;
  return o;
}

// Targets spread over the reachable sky at `when` (golden-angle spiral in azimuth, altitudes
// 30-80 deg), `n` of them, starting at `phase`.
std::vector<std::pair<double, double>> spread_altaz(int n, double phase) {
  std::vector<std::pair<double, double>> out;
  for (int i = 0; i < n; ++i) {
    const double az = std::fmod(phase + 137.508 * i, 360.0);
    const double alt = 30.0 + 50.0 * std::fmod(0.618034 * (i + 1) + phase / 360.0, 1.0);
    out.emplace_back(az, alt);
  }
  return out;
}

// Goes to each target, settles and returns the true pointing error, arcsec; with `add`, each
// pointing is also added to the model with its true place (what a plate solve would measure).
std::vector<double> visit(core::VirtualClock& clock, MountSim& mount,
                          const std::vector<std::pair<double, double>>& targets, bool add) {
  std::vector<double> errors;
  for (auto [az, alt] : targets) {
    const core::SkyPosition target = icrs_at(az, alt, clock.now() + secs(30));
    if (!mount.goto_ra_dec_j2000(target)) continue;  // beyond an axis limit
    auto when = mount.settled_at(0.4);
    if (!when) continue;
    clock.advance_to(*when + secs(0.1));
    const auto truth = TruthAccess::mount(mount, clock.now());
    if (!truth) continue;
    errors.push_back(sep_arcsec(truth->true_j2000, target));
    if (add) {
      EXPECT_TRUE(mount.model_add_point(truth->true_j2000));
    }
  }
  return errors;
}

double rms_of(const std::vector<double>& v) {
  double s = 0;
  for (double e : v) s += e * e;
  return v.empty() ? 0.0 : std::sqrt(s / v.size());
}

// The mount keeps its model as PWI4 does: 30 points with their true places (the hidden
// misalignment: polar axis, collimation, mirror tilts and flexure, 4' rms blind) give a model that
// puts 20 fresh targets within a few arcsec; fewer points than a fit needs keep the previous
// model; deleting or clearing the points takes it away. No drift, so the error is the model's.
TEST(MountSim, ItsPointingModelPutsFreshTargetsWithinArcseconds) {
  core::VirtualClock clock(night_start());
  MountOptions o = misalignment_only();  // 4' rms blind pointing
  auto mount = MountSim::create(o, core::lco(), clock, 23);
  ASSERT_TRUE(mount);
  const auto blind = visit(clock, *mount, spread_altaz(30, 0.0), true);
  ASSERT_GE(blind.size(), 25u);
  EXPECT_GT(rms_of(blind), 60.0);
  ASSERT_TRUE(mount->model_fit()) << mount->model_error();
  const MountStatus st = mount->status();
  EXPECT_EQ(st.model_points_total, static_cast<int>(blind.size()));
  EXPECT_GT(st.model_rms_arcsec, 0.0);
  EXPECT_LT(st.model_rms_arcsec, 10.0) << mount->model_fit()->terms.brief();
  const auto modelled = visit(clock, *mount, spread_altaz(20, 71.0), false);
  ASSERT_GE(modelled.size(), 15u);
  EXPECT_LT(rms_of(modelled), 10.0) << mount->model_fit()->terms.brief();
  // The reported position is still the target's: the model moves the motors, not the report.
  EXPECT_LT(sep_arcsec(mount->status().j2000, *mount->status().target_j2000), 1.0);

  // Disable all but three points: the fit fails (it needs four), the model stays as it was.
  std::vector<int> all_but_three;
  for (int i = 3; i < st.model_points_total; ++i) all_but_three.push_back(i);
  ASSERT_TRUE(mount->model_set_enabled(all_but_three, false));
  EXPECT_NE(mount->model_error().find("at least 4"), std::string::npos) << mount->model_error();
  ASSERT_TRUE(mount->model_fit());
  EXPECT_LT(rms_of(visit(clock, *mount, spread_altaz(5, 200.0), false)), 10.0);
  EXPECT_FALSE(mount->model_delete_points({0, 99}));  // no point 99: nothing changes
  EXPECT_EQ(mount->status().model_points_total, st.model_points_total);
  mount->model_clear();
  EXPECT_FALSE(mount->model_fit());
  EXPECT_EQ(mount->status().model_points_total, 0);
  EXPECT_GT(rms_of(visit(clock, *mount, spread_altaz(8, 10.0), false)), 60.0);
}

// The optical axis tilts 3"/degC with the bench: points taken while the bench cools from 14 to
// 8 degC (the mount's sensor reads it) give a model whose thermal pair is in use, and fresh
// targets at 5 degC land within arcseconds; the same mount's points all at 14 degC leave the
// pair out and miss at 5 degC by what the tilt moved (~30" from 14 degC).
TEST(MountSim, ItsModelFollowsTheThermalTiltOfTheTelescope) {
  auto run = [](bool cooling) {
    core::VirtualClock clock(night_start());
    MountOptions o = misalignment_only();
    o.thermal_tilt_arcsec_per_degc = 3.0;
    auto mount = MountSim::create(o, core::lco(), clock, 29);
    EXPECT_TRUE(mount);
    double bench = 14.0;
    mount->set_temperature_source([&bench](core::TimePoint) { return bench; });
    const auto targets = spread_altaz(30, 0.0);
    for (std::size_t i = 0; i < targets.size(); ++i) {
      if (cooling) bench = 14.0 - 6.0 * static_cast<double>(i) / (targets.size() - 1);
      visit(clock, *mount, {targets[i]}, true);
    }
    EXPECT_TRUE(mount->model_fit()) << mount->model_error();
    bench = 5.0;
    const auto errors = visit(clock, *mount, spread_altaz(20, 71.0), false);
    EXPECT_GE(errors.size(), 15u);
    const auto& report = mount->model_fit()->report;
    return std::tuple{rms_of(errors), report[16].used && report[17].used,
                      mount->model_fit()->terms.brief()};
  };
  const auto [cooled_rms, cooled_thermal, cooled_terms] = run(true);
  EXPECT_TRUE(cooled_thermal) << cooled_terms;
  EXPECT_LT(cooled_rms, 10.0) << cooled_terms;
  const auto [warm_rms, warm_thermal, warm_terms] = run(false);
  EXPECT_FALSE(warm_thermal) << warm_terms;
  EXPECT_GT(warm_rms, 15.0) << warm_terms;
}

// modelSave on one night, modelLoad into a fresh mount of the same telescope (same hidden
// misalignment) the next: the same points and fit, fresh targets within arcseconds without a new
// point. A file that is missing or not a model fails naming the file (and the line) and the model
// in use stays.
TEST(MountSim, ASavedModelLoadedTheNextNightPointsAsWell) {
  core::VirtualClock clock(night_start());
  MountOptions o = misalignment_only();
  auto first = MountSim::create(o, core::lco(), clock, 23);
  ASSERT_TRUE(first);
  visit(clock, *first, spread_altaz(30, 0.0), true);
  ASSERT_TRUE(first->model_fit()) << first->model_error();
  ASSERT_TRUE(first->model_set_enabled({0}, false));  // a disabled point is kept as disabled
  const auto dir = std::filesystem::temp_directory_path() / "lvmagp-mount-model-test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "sci.model").string();
  ASSERT_TRUE(first->model_save(path));
  EXPECT_EQ(first->status().model_filename, path);

  clock.advance_by(secs(86400.0));
  auto next = MountSim::create(o, core::lco(), clock, 23);
  ASSERT_TRUE(next);
  EXPECT_GT(rms_of(visit(clock, *next, spread_altaz(6, 33.0), false)), 60.0);
  ASSERT_TRUE(next->model_load(path));
  const MountStatus a = first->status(), b = next->status();
  EXPECT_EQ(b.model_filename, path);
  EXPECT_EQ(b.model_points_total, a.model_points_total);
  EXPECT_EQ(b.model_points_enabled, a.model_points_total - 1);
  EXPECT_NEAR(b.model_rms_arcsec, a.model_rms_arcsec, 1e-6);  // axes stored in degrees
  const auto modelled = visit(clock, *next, spread_altaz(20, 71.0), false);
  ASSERT_GE(modelled.size(), 15u);
  EXPECT_LT(rms_of(modelled), 10.0) << next->model_fit()->terms.brief();

  auto expect_refused = [&](const std::string& file, core::ErrorCode code, const char* names) {
    auto s = next->model_load(file);
    ASSERT_FALSE(s) << file;
    EXPECT_EQ(s.error().code, code) << s.error().message;
    EXPECT_NE(s.error().message.find(names), std::string::npos) << s.error().message;
    EXPECT_EQ(next->status().model_points_total, a.model_points_total);
    EXPECT_EQ(next->status().model_filename, path);
    EXPECT_TRUE(next->model_fit());
  };
  expect_refused((dir / "missing.model").string(), core::ErrorCode::kNotFound, "missing.model");
  const std::string text = [&] {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  const std::string bad_header = (dir / "header.model").string();
  std::ofstream(bad_header) << "ra dec\n" << text.substr(text.find('\n') + 1);
  expect_refused(bad_header, core::ErrorCode::kParse, "line 1");
  // The second point's line loses its last column.
  std::string cut = text;
  const std::size_t line3 = cut.find('\n', cut.find('\n', cut.find('\n') + 1) + 1);
  cut.erase(cut.rfind(' ', line3), line3 - cut.rfind(' ', line3));
  const std::string bad_line = (dir / "line.model").string();
  std::ofstream(bad_line) << cut;
  expect_refused(bad_line, core::ErrorCode::kParse, "line 3");
  EXPECT_FALSE(next->model_save((dir / "no-such-dir" / "x.model").string()));
  std::filesystem::remove_all(dir);
}

// A slew respects the velocity limit: a 60 deg move at 5 deg/s takes >= 12 s + accel time.
TEST(MountSim, SlewTakesTimeAndSettles) {
  core::VirtualClock clock(night_start());
  const MountOptions o = ideal_options();
  auto mount = MountSim::create(o, core::lco(), clock, 3);
  ASSERT_TRUE(mount);
  const Angle before = mount->status().axis0.position;
  ASSERT_TRUE(mount->goto_alt_az(Angle::from_deg(30.0), Angle::from_deg(90.0)));
  const auto end = mount->motion_end();
  ASSERT_TRUE(end);
  const double duration = seconds_between(clock.now(), *end);
  const auto target_axes =
      optics::Siderostat(o.geometry)
          .axes_for(optics::direction_from_altaz(Angle::from_deg(90), Angle::from_deg(30)));
  const double d0 = std::abs((target_axes->axis0 - before).deg());
  // Trapezoid: d / vmax + vmax / amax when the cruise is reached.
  EXPECT_NEAR(duration,
              d0 / o.max_velocity_deg_per_s + o.max_velocity_deg_per_s / o.acceleration_deg_per_s2,
              1e-6);
  clock.advance_by(secs(duration / 2));
  const MountStatus mid = mount->status();
  EXPECT_TRUE(mid.is_slewing);
  EXPECT_NEAR((mid.axis0.position - before).deg(), d0 / 2, 1e-6);  // symmetric profile
  clock.advance_to(*end);
  const MountStatus at_end = mount->status();
  EXPECT_FALSE(at_end.is_slewing);
  EXPECT_GT(at_end.axis0.rms_error_arcsec, 0.4);  // just arrived: ringing
  const auto settled = mount->settled_at(0.4);
  ASSERT_TRUE(settled);
  // rms = A e^{-t/tau} / sqrt(2) + floor  ->  t = tau ln(A / sqrt(2) / (0.4 - floor)).
  const double want =
      o.settle_time_constant_s *
      std::log(o.settle_amplitude_arcsec / std::sqrt(2.0) / (0.4 - o.servo_floor_rms_arcsec));
  EXPECT_NEAR(seconds_between(*end, *settled), want, 1e-6);
  clock.advance_to(*settled + secs(0.01));
  EXPECT_LT(mount->status().axis0.rms_error_arcsec, 0.4);
}

// Issue 6: bad input fails with a clear error and leaves the state unchanged.
TEST(MountSim, BadInputIsRefusedAndNothingMoves) {
  core::VirtualClock clock(night_start());
  auto mount = MountSim::create(MountOptions{}, core::lco(), clock, 5);
  ASSERT_TRUE(mount);
  ASSERT_TRUE(mount->goto_ra_dec_j2000(icrs_at(100, 60, clock.now())));
  settle(clock, *mount);
  const MountStatus before = mount->status();

  auto dec = mount->goto_ra_dec_j2000({Angle::from_deg(10), Angle::from_deg(95)});
  ASSERT_FALSE(dec);
  EXPECT_EQ(dec.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_NE(dec.error().message.find("Dec"), std::string::npos);

  auto low = mount->goto_ra_dec_j2000(icrs_at(200, 10, clock.now()));
  ASSERT_FALSE(low);
  EXPECT_EQ(low.error().code, core::ErrorCode::kOutOfRange);
  EXPECT_NE(low.error().message.find("below the 20 deg limit"), std::string::npos);

  auto low_altaz = mount->goto_alt_az(Angle::from_deg(-70), Angle::from_deg(90));
  ASSERT_FALSE(low_altaz);
  EXPECT_EQ(low_altaz.error().code, core::ErrorCode::kOutOfRange);
  EXPECT_NE(low_altaz.error().message.find("below the -65 deg limit"), std::string::npos)
      << low_altaz.error().message;

  auto nan = mount->offset_add_arcsec(std::nan(""), 0, 0, 0);
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, core::ErrorCode::kInvalidArgument);

  const MountStatus after = mount->status();
  EXPECT_FALSE(after.is_slewing);
  EXPECT_TRUE(after.is_tracking);
  EXPECT_EQ(after.axis0.position, before.axis0.position);
  EXPECT_EQ(after.axis1.position, before.axis1.position);
  EXPECT_EQ(sep_arcsec(*after.target_j2000, *before.target_j2000), 0.0);

  ASSERT_TRUE(mount->set_connected(false));
  auto off = mount->goto_ra_dec_j2000(icrs_at(100, 60, clock.now()));
  ASSERT_FALSE(off);
  EXPECT_EQ(off.error().code, core::ErrorCode::kUnavailable);
  EXPECT_NE(off.error().message.find("not connected"), std::string::npos);
}

// lvmgort's named positions (etc/lvmgort.yml telescopes.named_positions): park, zenith, the
// calibration screen and the selfie positions, two of them below the horizon, all reachable.
TEST(MountSim, ReachesLvmgortsNamedPositions) {
  struct Position {
    const char* name;
    double alt_deg, az_deg;
  };
  const std::vector<Position> positions = {{"park", -60.0, 90.0},
                                           {"zenith", 90.0, 0.0},
                                           {"calibration sci", 70.804, 130.183},
                                           {"calibration skye", 31.903, 263.417},
                                           {"calibration skyw", 42.311, 101.327},
                                           {"calibration spec", 56.414, 252.558},
                                           {"selfie sci/skye", -16.4, 272.0},
                                           {"selfie skyw/spec", 16.17, 91.5}};
  core::VirtualClock clock(night_start());
  auto mount = MountSim::create(ideal_options(), core::lco(), clock, 5);
  ASSERT_TRUE(mount);
  for (const Position& p : positions) {
    auto s = mount->goto_alt_az(Angle::from_deg(p.alt_deg), Angle::from_deg(p.az_deg));
    ASSERT_TRUE(s) << p.name << ": " << s.error().message;
    settle(clock, *mount);
    const MountStatus st = mount->status();
    // Without misalignment the report is the commanded place to the servo floor.
    EXPECT_NEAR(st.altitude.deg(), p.alt_deg, 1e-3) << p.name;
    if (p.alt_deg < 89.0) {
      EXPECT_NEAR((st.azimuth - Angle::from_deg(p.az_deg)).wrap_pm180().deg(), 0.0, 1e-3) << p.name;
    }
    EXPECT_FALSE(st.is_tracking) << p.name;
  }
}

// Issue 6 / paper Sec. 5.3: an unguided 7-minute track drifts by the configured rms.
TEST(MountSim, UnguidedTrackDriftsByTheConfiguredAmount) {
  for (double want : {34.0, 60.0}) {
    core::VirtualClock clock(night_start());
    MountOptions o;
    o.drift_rms_arcsec = want;
    auto mount = MountSim::create(o, core::lco(), clock, 21);
    ASSERT_TRUE(mount);
    ASSERT_TRUE(mount->goto_ra_dec_j2000(icrs_at(60, 55, clock.now())));
    settle(clock, *mount);
    const auto start = TruthAccess::mount(*mount, clock.now());
    ASSERT_TRUE(start);
    double sum2 = 0;
    int n = 0;
    for (int i = 1; i <= 84; ++i) {  // every 5 s for 420 s
      clock.advance_by(secs(5));
      const auto t = TruthAccess::mount(*mount, clock.now());
      ASSERT_TRUE(t);
      const double d = sep_arcsec(t->true_j2000, start->true_j2000);
      sum2 += d * d;
      ++n;
    }
    const double rms = std::sqrt(sum2 / n);
    // The periodic error's phase and the misalignment's change along the track (next test:
    // a few ") make it differ from the nominal: 20 % allowed.
    EXPECT_NEAR(rms, want, 0.2 * want) << "configured " << want;
  }
}

// With drift, periodic error and wind off, what is left is the misalignment's change along the
// track: the pointing error is a smooth function of the axis angles (arcmin over radians).
TEST(MountSim, MisalignmentAloneDriftsByAFewArcsec) {
  core::VirtualClock clock(night_start());
  MountOptions o = misalignment_only();
  auto mount = MountSim::create(o, core::lco(), clock, 21);
  ASSERT_TRUE(mount);
  ASSERT_TRUE(mount->goto_ra_dec_j2000(icrs_at(60, 55, clock.now())));
  settle(clock, *mount);
  const auto start = TruthAccess::mount(*mount, clock.now());
  clock.advance_by(secs(420));
  const auto end = TruthAccess::mount(*mount, clock.now());
  const double moved = sep_arcsec(end->true_j2000, start->true_j2000);
  EXPECT_GT(moved, 0.05);
  EXPECT_LT(moved, 15.0);
}

TEST(MountSim, OffsetsMoveThePointing) {
  core::VirtualClock clock(night_start());
  auto mount = MountSim::create(ideal_options(), core::lco(), clock, 5);
  ASSERT_TRUE(mount);
  ASSERT_TRUE(mount->goto_ra_dec_j2000(icrs_at(100, 60, clock.now())));
  settle(clock, *mount);
  const auto before = TruthAccess::mount(*mount, clock.now());
  ASSERT_TRUE(mount->offset_add_arcsec(0.0, 60.0, 0.0, 0.0));
  settle(clock, *mount);
  const auto after = TruthAccess::mount(*mount, clock.now());
  // Dec offset of 60": true Dec grows by 60" (the sky moved on for the settle; RA tracks).
  // Tolerance: the servo error left at settling (< 0.4" rms per axis) at both ends.
  EXPECT_NEAR((after->true_j2000.dec - before->true_j2000.dec).arcsec(), 60.0, 1.2);
  EXPECT_NEAR(mount->status().offset_dec_arcsec, 60.0, 1e-12);
  // On a fixed alt/az, an axis1 offset moves the beam by the offset itself.
  ASSERT_TRUE(mount->goto_alt_az(Angle::from_deg(50), Angle::from_deg(120)));
  clock.advance_by(secs(120));
  const auto a = TruthAccess::mount(*mount, clock.now());
  ASSERT_TRUE(mount->offset_add_arcsec(0.0, 0.0, 0.0, 30.0));
  settle(clock, *mount);
  const auto b = TruthAccess::mount(*mount, clock.now());
  EXPECT_NEAR(angle_arcsec(a->true_direction, b->true_direction), 30.0, 0.6);
}

TEST(MountSim, PointingCorrectionMovesTheTrueBeamNotTheReport) {
  core::VirtualClock clock(night_start());
  auto mount = MountSim::create(ideal_options(), core::lco(), clock, 5);
  ASSERT_TRUE(mount);
  ASSERT_TRUE(mount->goto_alt_az(Angle::from_deg(50), Angle::from_deg(120)));
  clock.advance_by(secs(60));
  const auto before = TruthAccess::mount(*mount, clock.now());
  mount->set_pointing_correction([](const optics::SiderostatAxes& a) {
    return optics::SiderostatAxes{a.axis0, a.axis1 + Angle::from_arcsec(90.0)};
  });
  const auto after = TruthAccess::mount(*mount, clock.now());
  EXPECT_NEAR(angle_arcsec(before->true_direction, after->true_direction), 90.0, 1e-6);
  EXPECT_LT(angle_arcsec(before->reported_direction, after->reported_direction), 1e-9);
}

TEST(MountSim, StopParkAndHome) {
  core::VirtualClock clock(night_start());
  const MountOptions o = ideal_options();
  auto mount = MountSim::create(o, core::lco(), clock, 5);
  ASSERT_TRUE(mount);
  ASSERT_TRUE(mount->park());
  clock.advance_by(secs(2));
  ASSERT_TRUE(mount->is_slewing());
  ASSERT_TRUE(mount->stop());
  EXPECT_FALSE(mount->status().is_slewing);
  clock.advance_by(secs(30));  // the servo error of the sudden stop decays
  const MountStatus stopped = mount->status();
  clock.advance_by(secs(30));
  EXPECT_NEAR(mount->status().axis0.position.arcsec(), stopped.axis0.position.arcsec(), 1e-3);
  ASSERT_TRUE(mount->park());
  clock.advance_by(secs(120));
  EXPECT_NEAR(mount->status().altitude.deg(), o.park_altitude_deg, 1e-6);
  EXPECT_NEAR(mount->status().azimuth.deg(), o.park_azimuth_deg, 1e-6);
  ASSERT_TRUE(mount->find_home());
  clock.advance_by(secs(120));
  EXPECT_NEAR(mount->status().axis0.position.deg(), o.home_axis0_deg, 1e-9);
  EXPECT_NEAR(mount->status().axis1.position.deg(), o.home_axis1_deg, 1e-9);
  EXPECT_NEAR(mount->status().altitude.deg(), 90.0, 1e-6);
}

TEST(MountSim, DeterministicForASeed) {
  auto run = [](std::uint64_t seed) {
    core::VirtualClock clock(night_start());
    auto mount = MountSim::create(MountOptions{}, core::lco(), clock, seed);
    EXPECT_TRUE(mount->goto_ra_dec_j2000(icrs_at(230, 50, clock.now())));
    clock.advance_by(secs(200));
    return TruthAccess::mount(*mount, clock.now())->true_j2000;
  };
  const auto a = run(4), b = run(4), c = run(5);
  EXPECT_EQ(a.ra.rad(), b.ra.rad());
  EXPECT_EQ(a.dec.rad(), b.dec.rad());
  EXPECT_GT(sep_arcsec(a, c), 1.0);
}

}  // namespace
}  // namespace lvmagp::sim
