// lvmagp catalog build through the app's run() (in-process).
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "astrometry/catalog_spec.hpp"
#include "astrometry/catalog_synthetic.hpp"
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

// The export lists the simulated sky's stars within the cones and none outside: each star of the
// synthetic sky brighter than 15 within the cone is found in the file within 0.1" (the survey's
// errors are mas), and the file holds nothing farther than the cone.
TEST(CatalogSimulateCli, WritesTheSimulatedSkyWithinTheCones) {
  Scratch tmp;
  const auto file = tmp.file("sky.fits");
  auto run = run_cli({"catalog", "simulate", "--cone", "110,-40,0.3", "--cone", "20,10,0.2",
                      "--sky", "synthetic", "-o", file, "--json"});
  ASSERT_EQ(run.code, 0) << run.err;
  const auto out = nlohmann::json::parse(run.out);
  EXPECT_EQ(out["cones"], 2);
  auto catalog = astrometry::open_catalog(file);
  ASSERT_TRUE(catalog) << catalog.error().brief();
  auto all = (*catalog)->cone({0.0, 0.0, 180.0, 30.0});
  ASSERT_TRUE(all);
  EXPECT_EQ(all->size(), out["stars"].get<std::size_t>());
  auto sky = astrometry::SyntheticCatalog::create({});
  ASSERT_TRUE(sky);
  auto truth = (*sky)->cone({110.0, -40.0, 0.28, 15.0});
  ASSERT_TRUE(truth);
  ASSERT_GT(truth->size(), 20u);
  std::size_t found = 0;
  for (const auto& t : *truth) {
    auto near = (*catalog)->cone({t.ra_deg, t.dec_deg, 0.1 / 3600.0, 17.0});
    if (near && !near->empty()) ++found;
  }
  EXPECT_GE(found, truth->size() * 95 / 100);  // 1 % are left out of the survey at random
  auto outside = (*catalog)->cone({200.0, -40.0, 5.0, 30.0});
  ASSERT_TRUE(outside);
  EXPECT_TRUE(outside->empty());
}

TEST(CatalogSimulateCli, BadArgumentsExitTwoNamingTheProblem) {
  Scratch tmp;
  auto run = run_cli({"catalog", "simulate", "--cone", "110,-40", "-o", tmp.file("a.fits")});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("RA,DEC,RADIUS"), std::string::npos) << run.err;
  run = run_cli({"catalog", "simulate", "--cone", "110,-95,1", "-o", tmp.file("a.fits")});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("dec"), std::string::npos) << run.err;
  run = run_cli(
      {"catalog", "simulate", "--cone", "110,-40,1", "--sky", "gaia", "-o", tmp.file("a.fits")});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("--sky gaia"), std::string::npos) << run.err;
  run = run_cli({"catalog", "simulate", "--cone", "110,-40,1"});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("--output"), std::string::npos) << run.err;
}

// `lvmagp actor guider` checks its arguments before it connects: exit 4 without a broker, 2 for
// an unknown telescope or a catalog that does not open (the URL points at a closed port).
TEST(GuiderActorCli, BadArgumentsFailBeforeConnecting) {
  ::unsetenv("LVMAGP_AMQP_URL");
  auto run = run_cli({"actor", "guider", "--telescope", "sci"});
  EXPECT_EQ(run.code, 4);
  EXPECT_NE(run.err.find("no broker"), std::string::npos) << run.err;
  const std::string url = "amqp://guest:guest@127.0.0.1:1/";
  run = run_cli({"actor", "guider", "--telescope", "west", "--amqp", url});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("unknown telescope 'west'"), std::string::npos) << run.err;
  run = run_cli({"actor", "guider", "--telescope", "sci", "--amqp", url, "--catalog",
                 "/nonexistent/gaia.csv"});
  EXPECT_EQ(run.code, 2);
  EXPECT_NE(run.err.find("/nonexistent/gaia.csv"), std::string::npos) << run.err;
  run = run_cli({"actor", "guider", "--telescope", "sci", "--amqp", url});
  EXPECT_EQ(run.code, 4);
  EXPECT_NE(run.err.find("cannot connect"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace lvmagp::app
