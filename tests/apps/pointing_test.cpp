// `lvmagp pointing` in-process over the lco world: the JSON the issue names, the model as YAML,
// and bad arguments refused before anything runs.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>

#include "../support/temp_dir.hpp"
#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

TEST(PointingCommand, SixStarsGiveAModelTheJsonAndTheYamlDescribe) {
  lvmagp::testing::TempDir dir("pointing");
  const std::string yaml = dir.path() + "/model.yaml";
  const CliRun r = run_cli({"pointing", "--telescope", "sci", "--world", "lco", "--stars", "6",
                            "--validate", "2", "--seed", "4", "--json", "--out", yaml});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto m = nlohmann::json::parse(r.out);
  for (const char* k : {"telescope", "stars", "terms", "rms_before_arcsec", "rms_after_arcsec",
                        "validation_rms_arcsec", "validation_p95_arcsec", "wall_seconds"})
    EXPECT_TRUE(m.contains(k)) << k;
  EXPECT_EQ(m["telescope"], "sci");
  EXPECT_EQ(m["stars"], 6);
  EXPECT_EQ(m["world"], "lco");
  EXPECT_GT(m["rms_before_arcsec"].get<double>(), 60.0);  // the lco mount: arcminutes blind
  EXPECT_LT(m["validation_rms_arcsec"].get<double>(), m["rms_before_arcsec"].get<double>() / 4);
  EXPECT_TRUE(m["acquisition"].contains("corrections")) << m["acquisition"].dump();
  const YAML::Node y = YAML::LoadFile(yaml);
  EXPECT_EQ(y["telescope"].as<std::string>(), "sci");
  EXPECT_EQ(y["points"].size(), 6u);
  ASSERT_TRUE(y["terms_arcsec"].IsMap());
  for (const auto& t : y["terms_arcsec"]) {
    const std::string name = t.first.as<std::string>();
    EXPECT_DOUBLE_EQ(t.second["value"].as<double>(), m["terms"][name].get<double>()) << name;
    EXPECT_GT(t.second["sigma"].as<double>(), 0.0) << name;
  }
}

TEST(PointingCommand, BadArgumentsExitTwo) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"pointing", "--telescope", "sci", "--stars", "2"},
        {"pointing", "--telescope", "nowhere"},
        {"pointing", "--telescope", "sci", "--validate", "-1"},
        {"pointing", "--telescope", "sci", "--world", "mars"},
        {"pointing", "--telescope", "sci", "--start", "yesterday"}}) {
    const CliRun r = run_cli(args);
    EXPECT_EQ(r.code, 2) << args.back() << ": " << r.err;
    EXPECT_NE(r.err.find("lvmagp pointing"), std::string::npos) << r.err;
  }
}

}  // namespace
}  // namespace lvmagp::app
