#include "core/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

namespace lvmagp::core {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::string kEtcLvm = std::string(LVMAGP_SOURCE_DIR) + "/etc/lvm.yaml";

// The error message of a failed Result, or a marker if it did not fail.
template <class T>
std::string error_of(const Result<T>& r) {
  return r ? std::string("<no error>") : r.error().message;
}

// ---------------------------------------------------------------------------------------------
// ObservatoryConfig

TEST(ObservatoryConfig, DefaultsAreValidAndAreLvm) {
  const ObservatoryConfig c = default_observatory_config();
  ASSERT_TRUE(c.validate()) << c.validate().error().message;

  // DESIGN.md "The observatory we model" and reference/lvm-software.md §6.
  EXPECT_EQ(c.site.name, "lco");
  EXPECT_DOUBLE_EQ(c.site.latitude.deg(), -29.01091);
  EXPECT_DOUBLE_EQ(c.site.longitude.deg(), -70.70056);
  EXPECT_EQ(c.site.height_m, 2280.0);
  ASSERT_EQ(c.telescopes.size(), 4u);
  for (const char* name : {"sci", "skye", "skyw"}) {
    const TelescopeConfig& t = c.telescopes.at(name);
    EXPECT_TRUE(t.has_kmirror) << name;
    EXPECT_FALSE(t.has_fiber_selector) << name;
    EXPECT_EQ(t.cameras, (std::vector<std::string>{"east", "west"})) << name;
  }
  const TelescopeConfig& spec = c.telescopes.at("spec");
  EXPECT_FALSE(spec.has_kmirror);
  EXPECT_TRUE(spec.has_fiber_selector);
  EXPECT_EQ(spec.cameras, std::vector<std::string>{"east"});
  // lvmtan: +-21000 steps, DT = 0.002 * (steps + 20000); home at 40 DT.
  EXPECT_DOUBLE_EQ(spec.focuser.travel_min_dt, 0.002 * (-21000 + 20000));
  EXPECT_DOUBLE_EQ(spec.focuser.travel_max_dt, 0.002 * (21000 + 20000));
  EXPECT_EQ(spec.focuser.home_dt, 40.0);
  // lvmtan's wheel: FULLTURN 17939 steps, the 24 holes P1-1 ... P2-12.
  EXPECT_EQ(spec.fiber_selector.full_turn_steps, 17939);
  ASSERT_EQ(spec.fiber_selector.positions.size(), 24u);
  EXPECT_EQ(spec.fiber_selector.positions.front(), (FiberPosition{"P1-1", 1650}));
  EXPECT_EQ(spec.fiber_selector.positions.back(), (FiberPosition{"P2-12", 17340}));
  EXPECT_EQ(spec.fiber_selector, FiberSelectorConfig{});

  // The paper's thresholds (Sec. 3).
  EXPECT_EQ(c.thresholds.saturation_adu, 60000.0);
  EXPECT_EQ(c.thresholds.edge_margin_px, 20.0);
  EXPECT_EQ(c.thresholds.isolation_fwhm, 5.0);
  EXPECT_EQ(c.thresholds.guide_star_count, 3);
  EXPECT_EQ(c.thresholds.search_box_px, 30);
  EXPECT_EQ(c.thresholds.max_flux_change_fraction, 0.30);
  EXPECT_EQ(c.thresholds.min_correction_px, 0.3);
  EXPECT_EQ(c.thresholds.acquisition_tolerance_arcsec, 1.0);
}

TEST(ObservatoryConfig, EtcLvmYamlIsTheDefaults) {
  auto c = load_observatory_config(kEtcLvm);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(*c, default_observatory_config());
}

// A file that changes each value of the defaults must be noticed: etc/lvm.yaml really sets the
// keys (this guards the test above against a file that sets nothing).
TEST(ObservatoryConfig, EtcLvmYamlSetsEveryKeyOfToYaml) {
  std::ifstream in(kEtcLvm);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* key : {"preset:",
                          "telescopes:",
                          "sci:",
                          "skye:",
                          "skyw:",
                          "spec:",
                          "has_kmirror:",
                          "has_fiber_selector:",
                          "cameras:",
                          "travel_min_dt:",
                          "travel_max_dt:",
                          "home_dt:",
                          "fiber_selector:",
                          "full_turn_steps:",
                          "positions:",
                          "P2-12:",
                          "saturation_adu:",
                          "edge_margin_px:",
                          "isolation_fwhm:",
                          "guide_star_count:",
                          "search_box_px:",
                          "max_flux_change_fraction:",
                          "min_correction_px:",
                          "acquisition_tolerance_arcsec:"}) {
    EXPECT_THAT(text, HasSubstr(key));
  }
}

TEST(ObservatoryConfig, EmptyOrCommentOnlyFileIsTheDefaults) {
  for (const char* text : {"", "\n\n", "# nothing here\n  # still nothing\n", "---\n"}) {
    auto c = parse_observatory_config(text, "empty.yaml");
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(*c, default_observatory_config()) << "text: '" << text << "'";
  }
}

TEST(ObservatoryConfig, AnOverrideChangesJustThatValue) {
  auto c = parse_observatory_config("telescopes:\n  skyw:\n    focuser:\n      home_dt: 38.5\n",
                                    "one.yaml");
  ASSERT_TRUE(c) << c.error().message;
  ObservatoryConfig want = default_observatory_config();
  EXPECT_NE(*c, want);
  want.telescopes.at("skyw").focuser.home_dt = 38.5;
  EXPECT_EQ(*c, want);
}

TEST(ObservatoryConfig, ThresholdAndSiteOverrides) {
  auto c = parse_observatory_config(
      "site: khao\nthresholds:\n  saturation_adu: 50000\n  search_box_px: 40\n", "t.yaml");
  ASSERT_TRUE(c) << c.error().message;
  ObservatoryConfig want = default_observatory_config();
  want.site = khao();
  want.thresholds.saturation_adu = 50000;
  want.thresholds.search_box_px = 40;
  EXPECT_EQ(*c, want);
}

TEST(ObservatoryConfig, SitePresetWithExplicitOverrides) {
  auto c = parse_observatory_config("site:\n  preset: lco\n  height_m: 2282\n", "s.yaml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->site.name, "lco");
  EXPECT_EQ(c->site.latitude, lco().latitude);
  EXPECT_EQ(c->site.height_m, 2282.0);

  // lvmguider's LCO (reference/lvm-software.md §6), written out in full.
  c = parse_observatory_config(
      "site:\n  name: lco-guider\n  latitude_deg: -29.00333333\n  longitude_deg: -70.70166667\n"
      "  height_m: 2282\n",
      "s.yaml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->site.name, "lco-guider");
  EXPECT_DOUBLE_EQ(c->site.latitude.deg(), -29.00333333);
  EXPECT_DOUBLE_EQ(c->site.longitude.deg(), -70.70166667);
}

TEST(ObservatoryConfig, UnknownKeyNamesFileLineAndPath) {
  auto c = parse_observatory_config(
      "# comment\ntelescopes:\n  sci:\n    has_kmirror: true\n    kmiror: false\n",
      "etc/test.yaml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kParse);
  EXPECT_EQ(c.error().message,
            "etc/test.yaml:5: telescopes.sci.kmiror: unknown key (known keys: has_kmirror, "
            "has_fiber_selector, cameras, focuser, fiber_selector, ifu_pixel, camera_placements, "
            "plate_scale_arcsec_per_px)");

  c = parse_observatory_config("thresholds:\n  saturation: 1\n", "top.yaml");
  EXPECT_THAT(error_of(c), StartsWith("top.yaml:2: thresholds.saturation: unknown key"));
  c = parse_observatory_config("sites: lco\n", "top.yaml");
  EXPECT_THAT(error_of(c), StartsWith("top.yaml:1: sites: unknown key (known keys: site, "));
}

TEST(ObservatoryConfig, TheSimSectionIsTheSimulatorsAndIgnored) {
  // sim/world_config.hpp reads (and checks) it; the observatory is the defaults whatever it holds.
  for (const char* text : {"sim:\n  world: lco\n  mount: {gust_rate_per_hour: 5}\n",
                           "sim: {anything: [1, 2], world: nope}\n", "sim: lco\n", "sim:\n"}) {
    auto c = parse_observatory_config(text, "sim.yaml");
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(*c, default_observatory_config()) << text;
  }
  auto c =
      parse_observatory_config("thresholds: {edge_margin_px: 25}\nsim: {world: lco}\n", "s.yaml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->thresholds.edge_margin_px, 25.0);
  EXPECT_EQ(to_yaml(*c).find("sim:"), std::string::npos);  // to_yaml writes the observatory only
}

TEST(ObservatoryConfig, WrongTypeNamesFileLineAndPath) {
  auto c = parse_observatory_config("telescopes:\n  sci:\n    has_kmirror: yes please\n",
                                    "etc/lvm.yaml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kParse);
  EXPECT_EQ(c.error().message,
            "etc/lvm.yaml:3: telescopes.sci.has_kmirror: expected a boolean (true or false), got "
            "'yes please'");

  struct Case {
    const char* text;
    const char* want;
  };
  for (const Case& k : {
           // YAML 1.1's "yes" is not a boolean here.
           Case{"telescopes:\n  spec:\n    has_kmirror: yes\n",
                "w.yaml:3: telescopes.spec.has_kmirror: expected a boolean (true or false), got "
                "'yes'"},
           // A quoted number is a string.
           Case{"thresholds:\n  saturation_adu: \"60000\"\n",
                "w.yaml:2: thresholds.saturation_adu: expected a number, got '60000'"},
           Case{"thresholds:\n  guide_star_count: 2.5\n",
                "w.yaml:2: thresholds.guide_star_count: expected an integer, got '2.5'"},
           Case{"thresholds:\n  guide_star_count: 99999999999\n",
                "w.yaml:2: thresholds.guide_star_count: expected an integer in the range of "
                "int, got '99999999999'"},
           Case{"thresholds:\n  edge_margin_px: [20]\n",
                "w.yaml:2: thresholds.edge_margin_px: expected a number, got a list"},
           // `key:` with nothing is null, reported on the key's line.
           Case{"thresholds:\n  min_correction_px:\n  edge_margin_px: 3\n",
                "w.yaml:2: thresholds.min_correction_px: expected a number, got nothing"},
           Case{"telescopes:\n  sci:\n    cameras: east\n",
                "w.yaml:3: telescopes.sci.cameras: expected a list, got 'east'"},
           Case{"telescopes:\n  sci:\n    cameras: [east, {a: 1}]\n",
                "w.yaml:3: telescopes.sci.cameras[1]: expected a string, got a map"},
           Case{"telescopes: [sci, spec]\n", "w.yaml:1: telescopes: expected a map, got a list"},
           Case{"telescopes:\n  sci: 5\n",
                "w.yaml:2: telescopes.sci: expected a map of keys, got '5'"},
           Case{"site:\n  latitude_deg: south\n",
                "w.yaml:2: site.latitude_deg: expected an angle in degrees, got 'south'"},
           Case{"site: mars\n", "w.yaml:1: site: unknown site 'mars' (known: lco, khao)"},
           Case{"just a string\n", "w.yaml:1: expected a map of keys, got 'just a string'"},
       }) {
    auto r = parse_observatory_config(k.text, "w.yaml");
    EXPECT_EQ(error_of(r), k.want) << "text:\n" << k.text;
    if (!r) {
      EXPECT_EQ(r.error().code, ErrorCode::kParse);
    }
  }
}

TEST(ObservatoryConfig, NonYamlGivesParseErrorWithLine) {
  auto c = parse_observatory_config("site: lco\nthresholds:\n  saturation_adu: 1: 2\n", "bad.yaml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kParse);
  EXPECT_THAT(c.error().message, StartsWith("bad.yaml:3: not valid YAML: "));

  c = parse_observatory_config("telescopes:\n  sci:\n    cameras: [east, west\n", "flow.yaml");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, StartsWith("flow.yaml:"));
  EXPECT_THAT(c.error().message, HasSubstr("not valid YAML"));
}

TEST(ObservatoryConfig, DuplicateKeyIsAnError) {
  auto c = parse_observatory_config("thresholds:\n  edge_margin_px: 10\n  edge_margin_px: 30\n",
                                    "dup.yaml");
  EXPECT_EQ(error_of(c),
            "dup.yaml:3: thresholds.edge_margin_px: duplicate key (first set at line 2)");
}

TEST(ObservatoryConfig, ValidationNamesFieldValueAndRule) {
  auto c = parse_observatory_config("telescopes:\n  sci:\n    focuser:\n      travel_min_dt: 90\n",
                                    "v.yaml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(c.error().message,
            "v.yaml: telescopes.sci.focuser.travel_min_dt = 90 must be less than travel_max_dt = "
            "82");

  c = parse_observatory_config("thresholds:\n  max_flux_change_fraction: 30\n", "v.yaml");
  EXPECT_THAT(error_of(c), HasSubstr("thresholds.max_flux_change_fraction = 30 must be at most 1"));
  c = parse_observatory_config("thresholds:\n  saturation_adu: 70000\n", "v.yaml");
  EXPECT_THAT(error_of(c), HasSubstr("thresholds.saturation_adu = 70000 exceeds"));
  c = parse_observatory_config("site:\n  latitude_deg: 95\n", "v.yaml");
  EXPECT_THAT(error_of(c), HasSubstr("site.latitude_deg = 95 is outside [-90, 90]"));
  c = parse_observatory_config("telescopes:\n  sci:\n    cameras: [east, east]\n", "v.yaml");
  EXPECT_THAT(error_of(c), HasSubstr("telescopes.sci.cameras[1] = 'east' is listed twice"));
}

TEST(ObservatoryConfig, FiberSelectorWheelIsReadInItsOrderAndReplacesTheTable) {
  auto c = parse_observatory_config(
      "telescopes:\n  spec:\n    fiber_selector:\n      full_turn_steps: 1000\n"
      "      positions: {open: 990, P1-10: 20, P1-2: 500}\n",
      "w.yaml");
  ASSERT_TRUE(c) << c.error().message;
  const FiberSelectorConfig& wheel = c->telescopes.at("spec").fiber_selector;
  EXPECT_EQ(wheel.full_turn_steps, 1000);
  EXPECT_EQ(wheel.positions,
            (std::vector<FiberPosition>{{"open", 990}, {"P1-10", 20}, {"P1-2", 500}}));
  EXPECT_EQ(wheel.names(), "open, P1-10, P1-2");
  ASSERT_NE(wheel.find("P1-2"), nullptr);
  EXPECT_EQ(wheel.find("P1-2")->steps, 500);
  EXPECT_EQ(wheel.find("P1-1"), nullptr);
  // Within half a step, round the wheel either way.
  ASSERT_NE(wheel.at_steps(20.4), nullptr);
  EXPECT_EQ(wheel.at_steps(20.4)->name, "P1-10");
  EXPECT_EQ(wheel.at_steps(1020.0)->name, "P1-10");
  EXPECT_EQ(wheel.at_steps(-10.2)->name, "open");
  EXPECT_EQ(wheel.at_steps(20.6), nullptr);
  EXPECT_EQ(wheel.at_steps(std::nan("")), nullptr);
  // The other telescopes keep the LVM wheel.
  EXPECT_EQ(c->telescopes.at("sci").fiber_selector, FiberSelectorConfig{});

  auto bad = [](const std::string& wheel_yaml) {
    return error_of(parse_observatory_config(
        "telescopes:\n  spec:\n    fiber_selector:\n" + wheel_yaml, "w.yaml"));
  };
  EXPECT_EQ(bad("      positions: {P1-1: 17939}\n"),
            "w.yaml: telescopes.spec.fiber_selector.positions.P1-1 = 17939 steps is outside [0, "
            "17939)");
  EXPECT_THAT(bad("      positions: {a: 1, b: 1}\n"),
              HasSubstr("telescopes.spec.fiber_selector.positions.a and b are both at 1 steps"));
  EXPECT_THAT(bad("      positions: {}\n"),
              HasSubstr("telescopes.spec.fiber_selector.positions is empty"));
  EXPECT_THAT(bad("      positions: {\"a b\": 3}\n"), HasSubstr("without white space"));
  EXPECT_THAT(bad("      full_turn_steps: 0\n"),
              HasSubstr("telescopes.spec.fiber_selector.full_turn_steps = 0 must be positive"));
  EXPECT_EQ(bad("      positions: [P1-1]\n"),
            "w.yaml:4: telescopes.spec.fiber_selector.positions: expected a map NAME: STEPS, got "
            "a list");
  EXPECT_THAT(bad("      positions: {P1-1: x}\n"),
              HasSubstr("telescopes.spec.fiber_selector.positions.P1-1: expected an integer"));
}

TEST(ObservatoryConfig, MisspeltTelescopeFailsButANewOneWithCamerasIsAdded) {
  auto c = parse_observatory_config("telescopes:\n  sxi:\n    has_kmirror: false\n", "m.yaml");
  EXPECT_THAT(error_of(c), HasSubstr("telescopes.sxi.cameras is empty"));

  c = parse_observatory_config("telescopes:\n  khu:\n    cameras: [center]\n", "m.yaml");
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c->telescopes.size(), 5u);
  const TelescopeConfig& khu = c->telescopes.at("khu");
  EXPECT_EQ(khu.cameras, std::vector<std::string>{"center"});
  EXPECT_EQ(khu.focuser, FocuserConfig{});
}

TEST(ObservatoryConfig, ToYamlRoundTrips) {
  const ObservatoryConfig defaults = default_observatory_config();
  auto back = parse_observatory_config(to_yaml(defaults), "to_yaml");
  ASSERT_TRUE(back) << back.error().message << "\n" << to_yaml(defaults);
  EXPECT_EQ(*back, defaults);

  ObservatoryConfig custom = defaults;
  custom.site =
      Site{"elsewhere", Angle::from_deg(12.345678901), Angle::from_deg(-98.7654321), 42.5};
  custom.telescopes.at("sci").cameras = {"centre"};
  custom.telescopes.at("spec").focuser.travel_max_dt = 60.125;
  custom.thresholds.min_correction_px = 0.15;
  custom.thresholds.guide_star_count = 7;
  custom.telescopes.at("spec").fiber_selector = {360, {{"open", 0}, {"P#1:x", 359}}};
  // A wheel that differs is written even where there is no fiber selector.
  custom.telescopes.at("skye").fiber_selector.positions.pop_back();
  custom.catalogs = {"/data/gaia dr3/lvm.fits", "tycho2"};
  back = parse_observatory_config(to_yaml(custom), "to_yaml");
  ASSERT_TRUE(back) << back.error().message << "\n" << to_yaml(custom);
  // Degrees written with the shortest round-trip digits, then back to radians: equal to within
  // one rounding of the deg<->rad conversion (1e-12 deg is far below anything a site needs).
  EXPECT_NEAR(back->site.latitude.deg(), custom.site.latitude.deg(), 1e-12);
  EXPECT_NEAR(back->site.longitude.deg(), custom.site.longitude.deg(), 1e-12);
  back->site.latitude = custom.site.latitude;
  back->site.longitude = custom.site.longitude;
  EXPECT_EQ(*back, custom);
}

// lvm.<tel>.agcam's frame root: lvmcam's /data/agcam by default, any directory by config.
TEST(ObservatoryConfig, AgcamDataDirDefaultsToLvmcamsAndIsNeverEmpty) {
  EXPECT_EQ(default_observatory_config().agcam_data_dir, "/data/agcam");
  auto c = parse_observatory_config("agcam_data_dir: /srv/frames\n", "c");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->agcam_data_dir, "/srv/frames");
  auto empty = parse_observatory_config("agcam_data_dir: \"\"\n", "c");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("agcam_data_dir is empty"), std::string::npos);
}

TEST(ObservatoryConfig, CatalogsAreAnOrderedListOfSpecsAndNeverEmpty) {
  EXPECT_EQ(default_observatory_config().catalogs, std::vector<std::string>{"tycho2"});
  auto c = parse_observatory_config("catalogs: [gaia.csv, \"index:/usr/share/astrometry\"]\n", "c");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->catalogs, (std::vector<std::string>{"gaia.csv", "index:/usr/share/astrometry"}));
  auto empty = parse_observatory_config("catalogs: []\n", "c");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("catalogs is empty"), std::string::npos);
  auto blank = parse_observatory_config("catalogs: [tycho2, \"\"]\n", "c");
  ASSERT_FALSE(blank);
  EXPECT_NE(blank.error().message.find("catalogs[1]"), std::string::npos);
  EXPECT_FALSE(parse_observatory_config("catalogs: tycho2\n", "c"));
}

TEST(ObservatoryConfig, MissingFileIsNotFound) {
  auto c = load_observatory_config("/nonexistent/lvm.yaml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kNotFound);
  EXPECT_THAT(c.error().message, StartsWith("/nonexistent/lvm.yaml: cannot open"));
}

// No --config: the defaults; a path: that file, with its errors.
TEST(ObservatoryConfig, OrDefaultIsTheDefaultsWithoutAPathAndTheFileWithOne) {
  auto d = load_observatory_config_or_default("");
  ASSERT_TRUE(d);
  EXPECT_EQ(*d, default_observatory_config());
  auto c = load_observatory_config_or_default("/nonexistent/lvm.yaml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kNotFound);
}

TEST(ObservatoryConfig, LoadedFileErrorsNameThePath) {
  const std::string path = std::string(LVMAGP_BINARY_DIR) + "/config_test_override.yaml";
  {
    std::ofstream out(path);
    out << "thresholds:\n  edge_margin_px: 10\n  box_px: 3\n";
  }
  auto c = load_observatory_config(path);
  EXPECT_THAT(error_of(c), StartsWith(path + ":3: thresholds.box_px: unknown key"));
  std::remove(path.c_str());
}

// ---------------------------------------------------------------------------------------------
// The mechanism, with a library-style options struct that core does not know.

enum class Side { kEast, kWest, kCentre };
constexpr std::array<EnumName<Side>, 3> kSideNames{
    {{"east", Side::kEast}, {"west", Side::kWest}, {"centre", Side::kCentre}}};
Status decode(const ConfigNode& node, Side& out) {
  return decode_enum(node, out, kSideNames);
}

struct Probe {
  Angle offset = Angle::from_deg(1.0);
  Side side = Side::kEast;
  std::vector<double> weights = {1.0};
  bool operator==(const Probe&) const = default;
};
Status decode(const ConfigNode& node, Probe& out) {
  ConfigReader r(node);
  r.read("offset_deg", out.offset).read("side", out.side).read("weights", out.weights);
  return r.finish();
}

struct Rig {
  int id = 0;
  std::string label = "none";
  std::map<std::string, Probe> probes;  // the default comparator works too
  std::vector<Side> sides;
};
Status decode(const ConfigNode& node, Rig& out) {
  ConfigReader r(node);
  r.require("id", out.id)
      .read("label", out.label)
      .read("probes", out.probes)
      .read("sides", out.sides);
  return r.finish();
}

Result<Rig> read_rig(std::string_view text, Rig rig = {}) {
  auto root = ConfigNode::parse(text, "rig.yaml");
  if (!root) return tl::unexpected(root.error());
  if (Status s = decode(*root, rig); !s) return tl::unexpected(s.error());
  return rig;
}

TEST(ConfigMechanism, NestedStructsMapsVectorsEnumsAngles) {
  auto rig = read_rig(
      "id: 7\nlabel: 'a: quoted label'\nprobes:\n  p1:\n    offset_deg: -0.5\n    side: west\n"
      "    weights: [0.25, 0.75, +2, 1e-3]\n  p2: {}\nsides: [centre, east]\n");
  ASSERT_TRUE(rig) << rig.error().message;
  EXPECT_EQ(rig->id, 7);
  EXPECT_EQ(rig->label, "a: quoted label");
  ASSERT_EQ(rig->probes.size(), 2u);
  EXPECT_DOUBLE_EQ(rig->probes.at("p1").offset.deg(), -0.5);
  EXPECT_EQ(rig->probes.at("p1").side, Side::kWest);
  EXPECT_EQ(rig->probes.at("p1").weights, (std::vector<double>{0.25, 0.75, 2.0, 1e-3}));
  EXPECT_EQ(rig->probes.at("p2"), Probe{});  // an empty map keeps every default
  EXPECT_EQ(rig->sides, (std::vector<Side>{Side::kCentre, Side::kEast}));
}

TEST(ConfigMechanism, MapEntriesMergeIntoExistingOnes) {
  Rig start;
  start.probes["p1"].weights = {9.0};
  start.probes["p1"].side = Side::kCentre;
  auto rig = read_rig("id: 1\nprobes:\n  p1:\n    side: east\n", start);
  ASSERT_TRUE(rig) << rig.error().message;
  EXPECT_EQ(rig->probes.at("p1").side, Side::kEast);
  EXPECT_EQ(rig->probes.at("p1").weights, std::vector<double>{9.0});  // kept
}

TEST(ConfigMechanism, ErrorsInsideNestedValues) {
  EXPECT_EQ(error_of(read_rig("label: x\n")), "rig.yaml:1: missing required key 'id'");
  EXPECT_EQ(error_of(read_rig("id: 1\nprobes:\n  p1:\n    side: north\n")),
            "rig.yaml:4: probes.p1.side: expected one of east, west, centre, got 'north'");
  EXPECT_EQ(error_of(read_rig("id: 1\nprobes:\n  p1:\n    weights: [1, two]\n")),
            "rig.yaml:4: probes.p1.weights[1]: expected a number, got 'two'");
  EXPECT_EQ(error_of(read_rig("id: 1\nprobes:\n  p1:\n    weights: [1, .nan]\n")),
            "rig.yaml:4: probes.p1.weights[1]: expected a number, got '.nan'");
  EXPECT_EQ(error_of(read_rig("id: 1\nsides:\n  - east\n  - up\n")),
            "rig.yaml:4: sides[1]: expected one of east, west, centre, got 'up'");
  EXPECT_EQ(error_of(read_rig("id: 1\nprobes:\n  p9:\n    offset: 3\n")),
            "rig.yaml:4: probes.p9.offset: unknown key (known keys: offset_deg, side, weights)");
}

TEST(ConfigMechanism, NodeLocations) {
  auto root = ConfigNode::parse("a:\n  b:\n    - x\n    - y\n", "loc.yaml");
  ASSERT_TRUE(root) << root.error().message;
  EXPECT_TRUE(root->is_map());
  EXPECT_EQ(root->location(), "loc.yaml:1");
  auto b = root->get("a")->get("b");
  ASSERT_TRUE(b);
  EXPECT_TRUE(b->is_sequence());
  EXPECT_EQ(b->size(), 2u);
  const auto items = b->items();
  EXPECT_EQ(items[1].location(), "loc.yaml:4: a.b[1]");
  EXPECT_EQ(items[1].text(), "y");
  EXPECT_FALSE(root->get("missing"));
  EXPECT_FALSE(items[0].get("anything"));  // not a map
}

// A telescope that is not LVM's: its camera's place on the full frame and its pixel scale.
TEST(ObservatoryConfig, CameraPlacementsAndPlateScaleAreReadRoundTrippedAndChecked) {
  const std::string text =
      "telescopes:\n"
      "  ind:\n"
      "    cameras: [east]\n"
      "    plate_scale_arcsec_per_px: 1.25\n"
      "    camera_placements:\n"
      "      east: {rotation_deg: 12.5, shift_x_px: 1860.5, shift_z_px: 488.5, width_px: 1280, "
      "height_px: 1024}\n";
  auto c = parse_observatory_config(text, "etc/ind.yaml");
  ASSERT_TRUE(c) << c.error().brief();
  const TelescopeConfig& t = c->telescopes.at("ind");
  EXPECT_DOUBLE_EQ(t.plate_scale_arcsec_per_px, 1.25);
  ASSERT_EQ(t.camera_placements.size(), 1u);
  const CameraPlacementConfig& p = t.camera_placements.at("east");
  EXPECT_DOUBLE_EQ(p.rotation_deg, 12.5);
  EXPECT_DOUBLE_EQ(p.shift_x_px, 1860.5);
  EXPECT_DOUBLE_EQ(p.shift_z_px, 488.5);
  EXPECT_EQ(p.width_px, 1280);
  EXPECT_EQ(p.height_px, 1024);
  EXPECT_TRUE(c->telescopes.at("sci").camera_placements.empty());
  EXPECT_DOUBLE_EQ(c->telescopes.at("sci").plate_scale_arcsec_per_px, 1.009);
  auto back = parse_observatory_config(to_yaml(*c), "round-trip");
  ASSERT_TRUE(back) << back.error().brief();
  EXPECT_EQ(*back, *c);

  auto not_a_camera = parse_observatory_config(
      "telescopes:\n  sci:\n    camera_placements:\n      north: {width_px: 100}\n", "x.yaml");
  ASSERT_FALSE(not_a_camera);
  EXPECT_NE(not_a_camera.error().message.find(
                "telescopes.sci.camera_placements.north: 'north' is not one of this telescope's "
                "cameras"),
            std::string::npos)
      << not_a_camera.error().message;
  auto small = parse_observatory_config(
      "telescopes:\n  sci:\n    camera_placements:\n      east: {width_px: 8}\n", "x.yaml");
  ASSERT_FALSE(small);
  EXPECT_NE(small.error().message.find("at least 16 x 16"), std::string::npos)
      << small.error().message;
  auto scale =
      parse_observatory_config("telescopes:\n  sci:\n    plate_scale_arcsec_per_px: 0\n", "x.yaml");
  ASSERT_FALSE(scale);
  EXPECT_NE(scale.error().message.find("telescopes.sci.plate_scale_arcsec_per_px"),
            std::string::npos)
      << scale.error().message;
  auto unknown = parse_observatory_config(
      "telescopes:\n  sci:\n    camera_placements:\n      east: {rotation: 1}\n", "x.yaml");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("x.yaml:4"), std::string::npos) << unknown.error().message;
}

}  // namespace
}  // namespace lvmagp::core

namespace lvmagp::core {
namespace {

// The IFU's measured pixel is read, round-tripped and held inside the full frame.
TEST(ObservatoryConfig, IfuPixelIsReadRoundTrippedAndChecked) {
  auto c = parse_observatory_config("telescopes:\n  sci:\n    ifu_pixel: [2503.5, 998.25]\n",
                                    "etc/ifu.yaml");
  ASSERT_TRUE(c) << c.error().brief();
  EXPECT_EQ(c->telescopes.at("sci").ifu_pixel, (std::array<double, 2>{2503.5, 998.25}));
  EXPECT_EQ(c->telescopes.at("skye").ifu_pixel, (std::array<double, 2>{2501.0, 1001.0}));
  auto back = parse_observatory_config(to_yaml(*c), "round-trip");
  ASSERT_TRUE(back) << back.error().brief();
  EXPECT_EQ(*back, *c);
  auto bad = parse_observatory_config("telescopes:\n  sci:\n    ifu_pixel: [9000, 1000]\n",
                                      "etc/ifu.yaml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("telescopes.sci.ifu_pixel"), std::string::npos)
      << bad.error().message;
  auto three =
      parse_observatory_config("telescopes:\n  sci:\n    ifu_pixel: [1, 2, 3]\n", "etc/ifu.yaml");
  ASSERT_FALSE(three);
  EXPECT_NE(three.error().message.find("etc/ifu.yaml:3"), std::string::npos)
      << three.error().message;
}

}  // namespace
}  // namespace lvmagp::core
