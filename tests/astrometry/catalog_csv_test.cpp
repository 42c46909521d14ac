#include "astrometry/catalog_csv.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("lvmagp_catalog_csv_" + name);
  std::ofstream(path) << text;
  return path.string();
}

TEST(CsvCatalog, ReadsColumnsByNameInAnyOrder) {
  // A Gaia-like extract: extra columns, different order, a comment, an empty pm field.
  const auto path = write_temp("gaia.csv",
                               "# Gaia DR3 extract\n"
                               "source_id,phot_g_mean_mag,dec,ra,pmdec,pmra,parallax\n"
                               "42,12.5,-30.0,10.0,-3.5,2.25,1.0\n"
                               "7,16.0,-30.1,10.05,,,0.1\n"
                               "99,15.0,-35.0,10.0,0,0,0\n");
  CsvCatalogOptions o;
  o.mag_column = "phot_g_mean_mag";
  auto catalog = CsvCatalog::open(path, o);
  std::filesystem::remove(path);
  ASSERT_TRUE(catalog) << catalog.error().brief();
  EXPECT_EQ((*catalog)->size(), 3u);
  auto r = (*catalog)->cone({10.0, -30.0, 0.5, 17});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->size(), 2u);                                     // the Dec -35 star is 5 deg away
  EXPECT_EQ((*r)[0].id, make_star_id(CatalogSource::kCsv, 7));  // sorted by id
  EXPECT_EQ((*r)[0].pmra_mas_yr, 0.0);
  const auto& s = (*r)[1];
  EXPECT_EQ(s.id, make_star_id(CatalogSource::kCsv, 42));
  EXPECT_EQ(s.ra_deg, 10.0);
  EXPECT_EQ(s.dec_deg, -30.0);
  EXPECT_EQ(s.mag, 12.5);
  EXPECT_EQ(s.pmra_mas_yr, 2.25);
  EXPECT_EQ(s.pmdec_mas_yr, -3.5);
  EXPECT_EQ((*catalog)->cone({10.0, -30.0, 0.5, 13})->size(), 1u);
  EXPECT_FALSE((*catalog)->cone({10.0, 95.0, 0.5, 13}));
}

TEST(CsvCatalog, RaZeroWrapsAndRowIdsWithoutIdColumn) {
  const auto path = write_temp("wrap.csv", "ra,dec,mag\n359.95,0,10\n0.05,0,11\n180,0,12\n");
  auto catalog = CsvCatalog::open(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(catalog);
  auto r = (*catalog)->cone({0.0, 0.0, 0.1, 17});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].id, make_star_id(CatalogSource::kCsv, 0));
  EXPECT_EQ((*r)[1].id, make_star_id(CatalogSource::kCsv, 1));
}

TEST(CsvCatalog, ErrorsNameFileLineAndColumn) {
  EXPECT_EQ(CsvCatalog::open("/nonexistent/stars.csv").error().code, core::ErrorCode::kNotFound);
  const auto no_mag = write_temp("nomag.csv", "ra,dec,g\n1,2,3\n");
  auto r = CsvCatalog::open(no_mag);
  std::filesystem::remove(no_mag);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("'mag'"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find(no_mag), std::string::npos);
  const auto bad = write_temp("bad.csv", "ra,dec,mag\n1,2,3\n1,abc,3\n");
  r = CsvCatalog::open(bad);
  std::filesystem::remove(bad);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("line 3"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("'dec' = 'abc'"), std::string::npos) << r.error().message;
  const auto range = write_temp("range.csv", "ra,dec,mag\n1,95,3\n");
  r = CsvCatalog::open(range);
  std::filesystem::remove(range);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("Dec 95"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace lvmagp::astrometry
