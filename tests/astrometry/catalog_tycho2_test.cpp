#include "astrometry/catalog_tycho2.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <chealpix.h>
#include <gtest/gtest.h>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using testing::separation_deg;

constexpr char kIndex[] = "/usr/share/astrometry/index-tycho2-07.littleendian.fits";
constexpr double kPi = 3.14159265358979323846;

std::shared_ptr<Tycho2Catalog> open_index() {
  auto catalog = Tycho2Catalog::open(kIndex);
  EXPECT_TRUE(catalog.has_value()) << catalog.error().brief();
  return catalog ? *catalog : nullptr;
}

#define REQUIRE_INDEX()                 \
  if (!std::filesystem::exists(kIndex)) \
  GTEST_SKIP() << kIndex                \
               << " not installed "     \
                  "(scripts/setup.sh)"

TEST(Tycho2Catalog, MissingFileIsNotFoundAndNamesIt) {
  auto r = Tycho2Catalog::open("/nonexistent/index-tycho2-99.fits");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find("/nonexistent/index-tycho2-99.fits"), std::string::npos);
}

TEST(Tycho2Catalog, CorruptFileIsAnErrorNamingIt) {
  const auto path = std::filesystem::temp_directory_path() / "lvmagp_catalog_corrupt_index.fits";
  {
    std::ofstream out(path, std::ios::binary);
    out << std::string(2880, 'x');  // one FITS block of garbage
  }
  auto r = Tycho2Catalog::open(path.string());
  std::filesystem::remove(path);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, core::ErrorCode::kIo);
  EXPECT_NE(r.error().message.find(path.string()), std::string::npos) << r.error().message;
}

TEST(Tycho2Catalog, HoldsTheStarsOfTheFileHeader) {
  REQUIRE_INDEX();
  auto catalog = open_index();
  ASSERT_TRUE(catalog);
  // NSTARS = 1871011 in the primary header of the Debian file (read with astropy).
  EXPECT_EQ(catalog->size(), 1871011u);
  EXPECT_EQ(catalog->name(), "tycho2");
}

struct KnownStar {
  const char* name;
  double ra_deg;  // SIMBAD, ICRS, epoch J2000
  double dec_deg;
  double v_mag;  // SIMBAD V
};

TEST(Tycho2Catalog, KnownStarsAtTheirJ2000Positions) {
  REQUIRE_INDEX();
  auto catalog = open_index();
  ASSERT_TRUE(catalog);
  // Betelgeuse: 05 55 10.30536 +07 24 25.4304. Barnard's star: 17 57 48.49803 +04 41 36.2072;
  // its 10.4"/yr proper motion makes it a test of the epoch (J1991.25 would put it 90" off).
  // Rigel 05 14 32.27210 -08 12 05.8981, Deneb 20 41 25.91514 +45 16 49.2197, HD 1 00 05 08.83
  // +67 50 24.0 (0.1" rounding).
  for (const KnownStar& k : {KnownStar{"Betelgeuse", 88.79293900, 7.40706400, 0.42},
                             KnownStar{"Rigel", 78.63446707, -8.20163836, 0.13},
                             KnownStar{"Deneb", 310.35797975, 45.28033881, 1.25},
                             KnownStar{"Barnard's star", 269.45207513, 4.69339089, 9.51},
                             KnownStar{"HD 1", 1.28679167, 67.84000000, 7.42}}) {
    auto r = catalog->cone({k.ra_deg, k.dec_deg, 10.0 / 3600.0, 20.0});
    ASSERT_TRUE(r) << k.name;
    ASSERT_EQ(r->size(), 1u) << k.name;
    const auto& s = r->front();
    // < 1": the index's quantised unit vectors (0.1 mas) plus Tycho-2's own errors; Betelgeuse's
    // 0.27" is its 30 mas/yr proper motion times 8.75 yr (a Hipparcos-epoch position).
    EXPECT_LT(separation_deg(s.ra_deg, s.dec_deg, k.ra_deg, k.dec_deg) * 3600.0, 1.0) << k.name;
    // VT differs from Johnson V by up to ~0.35 mag (red stars; Betelgeuse is also variable) and
    // Tycho photometry of the brightest stars is poor (Rigel: VT 0.28 for V 0.13).
    EXPECT_NEAR(s.mag, k.v_mag, 0.45) << k.name;
    EXPECT_EQ(source_of(s.id), CatalogSource::kTycho2);
  }
}

TEST(Tycho2Catalog, BrightestStarsAreAbsent) {
  REQUIRE_INDEX();
  // Sirius (06 45 08.917 -16 42 58.02) and Vega (18 36 56.336 +38 47 01.28) are in Tycho-2's
  // Supplement 1, which the index omits: renderers must not expect them (documented, Note 3).
  auto catalog = open_index();
  EXPECT_TRUE(catalog->cone({101.28715, -16.71612, 0.05, 20})->empty());
  EXPECT_TRUE(catalog->cone({279.23473, 38.78369, 0.05, 20})->empty());
}

TEST(Tycho2Catalog, ConeIsDeterministicAndInsideTheQuery) {
  REQUIRE_INDEX();
  auto catalog = open_index();
  const ConeQuery q{83.8, -5.4, 2.0, 11.0};  // Orion
  auto a = catalog->cone(q);
  auto b = catalog->cone(q);
  ASSERT_TRUE(a && b);
  ASSERT_GT(a->size(), 50u);
  ASSERT_EQ(a->size(), b->size());
  for (std::size_t i = 0; i < a->size(); ++i) {
    EXPECT_TRUE(testing::same_star((*a)[i], (*b)[i]));
    EXPECT_LE(separation_deg((*a)[i], q), q.radius_deg + 1e-9);
    EXPECT_LE((*a)[i].mag, q.mag_limit);
    if (i > 0) {
      EXPECT_LT((*a)[i - 1].id, (*a)[i].id);
    }
  }
}

TEST(Tycho2Catalog, NoSeamAtRaZeroOrThePoles) {
  REQUIRE_INDEX();
  auto catalog = open_index();
  EXPECT_EQ(testing::compare_with_union(*catalog, {0.0, -10.0, 1.0, 20},
                                        {{359.3, -10.0, 1.25, 20}, {0.7, -10.0, 1.25, 20}}),
            "");
  EXPECT_EQ(
      testing::compare_with_union(
          *catalog, {0.0, 90.0, 1.0, 20},
          {{0, 89.4, 1.0, 20}, {90, 89.4, 1.0, 20}, {180, 89.4, 1.0, 20}, {270, 89.4, 1.0, 20}}),
      "");
}

TEST(Tycho2Catalog, FaintLimitDropsTheHandOverRange) {
  REQUIRE_INDEX();
  auto cut = Tycho2Catalog::open(kIndex, 10.0);
  ASSERT_TRUE(cut);
  auto all = open_index()->cone({250, 30, 1.5, 20});
  auto bright = (*cut)->cone({250, 30, 1.5, 20});
  ASSERT_TRUE(all && bright);
  std::size_t expected = 0;
  for (const auto& s : *all) expected += s.mag < 10.0 ? 1 : 0;
  EXPECT_EQ(bright->size(), expected);
  EXPECT_LT(bright->size(), all->size());
  for (const auto& s : *bright) EXPECT_LT(s.mag, 10.0);
}

TEST(Tycho2Catalog, BadQueriesAreErrors) {
  REQUIRE_INDEX();
  auto catalog = open_index();
  EXPECT_FALSE(catalog->cone({0, 95, 0.5, 17}));
  EXPECT_FALSE(catalog->cone({0, 0, 0, 17}));
  EXPECT_FALSE(catalog->cone({0, 0, -0.5, 17}));
  EXPECT_FALSE(catalog->cone({std::nan(""), 0, 0.5, 17}));
}

TEST(Tycho2Catalog, CompleteToTheHandOverMagnitude) {
  REQUIRE_INDEX();
  // The index keeps at most the 10 brightest stars per HEALPix cell at nside 156 (CUTNSIDE and
  // CUTNSWEP in its header), so a cell with 10 stars is complete only to its faintest. Fewer than
  // 0.1% of the 292032 cells may be complete only to a magnitude below kTycho2IndexCompleteMag
  // (measured: 136, all near the Galactic plane).
  auto all = open_index()->cone({0, 0, 180, 99});
  ASSERT_TRUE(all);
  std::map<long, std::pair<int, double>> cells;  // count, faintest
  for (const auto& s : *all) {
    long p = 0;
    ang2pix_ring(156, (90.0 - s.dec_deg) * kPi / 180.0, s.ra_deg * kPi / 180.0, &p);
    auto& [n, faintest] = cells[p];
    ++n;
    faintest = std::max(faintest, s.mag);
  }
  int full = 0;
  int truncated_early = 0;
  for (const auto& [p, c] : cells) {
    EXPECT_LE(c.first, 10) << "cell " << p;  // the uniformization cap, checked independently
    if (c.first == 10) {
      ++full;
      if (c.second < kTycho2IndexCompleteMag) ++truncated_early;
    }
  }
  EXPECT_EQ(full, 89088);  // SWEEP10 in the header: stars added in the 10th sweep
  EXPECT_LT(truncated_early, 292032 / 1000);
}

}  // namespace
}  // namespace lvmagp::astrometry
