// lvmagp sim: a faults file that cannot be used exits 2 naming the problem, before the sky is
// loaded or any actor starts (a sim that starts runs until a signal).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

TEST(SimCli, BadFaultsExitWith2BeforeAnyActorStarts) {
  CliRun r = run_cli({"sim", "--faults", "/nonexistent/faults.yaml"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--faults /nonexistent/faults.yaml"), std::string::npos) << r.err;
  const std::string path =
      (std::filesystem::temp_directory_path() / "lvmagp-sim-faults.yaml").string();
  std::ofstream(path) << "- {at_s: 5, kind: camera-hang, target: skye.north, duration_s: 10}\n";
  r = run_cli({"sim", "--telescopes", "sci,skye", "--faults", path});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown target 'skye.north'"), std::string::npos) << r.err;
  // A camera of a telescope that is not simulated is not a target either.
  std::ofstream(path) << "- {at_s: 5, kind: camera-hang, target: spec.east, duration_s: 10}\n";
  r = run_cli({"sim", "--telescopes", "sci", "--faults", path});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("spec.east"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  // A paused guider is the demo's fault: the sim serves no guider.
  std::ofstream(path) << "- {at_s: 5, kind: guider-pause, target: sci, duration_s: 10}\n";
  r = run_cli({"sim", "--telescopes", "sci", "--faults", path});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("the sim serves no guider"), std::string::npos) << r.err;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace lvmagp::app
