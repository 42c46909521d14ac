#include "astrometry/catalog_healpix.hpp"

#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using testing::TempDir;
namespace fs = std::filesystem;

// A sky of stars at epoch 2016 in a CSV, the flat catalog of it and a HEALPix directory of it.
struct Sky {
  TempDir tmp;
  std::vector<CatalogStar> stars;  // J2000
  std::string csv, dir;
};

void make_sky(Sky& sky, long nside, double max_mag) {
  // Half the stars in a 10-degree cone (crowded cells), half over the sky; mags 5-19.
  const ConeQuery crowd{120.0, -30.0, 10.0, 20};
  sky.stars = testing::random_stars(20000, 21, 5.0, 19.0, 20.0, &crowd);
  auto all_sky = testing::random_stars(20000, 22, 5.0, 19.0, 20.0);
  for (auto& s : all_sky) s.id += 20000;
  sky.stars.insert(sky.stars.end(), all_sky.begin(), all_sky.end());
  sky.csv = sky.tmp.file("sky.csv");
  ASSERT_TRUE(write_catalog_table(sky.csv, sky.stars));
  sky.dir = sky.tmp.file("healpix");
  HealpixBuildOptions options;
  options.nside = nside;
  options.max_mag = max_mag;
  const std::vector<std::string> inputs = {sky.csv};
  auto summary = build_healpix_catalog(inputs, sky.dir, options);
  ASSERT_TRUE(summary) << summary.error().brief();
  EXPECT_EQ(summary->rows, sky.stars.size());
  EXPECT_EQ(summary->stars + summary->fainter, sky.stars.size());
  EXPECT_GT(summary->fainter, 0u);
}

std::vector<ConeQuery> test_cones() {
  std::vector<ConeQuery> cones = {{120.0, -30.0, 0.5, 17},   {120.0, -30.0, 3.0, 15},
                                  {0.0, 0.0, 2.0, 17},       {359.5, 89.5, 1.5, 17},
                                  {210.0, -89.9, 2.0, 16.5}, {128.0, -35.0, 4.0, 17}};
  for (int i = 0; i < 12; ++i) cones.push_back({30.0 * i, -60.0 + 10.0 * i, 2.5, 17});
  return cones;
}

TEST(HealpixDirCatalog, AnswersLikeTheFlatFile) {
  Sky sky;
  make_sky(sky, 8, 17.0);
  auto flat = TableCatalog::open(sky.csv);
  ASSERT_TRUE(flat);
  auto dir = HealpixDirCatalog::open(sky.dir);
  ASSERT_TRUE(dir) << dir.error().brief();
  EXPECT_EQ((*dir)->name(), fmt::format("healpix:{} (nside 8)", sky.dir));
  EXPECT_EQ((*dir)->nside(), 8);
  EXPECT_EQ((*dir)->max_mag(), 17.0);
  EXPECT_EQ((*dir)->stats().cells_loaded, 0u);  // nothing read before a cone
  for (const auto& q : test_cones()) {
    SCOPED_TRACE(fmt::format("cone {} {} r {}", q.ra_deg, q.dec_deg, q.radius_deg));
    auto want = (*flat)->cone(q);
    auto got = (*dir)->cone(q);
    ASSERT_TRUE(want && got) << (got ? "" : got.error().brief());
    ASSERT_EQ(got->size(), want->size());
    for (std::size_t i = 0; i < want->size(); ++i) {
      EXPECT_TRUE(testing::same_star((*got)[i], (*want)[i])) << i;
    }
  }
  EXPECT_FALSE((*dir)->cone({0.0, -91.0, 1.0, 17}));
}

TEST(HealpixDirCatalog, LazyCellsStayWithinTheBound) {
  Sky sky;
  make_sky(sky, 16, 17.0);
  auto flat = TableCatalog::open(sky.csv);
  ASSERT_TRUE(flat);
  HealpixDirOptions options;
  options.max_cached_stars = 1500;
  auto dir = HealpixDirCatalog::open(sky.dir, options);
  ASSERT_TRUE(dir);
  // One small cone reads only the few cells it touches.
  ASSERT_TRUE((*dir)->cone({50.0, 10.0, 0.2, 17}));
  EXPECT_LE((*dir)->stats().cells_loaded, 4u);
  std::size_t loads = 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (const auto& q : test_cones()) {
      auto got = (*dir)->cone(q);
      ASSERT_TRUE(got);
      EXPECT_EQ(got->size(), (*flat)->cone(q)->size());
      const auto stats = (*dir)->stats();
      EXPECT_LE(stats.cached_stars, options.max_cached_stars);
      EXPECT_GE(stats.cells_loaded, loads);
      loads = stats.cells_loaded;
    }
  }
  // The second pass read cells again: the cache could not hold them all.
  std::ifstream in(fs::path(sky.dir) / "index.json");
  const auto index = nlohmann::json::parse(in);
  EXPECT_GT(loads, index["cells"].size() / 10);

  // With room for everything a repeated cone reads nothing new.
  auto roomy = HealpixDirCatalog::open(sky.dir);
  ASSERT_TRUE((*roomy)->cone({120.0, -30.0, 3.0, 17}));
  const auto once = (*roomy)->stats();
  ASSERT_TRUE((*roomy)->cone({120.0, -30.0, 3.0, 17}));
  EXPECT_EQ((*roomy)->stats().cells_loaded, once.cells_loaded);
  EXPECT_EQ(once.cells_cached, once.cells_loaded);
}

TEST(HealpixDirCatalog, IndexJsonDescribesTheCells) {
  Sky sky;
  make_sky(sky, 4, 16.0);
  std::ifstream in(fs::path(sky.dir) / "index.json");
  const auto index = nlohmann::json::parse(in);
  EXPECT_EQ(index["format"], "lvmagp-healpix-catalog");
  EXPECT_EQ(index["version"], 1);
  EXPECT_EQ(index["nside"], 4);
  EXPECT_EQ(index["ordering"], "NESTED");
  EXPECT_EQ(index["max_mag"], 16.0);
  EXPECT_EQ(index["sources"][0], fs::absolute(sky.csv).string());
  std::size_t total = 0, want = 0;
  for (const auto& cell : index["cells"]) {
    total += cell["n_stars"].get<std::size_t>();
    EXPECT_TRUE(fs::exists(fs::path(sky.dir) / cell["file"].get<std::string>()));
  }
  for (const auto& s : sky.stars) want += s.mag <= 16.0;
  EXPECT_EQ(total, want);
  EXPECT_EQ(index["n_stars"], want);
  EXPECT_EQ(index["cells"].size(), 12u * 4 * 4);  // every cell of the sky has stars
}

TEST(HealpixDirCatalog, DuplicateIdsMergeAndRowIdsDoNot) {
  TempDir tmp;
  const auto a = tmp.file("a.csv"), b = tmp.file("b.csv");
  std::ofstream(a) << "source_id,ra,dec,phot_g_mean_mag\n1,10,10,12\n2,10.1,10,13\n";
  std::ofstream(b) << "source_id,ra,dec,phot_g_mean_mag\n2,10.1,10,13\n3,10.2,10,14\n";
  const auto c = tmp.file("c.txt"), d = tmp.file("d.txt");
  std::ofstream(c) << "20 20 12\n";
  std::ofstream(d) << "20.1 20 12\n";
  const std::vector<std::string> inputs = {a, b, c, d};
  auto summary = build_healpix_catalog(inputs, tmp.file("dir"), {});
  ASSERT_TRUE(summary) << summary.error().brief();
  EXPECT_EQ(summary->stars, 5u);
  EXPECT_EQ(summary->duplicates, 1u);
  auto catalog = HealpixDirCatalog::open(tmp.file("dir"));
  ASSERT_TRUE(catalog);
  EXPECT_EQ((*catalog)->cone({20.0, 20.0, 1.0, 17})->size(), 2u);
  EXPECT_EQ((*catalog)->size(), 5u);
}

TEST(HealpixDirCatalog, BadDirectoriesNameTheFile) {
  TempDir tmp;
  using core::ErrorCode;
  auto r = HealpixDirCatalog::open(tmp.file("nowhere"));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find(tmp.file("nowhere")), std::string::npos);
  r = HealpixDirCatalog::open(tmp.path());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find("index.json"), std::string::npos) << r.error().message;
  for (const std::string& text :
       {std::string("{not json"), std::string(R"({"format": "other"})"),
        std::string(R"({"format": "lvmagp-healpix-catalog", "version": 1, "ordering": "RING"})"),
        std::string(R"({"format": "lvmagp-healpix-catalog", "version": 1, "ordering": "NESTED",
                        "nside": 3, "cells": []})"),
        std::string(R"({"format": "lvmagp-healpix-catalog", "version": 1, "ordering": "NESTED",
                        "nside": "x", "cells": []})"),
        std::string(R"({"format": "lvmagp-healpix-catalog", "version": 1, "ordering": "NESTED",
                        "nside": 2, "cells": [{"pixel": 48, "n_stars": 1, "file": "a.fits"}]})")}) {
    SCOPED_TRACE(text);
    std::ofstream(tmp.file("index.json")) << text;
    r = HealpixDirCatalog::open(tmp.path());
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kParse);
    EXPECT_NE(r.error().message.find(tmp.file("index.json")), std::string::npos)
        << r.error().message;
  }
  // A listed cell file that is missing fails the cone that needs it, naming the file.
  std::ofstream(tmp.file("index.json")) << R"({"format": "lvmagp-healpix-catalog", "version": 1,
      "ordering": "NESTED", "nside": 1, "cells": [{"pixel": 4, "n_stars": 1, "file": "c4.fits"}]})";
  r = HealpixDirCatalog::open(tmp.path());
  ASSERT_TRUE(r) << r.error().brief();
  auto cone = (*r)->cone({0.0, 0.0, 5.0, 17});
  ASSERT_FALSE(cone);
  EXPECT_EQ(cone.error().code, ErrorCode::kNotFound);
  EXPECT_NE(cone.error().message.find(tmp.file("c4.fits")), std::string::npos)
      << cone.error().message;
  EXPECT_TRUE((*r)->cone({0.0, 80.0, 1.0, 17}));  // a cone away from that cell
}

TEST(HealpixDirCatalog, BuildErrors) {
  TempDir tmp;
  using core::ErrorCode;
  const std::vector<std::string> none;
  EXPECT_EQ(build_healpix_catalog(none, tmp.file("d"), {}).error().code,
            ErrorCode::kInvalidArgument);
  const auto csv = tmp.file("s.csv");
  std::ofstream(csv) << "ra,dec,mag\n1,2,3\n";
  const std::vector<std::string> inputs = {csv};
  std::ofstream(tmp.file("file")) << "x";
  auto r = build_healpix_catalog(inputs, tmp.file("file/dir"), {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_NE(r.error().message.find(tmp.file("file/dir")), std::string::npos);
  const std::vector<std::string> missing = {tmp.file("nope.csv")};
  r = build_healpix_catalog(missing, tmp.file("d"), {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_FALSE(fs::exists(tmp.file("d/index.json")));  // a failed build leaves no index
  HealpixBuildOptions bad;
  bad.nside = 48;
  EXPECT_EQ(build_healpix_catalog(inputs, tmp.file("d"), bad).error().code,
            ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace lvmagp::astrometry
