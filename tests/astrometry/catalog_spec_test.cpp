#include "astrometry/catalog_spec.hpp"

#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using testing::TempDir;
namespace fs = std::filesystem;
constexpr char kTycho2[] = "/usr/share/astrometry/index-tycho2-07.littleendian.fits";

TEST(OpenCatalog, Tycho2AndIndexSpecs) {
  EXPECT_EQ(open_catalog("tycho2:/nonexistent/t2.fits").error().code, core::ErrorCode::kNotFound);
  EXPECT_EQ(open_catalog("index:/nonexistent").error().code, core::ErrorCode::kNotFound);
  if (!fs::exists(kTycho2)) GTEST_SKIP() << kTycho2 << " not installed (scripts/setup.sh)";
  auto tycho2 = open_catalog("tycho2");
  ASSERT_TRUE(tycho2) << tycho2.error().brief();
  EXPECT_EQ((*tycho2)->name(), "tycho2");
  // No faint cut: the stars the hand-over to the synthetic sky would drop are there.
  auto cone = (*tycho2)->cone({83.8, -5.4, 2.0, 20});
  ASSERT_TRUE(cone);
  EXPECT_TRUE(std::any_of(cone->begin(), cone->end(), [](auto& s) { return s.mag > 11.0; }));
  auto index = open_catalog(std::string("index:") + kTycho2);
  ASSERT_TRUE(index);
  EXPECT_EQ((*index)->name(), std::string("index:") + kTycho2);
}

TEST(OpenCatalog, FilesByExtensionReadBackWhatWasWritten) {
  TempDir tmp;
  const auto stars = testing::random_stars(500, 41, 6.0, 17.0, 30.0);
  for (const char* name : {"gaia.fits", "gaia.csv"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(write_catalog_table(tmp.file(name), stars));
    auto catalog = open_catalog(tmp.file(name));
    ASSERT_TRUE(catalog) << catalog.error().brief();
    EXPECT_EQ((*catalog)->name(), fmt::format("{} (500 stars)", name));
    auto all = (*catalog)->cone({0.0, 0.0, 180.0, 30.0});
    ASSERT_TRUE(all);
    ASSERT_EQ(all->size(), stars.size());
    for (std::size_t i = 0; i < stars.size(); ++i) {
      EXPECT_EQ((*all)[i].id, stars[i].id);
      // 16 years there and back at ~30 mas/yr: far below 1 µas.
      EXPECT_LT(testing::separation_deg((*all)[i].ra_deg, (*all)[i].dec_deg, stars[i].ra_deg,
                                        stars[i].dec_deg) *
                    3.6e9,
                1.0);
      EXPECT_NEAR((*all)[i].pmra_mas_yr, stars[i].pmra_mas_yr, 1e-6);
      EXPECT_EQ((*all)[i].mag, stars[i].mag);
    }
  }
  std::ofstream(tmp.file("stars.ecsv")) << "# %ECSV 1.0\n# ---\nra dec mag\n1 2 3\n";
  std::ofstream(tmp.file("stars.txt")) << "1 2 3\n4 5 6\n";
  EXPECT_EQ((*open_catalog(tmp.file("stars.ecsv")))->name(), "stars.ecsv (1 stars)");
  EXPECT_EQ((*open_catalog(tmp.file("stars.txt")))->name(), "stars.txt (2 stars)");
}

TEST(OpenCatalog, DirectoriesAndBadSpecs) {
  TempDir tmp;
  using core::ErrorCode;
  EXPECT_EQ(open_catalog("").error().code, ErrorCode::kInvalidArgument);
  auto r = open_catalog(tmp.file("none.csv"));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find(tmp.file("none.csv")), std::string::npos);
  r = open_catalog(tmp.path());
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find("index.json"), std::string::npos) << r.error().message;
  const auto csv = tmp.file("s.csv");
  std::ofstream(csv) << "ra,dec,mag\n10,10,12\n";
  const std::vector<std::string> inputs = {csv};
  ASSERT_TRUE(build_healpix_catalog(inputs, tmp.file("hp"), {}));
  auto dir = open_catalog(tmp.file("hp"));
  ASSERT_TRUE(dir) << dir.error().brief();
  EXPECT_EQ((*dir)->name(), fmt::format("healpix:{} (nside 32)", tmp.file("hp")));
  EXPECT_EQ((*dir)->cone({10.0, 10.0, 0.1, 17})->size(), 1u);
}

}  // namespace
}  // namespace lvmagp::astrometry
