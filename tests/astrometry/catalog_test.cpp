#include "astrometry/catalog.hpp"

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include <erfa.h>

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
  EXPECT_FALSE(simulated_sky(o));
}

TEST(SimulatedSky, MissingIndexGivesSyntheticOnlyWithAWarning) {
  CatalogOptions o;
  o.tycho2_path = "/nonexistent/tycho2.fits";
  auto r = simulated_sky(o);
  ASSERT_TRUE(r) << r.error().brief();
  EXPECT_FALSE(r->has_tycho2);
  EXPECT_EQ(r->catalog->name(), "synthetic");
  EXPECT_NE(r->warning.find("/nonexistent/tycho2.fits"), std::string::npos) << r->warning;
  o.require_tycho2 = true;
  auto required = simulated_sky(o);
  ASSERT_FALSE(required);
  EXPECT_EQ(required.error().code, core::ErrorCode::kNotFound);
}

TEST(SimulatedSky, TychoBrightEndAndSyntheticFaintEndMeetWithoutOverlap) {
  if (!std::filesystem::exists(kIndex)) GTEST_SKIP() << kIndex << " not installed";
  auto r = simulated_sky(CatalogOptions{});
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

namespace lvmagp::astrometry {
namespace {

constexpr double kMasPerRad = 180.0 / 3.14159265358979323846 * 3.6e6;

// ERFA's rigorous space motion (eraStarpm, zero radial velocity) from J2000 over `years`: the
// independent truth for apply_proper_motion and propagate_star. The parallax is 1", not zero:
// eraPmsafe replaces a zero parallax by one that makes the transverse speed 1% of c, and at that
// invented distance the light-time terms move a 5"/yr star by 7 mas in 26 years. For Barnard's
// star eraStarpm gives the same place and proper motion (to 1e-5 mas/yr) at its own parallax
// (0.547") and at 1" (measured); at 0.01"-0.1" its proper motion wanders by up to 1.6 mas/yr.
CatalogStar erfa_propagate(const CatalogStar& s, double years) {
  const double ra = s.ra_deg / 180.0 * 3.14159265358979323846;
  const double dec = s.dec_deg / 180.0 * 3.14159265358979323846;
  const double pmr = s.pmra_mas_yr / kMasPerRad / std::cos(dec);  // dRA/dt, rad/yr
  const double pmd = s.pmdec_mas_yr / kMasPerRad;
  double ra2 = 0, dec2 = 0, pmr2 = 0, pmd2 = 0, px2 = 0, rv2 = 0;
  const int status = eraStarpm(ra, dec, pmr, pmd, 1.0, 0.0, 2451545.0, 0.0, 2451545.0,
                               years * 365.25, &ra2, &dec2, &pmr2, &pmd2, &px2, &rv2);
  EXPECT_EQ(status, 0) << "eraStarpm status " << status;
  CatalogStar out = s;
  out.ra_deg = eraAnp(ra2) * 180.0 / 3.14159265358979323846;
  out.dec_deg = dec2 * 180.0 / 3.14159265358979323846;
  out.pmra_mas_yr = pmr2 * std::cos(dec2) * kMasPerRad;
  out.pmdec_mas_yr = pmd2 * kMasPerRad;
  return out;
}

TEST(ProperMotion, HighProperMotionStarsOver26YearsMatchErfa) {
  // Barnard's star (Gaia DR3 proper motion), a fast star near the pole, one at RA ~ 0.
  struct Case {
    const char* name;
    CatalogStar star;
  };
  for (const Case& c :
       {Case{"Barnard's star", {1, 269.45207513, 4.69339089, -801.551, 10362.394, 9.5}},
        Case{"near the pole", {2, 120.0, 89.99, 4000.0, -3000.0, 10.0}},
        Case{"RA 0", {3, 359.9999, -40.0, 5000.0, 2000.0, 11.0}},
        Case{"south pole", {4, 10.0, -89.995, -2500.0, 2500.0, 12.0}}}) {
    SCOPED_TRACE(c.name);
    const double years = 26.0;
    const CatalogStar want = erfa_propagate(c.star, years);
    const core::SkyPosition got = apply_proper_motion(c.star, years);
    const double miss_mas =
        testing::separation_deg(got.ra.deg(), got.dec.deg(), want.ra_deg, want.dec_deg) * 3.6e6;
    EXPECT_LT(miss_mas, 1.0) << "want " << want.ra_deg << " " << want.dec_deg << " got "
                             << got.ra.deg() << " " << got.dec.deg();
    const CatalogStar moved = propagate_star(c.star, years);
    EXPECT_LT(
        testing::separation_deg(moved.ra_deg, moved.dec_deg, want.ra_deg, want.dec_deg) * 3.6e6,
        1.0);
    // The proper motion on the new place's axes: 1e-3 mas/yr is 0.03 mas over 26 years.
    EXPECT_NEAR(moved.pmra_mas_yr, want.pmra_mas_yr, 1e-3);
    EXPECT_NEAR(moved.pmdec_mas_yr, want.pmdec_mas_yr, 1e-3);
    EXPECT_EQ(moved.id, c.star.id);
    EXPECT_EQ(moved.mag, c.star.mag);
  }
}

TEST(ProperMotion, NoMotionOrNoTimeKeepsTheStarBitForBit) {
  const CatalogStar still{7, 123.456789012345, -12.3456789, 0.0, 0.0, 10.0};
  const CatalogStar moving{8, 0.000001, 45.0, 100.0, 100.0, 10.0};
  EXPECT_TRUE(testing::same_star(propagate_star(still, 16.0), still));
  EXPECT_TRUE(testing::same_star(propagate_star(moving, 0.0), moving));
  EXPECT_DOUBLE_EQ(apply_proper_motion(still, 16.0).ra.deg(), still.ra_deg);
}

TEST(ProperMotion, ThereAndBackReturnsToThirdOrder) {
  const CatalogStar barnard{1, 269.45207513, 4.69339089, -801.551, 10362.394, 9.5};
  const CatalogStar back = propagate_star(propagate_star(barnard, 16.0), -16.0);
  // Third order in the 166" displacement (8e-4 rad): 0.1 mas (header).
  EXPECT_LT(
      testing::separation_deg(back.ra_deg, back.dec_deg, barnard.ra_deg, barnard.dec_deg) * 3.6e6,
      0.2);
  // Second order for the proper motion (header): 0.013 mas/yr of 10362.
  EXPECT_NEAR(back.pmdec_mas_yr, barnard.pmdec_mas_yr, 0.03);
}

}  // namespace
}  // namespace lvmagp::astrometry
