#include "astrometry/catalog_table.hpp"

#include <cmath>
#include <fstream>
#include <limits>

#include <erfa.h>
#include <fitsio.h>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using testing::TempDir;
constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

// A FITS binary table with the given double columns (NaN = null), written with bare cfitsio.
void write_fits_columns(const std::string& path, const std::vector<std::string>& names,
                        const std::vector<std::vector<double>>& columns) {
  int status = 0;
  fitsfile* f = nullptr;
  fits_create_file(&f, ("!" + path).c_str(), &status);
  std::vector<char*> ttype, tform;
  std::vector<std::string> forms(names.size(), "1D");
  for (std::size_t i = 0; i < names.size(); ++i) {
    ttype.push_back(const_cast<char*>(names[i].c_str()));
    tform.push_back(forms[i].data());
  }
  fits_create_tbl(f, BINARY_TBL, 0, static_cast<int>(names.size()), ttype.data(), tform.data(),
                  nullptr, "GAIA", &status);
  for (std::size_t i = 0; i < columns.size(); ++i) {
    fits_write_col(f, TDOUBLE, static_cast<int>(i) + 1, 1, 1,
                   static_cast<LONGLONG>(columns[i].size()), const_cast<double*>(columns[i].data()),
                   &status);
  }
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0) << "cfitsio status " << status;
}

// Hand-placed stars: RA near 0 and 360, both poles, a fast star, a still one, Gaia-sized ids.
std::vector<CatalogStar> hand_placed() {
  auto id = [](std::uint64_t local) { return make_star_id(CatalogSource::kTable, local); };
  return {{id(4295806720ULL), 0.0, 0.0, 0.0, 0.0, 12.25},
          {id(7), 359.9999999, -45.5, 12.5, -7.25, 15.5},
          {id(123456789012345ULL), 88.79293900, 7.40706400, 27.54, 11.30, 0.42},
          {id(99), 269.45207513, 4.69339089, -801.551, 10362.394, 9.51},
          {id(3), 45.0, 89.999, 100.0, -50.0, 16.75},
          {id(4), 200.0, -89.999, -30.0, 20.0, 17.0}};
}

void expect_same_stars(const std::vector<CatalogStar>& got, const std::vector<CatalogStar>& want,
                       double tol_mas) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(got[i].id, want[i].id);
    EXPECT_LT(
        testing::separation_deg(got[i].ra_deg, got[i].dec_deg, want[i].ra_deg, want[i].dec_deg) *
            3.6e6,
        tol_mas);
    EXPECT_GE(got[i].ra_deg, 0.0);
    EXPECT_LT(got[i].ra_deg, 360.0);
    EXPECT_NEAR(got[i].pmra_mas_yr, want[i].pmra_mas_yr, 0.03);
    EXPECT_NEAR(got[i].pmdec_mas_yr, want[i].pmdec_mas_yr, 0.03);
    EXPECT_EQ(got[i].mag, want[i].mag);
  }
}

TEST(CatalogTable, WrittenTablesReadBackToTheSameStars) {
  TempDir dir;
  const auto stars = hand_placed();
  for (const char* name : {"stars.fits", "stars.fits.gz", "stars.csv"}) {
    SCOPED_TRACE(name);
    const auto path = dir.file(name);
    ASSERT_TRUE(write_catalog_table(path, stars));
    auto table = read_star_table(path);
    ASSERT_TRUE(table) << table.error().brief();
    EXPECT_EQ(table->rows, stars.size());
    EXPECT_EQ(table->skipped, 0u);
    EXPECT_TRUE(table->has_id_column);
    // Barnard's star went to 2016 and back: 0.1 mas (catalog.hpp, propagate_star); the others
    // move less than 1" and come back to 1e-6 mas.
    expect_same_stars(table->stars, stars, 0.2);
    // At J2000 there is no propagation: bit for bit.
    ASSERT_TRUE(write_catalog_table(path, stars, kCatalogEpochYr));
    table = read_star_table(path);
    ASSERT_TRUE(table);
    for (std::size_t i = 0; i < stars.size(); ++i) {
      EXPECT_TRUE(testing::same_star(table->stars[i], stars[i])) << i;
    }
  }
  EXPECT_EQ(write_catalog_table(dir.file("stars.txt"), stars).error().code,
            core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(write_catalog_table("/nonexistent/dir/stars.csv", stars).error().code,
            core::ErrorCode::kIo);
}

TEST(CatalogTable, EcsvHonoursItsDelimiterAndNulls) {
  TempDir dir;
  const std::string header =
      "# %ECSV 1.0\n# ---\n# datatype:\n# - {name: source_id, datatype: int64}\n"
      "# - {name: ra, datatype: float64}\n# - {name: dec, datatype: float64}\n"
      "# - {name: pmra, datatype: float64}\n# - {name: phot_g_mean_mag, datatype: float32}\n";
  // The ECSV default delimiter is a space; nulls are "" there.
  write_text(dir.file("space.ecsv"), header +
                                         "# schema: astropy-2.0\nsource_id ra dec pmra "
                                         "phot_g_mean_mag\n11 10.5 -20.25 \"\" 12.5\n"
                                         "12 10.75 -20.5 3.5 \"\"\n13 \"\" -20.5 3.5 14\n");
  write_text(dir.file("comma.ecsv"), header +
                                         "# delimiter: ','\nsource_id,ra,dec,pmra,phot_g_mean_mag\n"
                                         "11,10.5,-20.25,,12.5\n12,10.75,-20.5,3.5,\n");
  for (const char* name : {"space.ecsv", "comma.ecsv"}) {
    SCOPED_TRACE(name);
    TableReadOptions options;
    options.ref_epoch_yr = kCatalogEpochYr;
    auto table = read_star_table(dir.file(name), options);
    ASSERT_TRUE(table) << table.error().brief();
    EXPECT_EQ(table->format, TableFormat::kEcsv);
    ASSERT_EQ(table->stars.size(), 1u);
    EXPECT_EQ(table->skipped, table->rows - 1);  // null mag, null RA
    const auto& s = table->stars[0];
    EXPECT_EQ(s.id, make_star_id(CatalogSource::kTable, 11));
    EXPECT_EQ(s.ra_deg, 10.5);
    EXPECT_EQ(s.dec_deg, -20.25);
    EXPECT_EQ(s.pmra_mas_yr, 0.0);  // null pm reads as 0
    EXPECT_EQ(s.mag, 12.5);
  }
}

TEST(CatalogTable, PlainTablesWithAndWithoutAHeader) {
  TempDir dir;
  write_text(dir.file("bare.txt"), "# my stars\n10.0 -30.0 12.5\n\n10.1\t-30.1  13.0\n");
  write_text(dir.file("bare_pm.dat"), "10.0,-30.0,12.5,1.5,-2.5\n10.1,-30.1,13.0,0,0\n");
  write_text(dir.file("named.txt"), "RA   DEC   Mag  pmRA pmDEC\n10.0 -30.0 12.5 1.5 -2.5\n");
  TableReadOptions options;
  options.ref_epoch_yr = kCatalogEpochYr;
  for (const char* name : {"bare.txt", "bare_pm.dat", "named.txt"}) {
    SCOPED_TRACE(name);
    auto table = read_star_table(dir.file(name), options);
    ASSERT_TRUE(table) << table.error().brief();
    EXPECT_EQ(table->format, TableFormat::kPlain);
    ASSERT_GE(table->stars.size(), 1u);
    const auto& s = table->stars[0];
    EXPECT_EQ(s.id, make_star_id(CatalogSource::kTable, 0));  // the data row
    EXPECT_EQ(s.ra_deg, 10.0);
    EXPECT_EQ(s.dec_deg, -30.0);
    EXPECT_EQ(s.mag, 12.5);
    const bool has_pm = std::string(name) != "bare.txt";
    EXPECT_EQ(s.pmra_mas_yr, has_pm ? 1.5 : 0.0);
    EXPECT_EQ(s.pmdec_mas_yr, has_pm ? -2.5 : 0.0);
  }
  EXPECT_EQ(read_star_table(dir.file("bare.txt"), options)->stars[1].dec_deg, -30.1);
}

TEST(CatalogTable, GaiaPositionsAt2016ArePropagatedToJ2000LikeErfa) {
  TempDir dir;
  // Barnard's star as Gaia DR3 lists it (epoch 2016.0), once with a ref_epoch column and once
  // without (the option's default, 2016.0).
  const double ra = 269.44850252543, dec = 4.73942005111, pmra = -801.551, pmdec = 10362.394;
  write_text(dir.file("with.csv"),
             fmt::format("source_id,ra,dec,pmra,pmdec,parallax,"
                         "phot_g_mean_mag,ref_epoch\n"
                         "4472832130942575872,{},{},{},{},546.97,8.19,2016.0\n",
                         ra, dec, pmra, pmdec));
  write_fits_columns(dir.file("without.fits"), {"RA", "DEC", "PMRA", "PMDEC", "PHOT_G_MEAN_MAG"},
                     {{ra}, {dec}, {pmra}, {pmdec}, {8.19}});
  // ERFA: 2016.0 back to J2000.0, zero radial velocity (parallax 1", see catalog_test.cpp).
  const double d2r = kPi / 180.0, mas = d2r / 3.6e6;
  double ra2, dec2, pmr2, pmd2, px2, rv2;
  ASSERT_EQ(
      eraStarpm(ra * d2r, dec * d2r, pmra * mas / std::cos(dec * d2r), pmdec * mas, 1.0, 0.0,
                2451545.0, 16 * 365.25, 2451545.0, 0.0, &ra2, &dec2, &pmr2, &pmd2, &px2, &rv2),
      0);
  for (const char* name : {"with.csv", "without.fits"}) {
    SCOPED_TRACE(name);
    auto table = read_star_table(dir.file(name));
    ASSERT_TRUE(table) << table.error().brief();
    ASSERT_EQ(table->stars.size(), 1u);
    const auto& s = table->stars[0];
    const double miss_mas =
        testing::separation_deg(s.ra_deg, s.dec_deg, eraAnp(ra2) / d2r, dec2 / d2r) * 3.6e6;
    EXPECT_LT(miss_mas, 1.0);
    EXPECT_NEAR(s.pmdec_mas_yr, pmd2 / mas, 1e-3);
    EXPECT_NEAR(s.pmra_mas_yr, pmr2 * std::cos(dec2) / mas, 1e-3);
    // 16 years of 10.4"/yr: the J2000 place is 166" from the 2016 one.
    EXPECT_NEAR(testing::separation_deg(s.ra_deg, s.dec_deg, ra, dec) * 3600.0, 166.0, 1.0);
  }
}

TEST(CatalogTable, FitsNullsConfigurableNamesAndSkippedRows) {
  TempDir dir;
  const auto path = dir.file("vizier.fits");
  // Vizier-style names, picked by the options; a two-parameter source (NaN pm), a NaN mag and a
  // NaN position.
  write_fits_columns(path, {"RA_ICRS", "DE_ICRS", "Gmag", "pmRA", "pmDE", "Source"},
                     {{10.0, 10.1, 10.2, kNaN},
                      {-5.0, -5.1, -5.2, -5.3},
                      {12.0, 13.0, kNaN, 14.0},
                      {kNaN, 2.0, 3.0, 4.0},
                      {kNaN, -2.0, -3.0, -4.0},
                      {101, 102, 103, 104}});
  TableReadOptions options;
  options.columns.ra = {"ra", "ra_icrs"};
  options.columns.dec = {"de_icrs"};
  options.columns.mag = {"gmag"};
  options.columns.pmdec = {"pmde"};
  options.columns.id = {"source"};
  options.ref_epoch_yr = kCatalogEpochYr;
  auto catalog = TableCatalog::open(path, options);
  ASSERT_TRUE(catalog) << catalog.error().brief();
  EXPECT_EQ((*catalog)->size(), 2u);
  EXPECT_EQ((*catalog)->skipped_rows(), 2u);
  EXPECT_EQ((*catalog)->name(), "vizier.fits (2 stars)");
  auto cone = (*catalog)->cone({10.0, -5.0, 1.0, 20.0});
  ASSERT_TRUE(cone);
  ASSERT_EQ(cone->size(), 2u);
  EXPECT_EQ((*cone)[0].id, make_star_id(CatalogSource::kTable, 101));
  EXPECT_EQ((*cone)[0].pmra_mas_yr, 0.0);
  EXPECT_EQ((*cone)[1].pmra_mas_yr, 2.0);
  EXPECT_EQ((*cone)[1].pmdec_mas_yr, -2.0);
}

TEST(CatalogTable, ConeAnswersLikeABruteForceScan) {
  const auto stars = testing::random_stars(100000, 11, 5.0, 18.0, 0.0);
  auto catalog = TableCatalog::from_stars(stars, "random");
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int ambiguous = 0;
  std::vector<ConeQuery> queries = {{0.0, 0.0, 0.5, 17},   {359.9, 30.0, 1.0, 17},
                                    {10.0, 90.0, 2.0, 17}, {200.0, -89.9, 0.3, 17},
                                    {33.0, 12.0, 60.0, 9}, {100.0, -20.0, 180.0, 6}};
  for (int i = 0; i < 30; ++i) {
    queries.push_back({360.0 * u(rng), std::asin(2 * u(rng) - 1) * 180 / kPi, 0.01 + 3.0 * u(rng),
                       10.0 + 8.0 * u(rng)});
  }
  for (const auto& q : queries) {
    SCOPED_TRACE(
        fmt::format("cone {} {} r {} mag {}", q.ra_deg, q.dec_deg, q.radius_deg, q.mag_limit));
    auto got = catalog->cone(q);
    ASSERT_TRUE(got);
    const auto want = testing::brute_force_cone(stars, q, &ambiguous);
    auto inside = testing::brute_force_cone(*got, q, nullptr);
    ASSERT_EQ(inside.size(), want.size());
    EXPECT_LE(got->size() - inside.size(), 2u);  // only border stars may differ
    for (std::size_t k = 0; k < want.size(); ++k) {
      EXPECT_TRUE(testing::same_star(inside[k], want[k]));
    }
    EXPECT_TRUE(
        std::is_sorted(got->begin(), got->end(), [](auto& a, auto& b) { return a.id < b.id; }));
  }
  EXPECT_FALSE(catalog->cone({0.0, 91.0, 1.0, 17}));
}

TEST(CatalogTable, BadInputNamesTheFileAndColumn) {
  TempDir dir;
  auto error_of = [&](const std::string& name, const std::string& text) {
    const auto path = dir.file(name);
    if (!text.empty()) write_text(path, text);
    auto r = read_star_table(path);
    EXPECT_FALSE(r) << name;
    if (r) return core::Error{};
    EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
    return r.error();
  };
  using core::ErrorCode;
  EXPECT_EQ(error_of("missing.csv", "").code, ErrorCode::kNotFound);
  auto e = error_of("nora.csv", "ra_x,dec,phot_g_mean_mag\n1,2,3\n");
  EXPECT_EQ(e.code, ErrorCode::kParse);
  EXPECT_NE(e.message.find("'ra'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("ra_x"), std::string::npos) << e.message;  // the columns it has
  e = error_of("nomag.csv", "ra,dec,g\n1,2,3\n");
  EXPECT_NE(e.message.find("'phot_g_mean_mag', 'mag'"), std::string::npos) << e.message;
  e = error_of("text.csv", "ra,dec,mag\n1,2,3\n1,two,3\n");
  EXPECT_EQ(e.code, ErrorCode::kParse);
  EXPECT_NE(e.message.find("line 3: column 'dec' = 'two'"), std::string::npos) << e.message;
  e = error_of("parallax.csv", "ra,dec,mag,parallax\n1,2,3,x\n");
  EXPECT_NE(e.message.find("'parallax' = 'x'"), std::string::npos) << e.message;
  e = error_of("id.csv", "ra,dec,mag,source_id\n1,2,3,-5\n");
  EXPECT_NE(e.message.find("'source_id' = '-5'"), std::string::npos) << e.message;
  e = error_of("ra.csv", "ra,dec,mag\n360.5,2,3\n");
  EXPECT_NE(e.message.find("RA 360.5"), std::string::npos) << e.message;
  e = error_of("dec.txt", "1 -91 3\n");
  EXPECT_NE(e.message.find("line 1: RA 1 / Dec -91"), std::string::npos) << e.message;
  e = error_of("short.txt", "1 2\n");
  EXPECT_NE(e.message.find("RA Dec mag"), std::string::npos) << e.message;
  e = error_of("epoch.csv", "ra,dec,mag,ref_epoch\n1,2,3,16\n");
  EXPECT_NE(e.message.find("ref_epoch 16"), std::string::npos) << e.message;
  EXPECT_EQ(error_of("empty.csv", "# nothing\n").code, ErrorCode::kParse);
  // FITS: garbage, an image only, a table without Dec.
  e = error_of("garbage.fits", std::string(2880, 'x'));
  EXPECT_EQ(e.code, ErrorCode::kIo);
  {
    int status = 0;
    fitsfile* f = nullptr;
    long size[2] = {4, 4};
    fits_create_file(&f, ("!" + dir.file("image.fits")).c_str(), &status);
    fits_create_img(f, FLOAT_IMG, 2, size, &status);
    fits_close_file(f, &status);
  }
  e = error_of("image.fits", "");
  EXPECT_EQ(e.code, ErrorCode::kParse);
  EXPECT_NE(e.message.find("no binary table"), std::string::npos) << e.message;
  write_fits_columns(dir.file("nodec.fits"), {"ra", "mag"}, {{1.0}, {2.0}});
  e = error_of("nodec.fits", "");
  EXPECT_NE(e.message.find("no Dec column (looked for 'dec')"), std::string::npos) << e.message;
  TableReadOptions bad;
  bad.ref_epoch_yr = kNaN;
  EXPECT_EQ(read_star_table(dir.file("ra.csv"), bad).error().code, ErrorCode::kInvalidArgument);
}

TEST(CatalogTable, FormatsByExtension) {
  EXPECT_EQ(format_of_path("a.fits"), TableFormat::kFits);
  EXPECT_EQ(format_of_path("a.FIT"), TableFormat::kFits);
  EXPECT_EQ(format_of_path("a.fits.gz"), TableFormat::kFits);
  EXPECT_EQ(format_of_path("a.fits.fz"), TableFormat::kFits);
  EXPECT_EQ(format_of_path("a.csv"), TableFormat::kCsv);
  EXPECT_EQ(format_of_path("a.ecsv"), TableFormat::kEcsv);
  EXPECT_EQ(format_of_path("a.txt"), TableFormat::kPlain);
  EXPECT_EQ(format_of_path("stars"), TableFormat::kPlain);
  EXPECT_TRUE(TableReadOptions{}.validate());
}

}  // namespace
}  // namespace lvmagp::astrometry
