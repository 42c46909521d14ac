// --world and the `sim:` section of --config in `lvmagp demo`, `sim` and `survey`
// (apps/lvmagp/world_cli.hpp): bad ones exit 2 before anything starts; the demo's report names
// the world at the top and per telescope, and --world replaces the file's preset.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

// A YAML file under the build directory, removed with the test.
struct TempYaml {
  std::string path;
  TempYaml(const std::string& name, const std::string& text)
      : path(std::string(LVMAGP_BINARY_DIR) + "/" + name) {
    std::ofstream(path) << text;
  }
  ~TempYaml() { std::filesystem::remove(path); }
};

bool says(const CliRun& r, const std::string& what) {
  return r.err.find(what) != std::string::npos;
}

TEST(WorldCli, AnUnknownWorldExitsWith2ListingTheWorlds) {
  for (const char* command : {"demo", "sim", "survey"}) {
    SCOPED_TRACE(command);
    std::vector<std::string> args = {command, "--world", "nope"};
    if (std::string(command) == "survey") args.insert(args.end(), {"--seeds", "1"});
    const CliRun r = run_cli(args);
    EXPECT_EQ(r.code, 2);
    EXPECT_TRUE(says(r, "--world: unknown world 'nope' (known: ideal, lco)")) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

TEST(WorldCli, ABadSimSectionExitsWith2NamingTheKey) {
  const TempYaml unknown("world_cli_unknown.yaml", "sim:\n  mount:\n    gust_rat: 5\n");
  const TempYaml invalid("world_cli_invalid.yaml",
                         "sim:\n  focal_plane:\n"
                         "    distortion_corner_px: 500\n");
  for (const char* command : {"demo", "sim", "survey"}) {
    SCOPED_TRACE(command);
    for (const TempYaml* f : {&unknown, &invalid}) {
      std::vector<std::string> args = {command, "--config", f->path};
      if (std::string(command) == "survey") args.insert(args.end(), {"--seeds", "1"});
      const CliRun r = run_cli(args);
      EXPECT_EQ(r.code, 2);
      const std::string key = f == &unknown ? ":3: sim.mount.gust_rat: unknown key"
                                            : ":3: sim.focal_plane.distortion_corner_px: ";
      EXPECT_TRUE(says(r, "--config: " + f->path + key)) << r.err;
    }
  }
  // --world does not excuse the file's own mistakes.
  const TempYaml marsx("world_cli_marsx.yaml", "sim:\n  world: marsx\n");
  const CliRun r = run_cli({"demo", "--config", marsx.path, "--world", "ideal"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(says(r, marsx.path + ":2: sim.world: unknown world 'marsx'")) << r.err;
}

TEST(WorldCli, TheDemoReportNamesTheWorldAndWorldReplacesTheFilesPreset) {
  // The file asks for lco; --world ideal replaces the preset, the file's other keys still hold
  // (a sky 0.5 mag darker changes nothing the report shows, and keeps the run short).
  const TempYaml lco("world_cli_lco.yaml", "sim:\n  world: lco\n  sky_mag_per_arcsec2: 21.5\n");
  for (const char* world : {"", "ideal"}) {
    SCOPED_TRACE(world);
    std::vector<std::string> args = {"demo", "--json",   "--telescopes", "sci", "--guide-minutes",
                                     "0.2",  "--config", lco.path};
    if (*world != '\0') args.insert(args.end(), {"--world", world});
    const CliRun r = run_cli(args);
    ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;  // lco's errors may fail the acquisition
    const auto j = nlohmann::json::parse(r.out);
    const std::string want = *world != '\0' ? world : "lco";
    EXPECT_EQ(j["world"], want);
    EXPECT_EQ(j["telescopes"]["sci"]["world"], want);
    EXPECT_TRUE(j.contains("seed") && j.contains("guide_minutes") && j.contains("transport"));
  }
}

}  // namespace
}  // namespace lvmagp::app
