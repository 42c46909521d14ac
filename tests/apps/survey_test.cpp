// lvmagp survey: bad input exits 2 before any demo runs (in-process), and one short real survey
// (the lvmagp binary, which spawns itself) returns both seeds' runs and the rates.
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

bool mentions(const CliRun& r, const std::string& what) {
  return r.err.find(what) != std::string::npos;
}

TEST(Survey, BadInputExitsWith2BeforeAnythingRuns) {
  CliRun r = run_cli({"survey", "--seeds", "0"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(mentions(r, "--seeds 0 must be at least 1")) << r.err;
  EXPECT_EQ(run_cli({"survey", "--seeds", "-3"}).code, 2);
  EXPECT_EQ(run_cli({"survey"}).code, 2);  // --seeds is required
  r = run_cli({"survey", "--seeds", "2", "--jobs", "0"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(mentions(r, "--jobs 0")) << r.err;
  r = run_cli({"survey", "--seeds", "2", "--telescopes", "sci,skyn"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(mentions(r, "unknown telescope 'skyn' (known: sci,skye,skyw,spec)")) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_EQ(run_cli({"survey", "--seeds", "2", "--guide-minutes", "0"}).code, 2);
}

TEST(Survey, AConfigThatDoesNotParseExitsWith2) {
  const std::string path = std::string(LVMAGP_BINARY_DIR) + "/survey_test_bad.yaml";
  std::ofstream(path) << "telescopes: [sci\n";
  CliRun r = run_cli({"survey", "--seeds", "1", "--config", path});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(mentions(r, "--config")) << r.err;
  r = run_cli({"survey", "--seeds", "1", "--config", path + ".missing"});
  EXPECT_EQ(r.code, 2);
  std::filesystem::remove(path);
}

// `lvmagp ARGS` as a process: exit status and stdout (stderr, the progress, to the test's log).
CliRun run_binary(const std::string& args) {
  CliRun r;
  FILE* f = popen(("'" + std::string(LVMAGP_CLI) + "' " + args).c_str(), "r");
  if (f == nullptr) return r;
  char buf[65536];
  while (std::fgets(buf, sizeof(buf), f) != nullptr) r.out += buf;
  const int st = pclose(f);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(Survey, TwoSeedsOfSciReturnTwoRunsAndTheRates) {
  // One minute of guiding per seed: two demos of one telescope, at once, ~10 s each.
  const CliRun r =
      run_binary("survey --seeds 2 --telescopes sci --guide-minutes 1 --json --config '" +
                 std::string(LVMAGP_SOURCE_DIR) + "/etc/lvm.yaml'");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["seeds"], 2);
  EXPECT_EQ(j["world"], "ideal");  // etc/lvm.yaml has no sim: section
  EXPECT_EQ(j["telescope_runs"], 2);
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["seed"], 1);
  EXPECT_EQ(j["runs"][1]["seed"], 2);
  EXPECT_EQ(j["runs"][0]["telescope"], "sci");
  EXPECT_TRUE(j["focus"]["success"]["rate"].is_number()) << j.dump(2);
  EXPECT_TRUE(j["acquisition"]["converged"]["rate"].is_number());
  EXPECT_TRUE(j["guide"]["measured_at_least_0_95"]["rate"].is_number());
  EXPECT_EQ(j["guide"]["true_rms_ra_arcsec"]["n"], 2);
  EXPECT_TRUE(j["failures"]["children"].empty()) << j["failures"].dump(2);
}

TEST(Survey, WorldIsPassedToEveryDemoAndNamedInTheReport) {
  // 12 s of guiding of one telescope: the world's name, not the run's quality, is checked.
  const CliRun r = run_binary(
      "survey --seeds 1 --telescopes sci --guide-minutes 0.2 --json "
      "--world lco");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["world"], "lco");
  ASSERT_EQ(j["runs"].size(), 1u) << j.dump(2);
  EXPECT_EQ(j["runs"][0]["world"], "lco");  // the child's own report says so
  EXPECT_TRUE(j["failures"]["children"].empty() || j["failures"]["children"][0]["exit_code"] == 1)
      << j["failures"].dump(2);
}

}  // namespace
}  // namespace lvmagp::app
