#include "astrometry/catalog.hpp"

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

constexpr char kIndex[] = "/usr/share/astrometry/index-tycho2-07.littleendian.fits";

TEST(ConeQuery, DefaultIsValid) {
  EXPECT_TRUE(validate(ConeQuery{}));
}

TEST(ConeQuery, BadValuesNameFieldAndValue) {
  struct Case {
    ConeQuery query;
    const char* needle;
  };
  for (const Case& c :
       {Case{{0, 95, 0.5, 17}, "dec_deg 95"}, Case{{0, -91, 0.5, 17}, "dec_deg -91"},
        Case{{0, 0, 0, 17}, "radius_deg 0"}, Case{{0, 0, -2, 17}, "radius_deg -2"},
        Case{{0, 0, 200, 17}, "radius_deg 200"}, Case{{NAN, 0, 0.5, 17}, "ra_deg nan"},
        Case{{0, NAN, 0.5, 17}, "dec_deg nan"}, Case{{0, 0, NAN, 17}, "radius_deg nan"},
        Case{{0, 0, 0.5, NAN}, "mag_limit"}}) {
    auto status = validate(c.query);
    ASSERT_FALSE(status) << c.needle;
    EXPECT_EQ(status.error().code, core::ErrorCode::kInvalidArgument);
    EXPECT_NE(status.error().message.find(c.needle), std::string::npos) << status.error().message;
  }
  // Edges that are valid: the poles, a full-sky radius, RA outside [0, 360) (taken modulo 360).
  EXPECT_TRUE(validate(ConeQuery{0, 90, 180, 17}));
  EXPECT_TRUE(validate(ConeQuery{-10, -90, 0.1, 17}));
  EXPECT_TRUE(validate(ConeQuery{370, 0, 0.1, 17}));
}

// A fixed list of stars, for testing CombinedCatalog without files.
class ListCatalog final : public Catalog {
 public:
  ListCatalog(std::string name, std::vector<CatalogStar> stars)
      : name_(std::move(name)), stars_(std::move(stars)) {}
  core::Result<std::vector<CatalogStar>> cone(const ConeQuery& q) const override {
    if (auto v = validate(q); !v) return tl::unexpected(v.error());
    std::vector<CatalogStar> out;
    for (const auto& s : stars_) {
      if (testing::separation_deg(s, q) <= q.radius_deg && s.mag <= q.mag_limit) out.push_back(s);
    }
    return out;
  }
  std::string name() const override { return name_; }

 private:
  std::string name_;
  std::vector<CatalogStar> stars_;
};

TEST(CombinedCatalog, ConcatenatesMembersSortedById) {
  auto a = std::make_shared<ListCatalog>(
      "a",
      std::vector<CatalogStar>{{make_star_id(CatalogSource::kSynthetic, 5), 10, 0, 0, 0, 12},
                               {make_star_id(CatalogSource::kSynthetic, 7), 10.1, 0, 0, 0, 16}});
  auto b = std::make_shared<ListCatalog>(
      "b", std::vector<CatalogStar>{{make_star_id(CatalogSource::kTycho2, 9), 10.2, 0, 0, 0, 8},
                                    {make_star_id(CatalogSource::kTycho2, 3), 50, 0, 0, 0, 8}});
  CombinedCatalog combined({a, b});
  EXPECT_EQ(combined.name(), "a+b");
  auto r = combined.cone({10, 0, 0.5, 15});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->size(), 2u);  // the mag-16 star is too faint, the RA-50 star too far
  EXPECT_EQ((*r)[0].id, make_star_id(CatalogSource::kTycho2, 9));
  EXPECT_EQ((*r)[1].id, make_star_id(CatalogSource::kSynthetic, 5));
  EXPECT_FALSE(combined.cone({10, 95, 0.5, 15}));
  EXPECT_TRUE(CombinedCatalog({}).cone({10, 0, 0.5, 15})->empty());
}

TEST(StarId, SourceInTheHighBits) {
  EXPECT_EQ(source_of(make_star_id(CatalogSource::kCsv, 123456)), CatalogSource::kCsv);
  EXPECT_EQ(make_star_id(CatalogSource::kTycho2, 42) & 0xFFFFFFu, 42u);
}

TEST(CatalogOptions, DefaultsAreValidAndBadOnesNamed) {
  EXPECT_TRUE(validate(CatalogOptions{}));
  CatalogOptions o;
  o.handover_mag = 18.0;  // above faint_mag
  auto s = validate(o);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("handover_mag 18"), std::string::npos) << s.error().message;
  o = {};
  o.synthetic_nside = 100;
  s = validate(o);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("nside 100"), std::string::npos) << s.error().message;
  EXPECT_FALSE(default_catalog(o));
}

TEST(DefaultCatalog, MissingIndexGivesSyntheticOnlyWithAWarning) {
  CatalogOptions o;
  o.tycho2_path = "/nonexistent/tycho2.fits";
  auto r = default_catalog(o);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->has_tycho2);
  EXPECT_EQ(r->catalog->name(), "synthetic");
  EXPECT_NE(r->warning.find("/nonexistent/tycho2.fits"), std::string::npos) << r->warning;
  o.require_tycho2 = true;
  auto required = default_catalog(o);
  ASSERT_FALSE(required);
  EXPECT_EQ(required.error().code, core::ErrorCode::kNotFound);
}

TEST(DefaultCatalog, TychoBrightEndAndSyntheticFaintEndMeetWithoutOverlap) {
  if (!std::filesystem::exists(kIndex)) GTEST_SKIP() << kIndex << " not installed";
  auto r = default_catalog(CatalogOptions{});
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_TRUE(r->has_tycho2);
  EXPECT_TRUE(r->warning.empty());
  EXPECT_EQ(r->catalog->name(), "tycho2+synthetic");
  const ConeQuery q{83.8, -5.4, 1.0, 17};  // Orion, b = -19
  auto stars = r->catalog->cone(q);
  ASSERT_TRUE(stars);
  int tycho = 0;
  int synthetic = 0;
  for (const auto& s : *stars) {
    if (source_of(s.id) == CatalogSource::kTycho2) {
      ++tycho;
      EXPECT_LT(s.mag, CatalogOptions{}.handover_mag);
    } else {
      ++synthetic;
      EXPECT_EQ(source_of(s.id), CatalogSource::kSynthetic);
      EXPECT_GE(s.mag, CatalogOptions{}.handover_mag);
    }
    EXPECT_LE(testing::separation_deg(s, q), q.radius_deg + 1e-9);
  }
  EXPECT_GT(tycho, 10);
  EXPECT_GT(synthetic, 1000);
  // Seam-free across RA 0 for the combination too.
  EXPECT_EQ(testing::compare_with_union(*r->catalog, {0.0, 5.0, 0.3, 17},
                                        {{359.8, 5.0, 0.4, 17}, {0.2, 5.0, 0.4, 17}}),
            "");
}

}  // namespace
}  // namespace lvmagp::astrometry
