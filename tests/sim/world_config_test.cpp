// The `sim:` section of the observatory YAML (sim/world_config.hpp): the preset first, then the
// file's keys over it; errors name file, line and key path; docs/simulation.md lists every key.
#include "sim/world_config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/config.hpp"

namespace lvmagp::sim {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

template <class T>
std::string error_of(const core::Result<T>& r) {
  return r ? std::string("<no error>") : r.error().message;
}

SimulatedObservatoryOptions lco() {
  auto p = world_preset("lco");
  EXPECT_TRUE(p);
  return *p;
}

// The fields the lco preset changes (sim/observatory.cpp world_preset) and the one the YAML
// below overrides, with a tolerance of zero: they are copied, not computed.
void expect_same_world(const SimulatedObservatoryOptions& got,
                       const SimulatedObservatoryOptions& want) {
  EXPECT_EQ(got.world, want.world);
  EXPECT_EQ(got.seed, want.seed);
  const FocalPlaneErrorOptions &g = got.focal_plane, &w = want.focal_plane;
  EXPECT_EQ(g.camera_offset_max_arcsec, w.camera_offset_max_arcsec);
  EXPECT_EQ(g.camera_rotation_max_deg, w.camera_rotation_max_deg);
  EXPECT_EQ(g.ifu_offset_max_arcsec, w.ifu_offset_max_arcsec);
  EXPECT_EQ(g.plate_scale_error_max, w.plate_scale_error_max);
  EXPECT_EQ(g.distortion_corner_px, w.distortion_corner_px);
  EXPECT_EQ(g.flexure_arcsec_per_sin_alt, w.flexure_arcsec_per_sin_alt);
  EXPECT_EQ(g.flexure_arcsec_per_degc, w.flexure_arcsec_per_degc);
  EXPECT_EQ(got.kmirror.derotate_true_field, want.kmirror.derotate_true_field);
  EXPECT_EQ(got.kmirror.gear_ratio_error_sigma, want.kmirror.gear_ratio_error_sigma);
  EXPECT_EQ(got.mount.random_walk_arcsec_per_sqrt_s, want.mount.random_walk_arcsec_per_sqrt_s);
  EXPECT_EQ(got.mount.gust_rate_per_hour, want.mount.gust_rate_per_hour);
  EXPECT_EQ(got.mount.gust_amplitude_arcsec, want.mount.gust_amplitude_arcsec);
  EXPECT_EQ(got.mount.gust_duration_s, want.mount.gust_duration_s);
  EXPECT_EQ(got.mount.offset_scale_error_max, want.mount.offset_scale_error_max);
  EXPECT_EQ(got.mount.offset_backlash_arcsec, want.mount.offset_backlash_arcsec);
  EXPECT_EQ(got.mount.encoder_step_arcsec, want.mount.encoder_step_arcsec);
  EXPECT_EQ(got.mount.drift_rms_arcsec, want.mount.drift_rms_arcsec);
  EXPECT_EQ(got.atmosphere.seeing_fast_log_sigma, want.atmosphere.seeing_fast_log_sigma);
  EXPECT_EQ(got.atmosphere.cloud_fraction, want.atmosphere.cloud_fraction);
  EXPECT_EQ(got.atmosphere.seeing_median_arcsec, want.atmosphere.seeing_median_arcsec);
  EXPECT_EQ(got.focuser.best_focus_dt, want.focuser.best_focus_dt);
  EXPECT_EQ(got.camera.model.read_noise_e, want.camera.model.read_noise_e);
  EXPECT_EQ(got.sky_mag_per_arcsec2, want.sky_mag_per_arcsec2);
}

TEST(WorldConfig, ThePresetFirstThenTheFilesKeys) {
  auto o = world_from_yaml("sim: {world: lco, mount: {gust_rate_per_hour: 5}}\n", "w.yaml");
  ASSERT_TRUE(o) << o.error().message;
  SimulatedObservatoryOptions want = lco();
  ASSERT_NE(want.mount.gust_rate_per_hour, 5.0);
  want.mount.gust_rate_per_hour = 5.0;
  expect_same_world(*o, want);
}

TEST(WorldConfig, AFileWithoutSimIsTheIdealWorld) {
  const SimulatedObservatoryOptions ideal;
  for (const char* text : {"", "site: lco\n", "sim:\n", "sim: {}\n", "sim: {world: ideal}\n"}) {
    SCOPED_TRACE(text);
    auto o = world_from_yaml(text, "ideal.yaml");
    ASSERT_TRUE(o) << o.error().message;
    expect_same_world(*o, ideal);
  }
  auto etc = world_from_file(std::string(LVMAGP_SOURCE_DIR) + "/etc/lvm.yaml");
  ASSERT_TRUE(etc) << etc.error().message;
  expect_same_world(*etc, ideal);
}

TEST(WorldConfig, TheWorldArgumentReplacesTheFilesPresetButNotItsKeys) {
  const std::string text = "sim:\n  world: lco\n  mount:\n    gust_rate_per_hour: 5\n";
  auto o = world_from_yaml(text, "w.yaml", "ideal");
  ASSERT_TRUE(o) << o.error().message;
  SimulatedObservatoryOptions want;
  want.mount.gust_rate_per_hour = 5.0;
  expect_same_world(*o, want);
  // Without a `world:` in the file, the argument is the preset.
  o = world_from_yaml("sim: {focal_plane: {ifu_offset_max_arcsec: 1}}\n", "w.yaml", "lco");
  ASSERT_TRUE(o) << o.error().message;
  want = lco();
  want.focal_plane.ifu_offset_max_arcsec = 1.0;
  expect_same_world(*o, want);
  EXPECT_THAT(error_of(world_from_yaml("", "w.yaml", "mars")),
              HasSubstr("unknown world 'mars' (known: ideal, lco)"));
}

TEST(WorldConfig, EverySectionAndTheTopLevelScalarsAreRead) {
  auto o = world_from_yaml(
      "sim:\n"
      "  extinction_mag_per_airmass: 0.2\n"
      "  seeing_airmass_exponent: 0.5\n"
      "  sky_mag_per_arcsec2: 20.5\n"
      "  mount: {start_enabled: false, blind_pointing_rms_arcmin: 2}\n"
      "  kmirror: {derotate_true_field: false, segment_min_num: 4}\n"
      "  focuser: {reference_temperature_degc: 8}\n"
      "  fiber_selector: {initial_position: P2-3}\n"
      "  atmosphere: {seeing_fast_correlation_time_s: 2}\n"
      "  weather: {pressure_hpa: 770}\n"
      "  camera: {noiseless: true, model: {read_noise_e: 3, width_px: 800}}\n"
      "  focal_plane: {flexure_arcsec_per_degc: -0.2}\n",
      "all.yaml");
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_EQ(o->world, "ideal");
  EXPECT_EQ(o->extinction_mag_per_airmass, 0.2);
  EXPECT_EQ(o->seeing_airmass_exponent, 0.5);
  EXPECT_EQ(o->sky_mag_per_arcsec2, 20.5);
  EXPECT_FALSE(o->mount.start_enabled);
  EXPECT_EQ(o->mount.blind_pointing_rms_arcmin, 2.0);
  EXPECT_FALSE(o->kmirror.derotate_true_field);
  EXPECT_EQ(o->kmirror.segment_min_num, 4);
  EXPECT_EQ(o->focuser.reference_temperature_degc, 8.0);
  EXPECT_EQ(o->fiber_selector.initial_position, "P2-3");
  EXPECT_EQ(o->atmosphere.seeing_fast_correlation_time_s, 2.0);
  EXPECT_EQ(o->weather.pressure_hpa, 770.0);
  EXPECT_TRUE(o->camera.noiseless);
  EXPECT_EQ(o->camera.model.read_noise_e, 3.0);
  EXPECT_EQ(o->camera.model.width_px, 800);
  EXPECT_EQ(o->focal_plane.flexure_arcsec_per_degc, -0.2);
}

TEST(WorldConfig, AnUnknownKeyNamesFileLineAndKeyPath) {
  auto o = world_from_yaml("site: lco\nsim:\n  world: lco\n  mount:\n    gust_rat: 5\n", "w.yaml");
  ASSERT_FALSE(o);
  EXPECT_EQ(o.error().code, core::ErrorCode::kParse);
  EXPECT_THAT(o.error().message,
              StartsWith("w.yaml:5: sim.mount.gust_rat: unknown key (known keys: "));
  EXPECT_THAT(o.error().message, HasSubstr("gust_rate_per_hour"));
  EXPECT_THAT(error_of(world_from_yaml("sim:\n  seed: 3\n", "w.yaml")),
              StartsWith("w.yaml:2: sim.seed: unknown key"));  // --seed, not the file
  EXPECT_THAT(error_of(world_from_yaml("sim:\n  world: mars\n", "w.yaml")),
              StartsWith("w.yaml:2: sim.world: unknown world 'mars' (known: ideal, lco)"));
  EXPECT_THAT(error_of(world_from_yaml("sim: lco\n", "w.yaml")),
              StartsWith("w.yaml:1: sim: expected a map"));
}

TEST(WorldConfig, AWrongTypeNamesTheKey) {
  auto o = world_from_yaml("sim:\n  kmirror:\n    derotate_true_field: yes\n", "w.yaml");
  ASSERT_FALSE(o);
  EXPECT_EQ(o.error().code, core::ErrorCode::kParse);
  EXPECT_THAT(o.error().message, StartsWith("w.yaml:3: sim.kmirror.derotate_true_field: "));
  EXPECT_THAT(error_of(world_from_yaml("sim:\n  camera:\n    model:\n      width_px: 2.5\n", "w")),
              StartsWith("w:4: sim.camera.model.width_px: "));
}

TEST(WorldConfig, AValueValidateRejectsNamesFileLineAndKey) {
  auto o = world_from_yaml("sim:\n  world: lco\n  mount:\n    gust_rate_per_hour: -5\n", "w.yaml");
  ASSERT_FALSE(o);
  EXPECT_EQ(o.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_THAT(o.error().message, StartsWith("w.yaml:4: sim.mount.gust_rate_per_hour: "));
  EXPECT_THAT(o.error().message, HasSubstr("-5"));

  // 500 px at the far corner folds the frame (sim/world.cpp: |d| <= 50 px).
  o = world_from_yaml("sim:\n  focal_plane:\n    distortion_corner_px: 500\n", "w.yaml");
  ASSERT_FALSE(o);
  EXPECT_THAT(o.error().message, StartsWith("w.yaml:3: sim.focal_plane.distortion_corner_px: "));
  EXPECT_THAT(o.error().message, HasSubstr("folds"));

  // The same key name in two sections: the error is placed in the section that broke the rule.
  o = world_from_yaml(
      "sim:\n  focuser:\n    move_overhead_s: 1\n  kmirror:\n    move_overhead_s: -1\n", "w.yaml");
  EXPECT_THAT(error_of(o), StartsWith("w.yaml:5: sim.kmirror.move_overhead_s: "));
  EXPECT_THAT(error_of(world_from_yaml("sim:\n  camera: {model: {width_px: 0}}\n", "w.yaml")),
              StartsWith("w.yaml:2: sim.camera.model.width_px: "));
  EXPECT_THAT(error_of(world_from_yaml("sim:\n  sky_mag_per_arcsec2: 21\n"
                                       "  extinction_mag_per_airmass: -1\n",
                                       "w.yaml")),
              StartsWith("w.yaml:3: sim.extinction_mag_per_airmass: "));
  // A rule about a value the file did not set: placed at the section.
  EXPECT_THAT(error_of(world_from_yaml("sim:\n  kmirror:\n    min_deg: 100\n", "w.yaml")),
              StartsWith("w.yaml:3: sim.kmirror: "));
}

TEST(WorldConfig, FilesThatCannotBeReadAreNotFound) {
  auto o = world_from_file("/nonexistent/lvm.yaml");
  ASSERT_FALSE(o);
  EXPECT_EQ(o.error().code, core::ErrorCode::kNotFound);
}

TEST(WorldConfig, TheObservatoryParserAcceptsTheSameFile) {
  const std::string text =
      "site: lco\nsim:\n  world: lco\n  mount: {gust_rate_per_hour: 5}\n  anything: [1, 2]\n";
  auto config = core::parse_observatory_config(text, "w.yaml");
  ASSERT_TRUE(config) << config.error().message;
  EXPECT_EQ(*config, core::default_observatory_config());
  // The simulator is strict where core is not.
  EXPECT_THAT(error_of(world_from_yaml(text, "w.yaml")), StartsWith("w.yaml:5: sim.anything: "));
}

// The known keys of one section, from the unknown-key error its decoder gives.
std::vector<std::string> known_keys(const std::string& section_yaml) {
  auto o = world_from_yaml(section_yaml, "keys.yaml");
  const std::string m = error_of(o);
  const std::string marker = "(known keys: ";
  const std::size_t at = m.find(marker);
  EXPECT_NE(at, std::string::npos) << m;
  std::vector<std::string> keys;
  if (at == std::string::npos) return keys;
  std::stringstream list(m.substr(at + marker.size(), m.rfind(')') - at - marker.size()));
  for (std::string k; std::getline(list, k, ',');)
    keys.push_back(k.substr(k.find_first_not_of(' ')));
  return keys;
}

TEST(WorldConfig, DocsSimulationMdListsEveryKey) {
  std::ifstream in(std::string(LVMAGP_SOURCE_DIR) + "/docs/simulation.md");
  ASSERT_TRUE(in);
  std::stringstream doc;
  doc << in.rdbuf();
  const std::string text = doc.str();
  std::size_t count = 0;
  for (const char* yaml :
       {"sim: {zzz: 1}", "sim: {mount: {zzz: 1}}", "sim: {kmirror: {zzz: 1}}",
        "sim: {focuser: {zzz: 1}}", "sim: {fiber_selector: {zzz: 1}}",
        "sim: {atmosphere: {zzz: 1}}", "sim: {weather: {zzz: 1}}", "sim: {camera: {zzz: 1}}",
        "sim: {camera: {model: {zzz: 1}}}", "sim: {focal_plane: {zzz: 1}}"}) {
    SCOPED_TRACE(yaml);
    for (const std::string& key : known_keys(yaml)) {
      ++count;
      EXPECT_NE(text.find("| `" + key + "` |"), std::string::npos)
          << "docs/simulation.md has no table row for `" << key << "`";
    }
  }
  EXPECT_GT(count, 100u);
}

}  // namespace
}  // namespace lvmagp::sim
