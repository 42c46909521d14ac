#include "astrometry/catalog_index.hpp"

#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "astrometry/catalog_table.hpp"
#include "astrometry/catalog_tycho2.hpp"
#include "astrometry/index_builder.hpp"
#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using testing::TempDir;
namespace fs = std::filesystem;
constexpr char kTycho2[] = "/usr/share/astrometry/index-tycho2-07.littleendian.fits";

TEST(IndexCatalog, DebiansTycho2FileReadsLikeTycho2Catalog) {
  if (!fs::exists(kTycho2)) GTEST_SKIP() << kTycho2 << " not installed (scripts/setup.sh)";
  auto index = IndexCatalog::open(kTycho2);
  ASSERT_TRUE(index) << index.error().brief();
  auto tycho2 = Tycho2Catalog::open(kTycho2);
  ASSERT_TRUE(tycho2);
  EXPECT_EQ((*index)->name(), std::string("index:") + kTycho2);
  EXPECT_EQ((*index)->file_count(), 1u);
  EXPECT_EQ((*index)->files_open(), 0u);  // opened at the first cone
  for (const ConeQuery& q : {ConeQuery{83.8, -5.4, 1.0, 12}, ConeQuery{0.0, 89.9, 0.5, 12},
                             ConeQuery{266.4, -29.0, 0.4, 11}}) {
    auto got = (*index)->cone(q);
    auto want = (*tycho2)->cone(q);
    ASSERT_TRUE(got && want);
    ASSERT_EQ(got->size(), want->size());
    ASSERT_GT(got->size(), 0u);
    for (std::size_t i = 0; i < got->size(); ++i) {
      // Same file, same rows: ids differ only in the source bits (file 0).
      EXPECT_EQ((*got)[i].id & 0xffffffffu, (*want)[i].id & 0xffffffffu);
      EXPECT_EQ(source_of((*got)[i].id), CatalogSource::kIndex);
      EXPECT_EQ((*got)[i].ra_deg, (*want)[i].ra_deg);
      EXPECT_EQ((*got)[i].dec_deg, (*want)[i].dec_deg);
      EXPECT_EQ((*got)[i].mag, (*want)[i].mag);
    }
  }
  EXPECT_EQ((*index)->files_open(), 1u);
}

TEST(IndexCatalog, OwnIndexFilesGiveBackTheirStarsOnce) {
  auto program = find_program("build-astrometry-index", std::nullopt, "astrometry.net");
  if (!program) GTEST_SKIP() << program.error().brief();
  TempDir tmp;
  // 400 stars in a 1-degree cone: sparse enough that the index keeps every one (at most a few
  // per 4' uniformisation cell against its 10).
  const ConeQuery patch{150.0, 20.0, 1.0, 20};
  const auto stars = testing::random_stars(400, 31, 8.0, 16.0, 0.0, &patch);
  auto catalog = TableCatalog::from_stars(stars, "test");
  IndexBuildOptions options;
  options.cache_dir = tmp.path();
  options.scales = {2, 3};  // two files that hold the same stars
  auto built = patch_index(*catalog, {core::Angle::from_deg(150.0), core::Angle::from_deg(20.0)},
                           1.0, options);
  ASSERT_TRUE(built) << built.error().brief();
  ASSERT_EQ(built->files.size(), 2u);

  auto index = IndexCatalog::open(built->dir);
  ASSERT_TRUE(index) << index.error().brief();
  EXPECT_EQ((*index)->file_count(), 2u);
  const ConeQuery q{150.2, 20.1, 0.6, 20};
  auto got = (*index)->cone(q);
  ASSERT_TRUE(got) << got.error().brief();
  const auto want = testing::brute_force_cone(stars, q, nullptr);
  ASSERT_EQ(got->size(), want.size());
  for (const auto& w : want) {
    // The nearest star of the index; the kd-tree quantises positions to ~0.1 mas and the
    // builder's table stores MAG as a float.
    const auto it = std::min_element(got->begin(), got->end(), [&](auto& a, auto& b) {
      return testing::separation_deg(a.ra_deg, a.dec_deg, w.ra_deg, w.dec_deg) <
             testing::separation_deg(b.ra_deg, b.dec_deg, w.ra_deg, w.dec_deg);
    });
    EXPECT_LT(testing::separation_deg(it->ra_deg, it->dec_deg, w.ra_deg, w.dec_deg) * 3.6e6, 1.0);
    EXPECT_NEAR(it->mag, w.mag, 1e-5);
    EXPECT_EQ(it->pmra_mas_yr, 0.0);
  }
  // One file alone gives the same stars.
  auto one = IndexCatalog::open(built->files[0]);
  ASSERT_TRUE(one);
  EXPECT_EQ((*one)->cone(q)->size(), want.size());
  // A magnitude column that is not there: the file and the names tried.
  IndexCatalogOptions bad;
  bad.mag_columns = {"J_MAG", "K_MAG"};
  auto no_mag = IndexCatalog::open(built->files[0], bad);
  ASSERT_TRUE(no_mag);
  auto r = (*no_mag)->cone(q);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kParse);
  EXPECT_NE(r.error().message.find(built->files[0]), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("J_MAG, K_MAG"), std::string::npos) << r.error().message;
}

TEST(IndexCatalog, BadPathsNameTheFile) {
  TempDir tmp;
  using core::ErrorCode;
  auto r = IndexCatalog::open(tmp.file("none.fits"));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find(tmp.file("none.fits")), std::string::npos);
  r = IndexCatalog::open(tmp.path());  // no *.fits in it
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  std::ofstream(tmp.file("junk.fits")) << std::string(2880, 'x');
  r = IndexCatalog::open(tmp.path());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_NE(r.error().message.find(tmp.file("junk.fits")), std::string::npos);
  // A FITS table that is not an index: found when a cone needs it.
  fs::remove(tmp.file("junk.fits"));
  const std::vector<CatalogStar> stars = {{1, 10.0, 10.0, 0, 0, 12}};
  ASSERT_TRUE(write_catalog_table(tmp.file("table.fits"), stars));
  r = IndexCatalog::open(tmp.path());
  ASSERT_TRUE(r) << r.error().brief();
  auto cone = (*r)->cone({10.0, 10.0, 1.0, 17});
  ASSERT_FALSE(cone);
  EXPECT_EQ(cone.error().code, ErrorCode::kIo);
  EXPECT_NE(cone.error().message.find(tmp.file("table.fits")), std::string::npos);
  IndexCatalogOptions bad;
  bad.duplicate_radius_arcsec = -1;
  EXPECT_EQ(IndexCatalog::open(tmp.path(), bad).error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace lvmagp::astrometry
