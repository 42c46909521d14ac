// lvmagp catalog build through the app's run() (in-process).
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "astrometry/catalog_spec.hpp"
#include "cli_test_util.hpp"

namespace lvmagp::app {
namespace {

namespace fs = std::filesystem;

struct Scratch {
  std::string path;
  Scratch() {
    std::string tmpl = (fs::temp_directory_path() / "lvmagp_catalog_cli_XXXXXX").string();
    if (::mkdtemp(tmpl.data()) != nullptr) path = tmpl;
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return path + "/" + name; }
};

TEST(CatalogBuildCli, WritesADirectoryThatOpenCatalogReads) {
  Scratch tmp;
  std::ofstream(tmp.file("a.csv")) << "source_id,ra,dec,pmra,pmdec,phot_g_mean_mag\n"
                                      "1,10.0,-20.0,,,12.5\n2,10.1,-20.1,5,5,18.5\n3,190,45,1,1,\n";
  std::ofstream(tmp.file("b.ecsv")) << "# %ECSV 1.0\n# ---\n# delimiter: ','\n"
                                       "source_id,RA,Dec,Gmag\n4,10.2,-20.2,14\n";
  const auto dir = tmp.file("sky");
  auto run = run_cli({"catalog", "build", tmp.file("a.csv"), tmp.file("b.ecsv"), "-o", dir,
                      "--max-mag", "17", "--nside", "16", "--mag-column", "gmag"});
  // --mag-column replaces the defaults: a.csv has no Gmag, so this run fails naming a.csv.
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find(tmp.file("a.csv")), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("'gmag'"), std::string::npos) << run.err;

  std::ofstream(tmp.file("b.ecsv")) << "# %ECSV 1.0\n# ---\n# delimiter: ','\n"
                                       "source_id,RA,Dec,mag\n4,10.2,-20.2,14\n";
  run = run_cli({"catalog", "build", tmp.file("a.csv"), tmp.file("b.ecsv"), "-o", dir, "--max-mag",
                 "17", "--nside", "16", "--json"});
  ASSERT_EQ(run.code, 0) << run.err;
  const auto out = nlohmann::json::parse(run.out);
  EXPECT_EQ(out["stars"], 2);
  EXPECT_EQ(out["fainter"], 1);
  EXPECT_EQ(out["skipped"], 1);
  EXPECT_EQ(out["rows"], 4);
  EXPECT_EQ(out["nside"], 16);
  auto catalog = astrometry::open_catalog(dir);
  ASSERT_TRUE(catalog) << catalog.error().brief();
  EXPECT_EQ((*catalog)->name(), "healpix:" + dir + " (nside 16)");
  EXPECT_EQ((*catalog)->cone({10.0, -20.0, 1.0, 17})->size(), 2u);

  run = run_cli({"catalog", "build", tmp.file("a.csv"), "-o", dir});
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_NE(run.out.find("wrote " + dir + ": 1 stars in 1 cells (nside 32"), std::string::npos)
      << run.out;
}

TEST(CatalogBuildCli, BadArgumentsExitTwoWithOneLine) {
  Scratch tmp;
  std::ofstream(tmp.file("a.csv")) << "ra,dec,mag\n1,2,3\n";
  auto run = run_cli({"catalog", "build", "-o", tmp.file("d")});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("inputs"), std::string::npos) << run.err;
  run =
      run_cli({"catalog", "build", tmp.file("a.csv"), "-o", tmp.file("d"), "--max-mag", "bright"});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("--max-mag"), std::string::npos) << run.err;
  run = run_cli({"catalog", "build", tmp.file("a.csv")});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("--output"), std::string::npos) << run.err;
  std::ofstream(tmp.file("file")) << "x";
  run = run_cli({"catalog", "build", tmp.file("a.csv"), "-o", tmp.file("file/sub")});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find(tmp.file("file/sub")), std::string::npos) << run.err;
  run = run_cli({"catalog", "build", tmp.file("missing.csv"), "-o", tmp.file("d")});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find(tmp.file("missing.csv")), std::string::npos) << run.err;
  run = run_cli({"catalog", "build", tmp.file("a.csv"), "-o", tmp.file("d"), "--nside", "48"});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("nside 48"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace lvmagp::app
