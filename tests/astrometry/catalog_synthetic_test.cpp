#include "astrometry/catalog_synthetic.hpp"

#include <cmath>
#include <numbers>
#include <set>

#include <chealpix.h>
#include <erfa.h>
#include <gtest/gtest.h>

#include "catalog_test_util.hpp"

namespace lvmagp::astrometry {
namespace {

using testing::compare_with_union;
using testing::separation_deg;

constexpr double kDegToRad = std::numbers::pi / 180.0;
// One LVM guide frame, 26.9' x 18.5' (DESIGN.md), in deg^2.
constexpr double kFrameDeg2 = (26.9 / 60.0) * (18.5 / 60.0);

std::shared_ptr<SyntheticCatalog> make(SyntheticCatalogOptions options = {}) {
  auto catalog = SyntheticCatalog::create(options);
  EXPECT_TRUE(catalog.has_value()) << catalog.error().brief();
  return *catalog;
}

// ICRS RA/Dec of a Galactic direction, through ERFA (independent of the catalog's own use).
ConeQuery galactic_cone(double l_deg, double b_deg, double radius_deg, double mag_limit = 17.0) {
  double ra = 0.0;
  double dec = 0.0;
  eraG2icrs(l_deg * kDegToRad, b_deg * kDegToRad, &ra, &dec);
  return {ra / kDegToRad, dec / kDegToRad, radius_deg, mag_limit};
}

TEST(SyntheticCatalog, DefaultOptionsAreValid) {
  EXPECT_TRUE(validate(SyntheticCatalogOptions{}));
}

TEST(SyntheticCatalog, BadOptionsNameTheField) {
  SyntheticCatalogOptions o;
  o.nside = 500;  // not a power of two
  auto r = SyntheticCatalog::create(o);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("nside 500"), std::string::npos) << r.error().message;
  o = {};
  o.faint_mag = 9.0;  // below bright_mag
  r = SyntheticCatalog::create(o);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("faint_mag 9"), std::string::npos) << r.error().message;
  o = {};
  o.pm_sigma_mas_yr = std::nan("");
  EXPECT_FALSE(SyntheticCatalog::create(o));
}

TEST(SyntheticCatalog, BadQueriesAreErrors) {
  auto catalog = make();
  for (const ConeQuery& q :
       {ConeQuery{10, 95, 0.5, 17}, ConeQuery{10, -90.5, 0.5, 17}, ConeQuery{10, 0, 0.0, 17},
        ConeQuery{10, 0, -1.0, 17}, ConeQuery{10, 0, 181.0, 17},
        ConeQuery{std::nan(""), 0, 0.5, 17}, ConeQuery{10, std::nan(""), 0.5, 17},
        ConeQuery{10, 0, std::nan(""), 17}, ConeQuery{10, 0, 0.5, std::nan("")},
        ConeQuery{INFINITY, 0, 0.5, 17}}) {
    auto r = catalog->cone(q);
    ASSERT_FALSE(r) << q.ra_deg << " " << q.dec_deg << " " << q.radius_deg;
    EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument);
  }
}

TEST(SyntheticCatalog, SameQueryGivesSameStarsSortedById) {
  auto a = make()->cone({83.6, 22.0, 0.5, 17});
  auto b = make()->cone({83.6, 22.0, 0.5, 17});  // a second, independent instance
  ASSERT_TRUE(a && b);
  ASSERT_GT(a->size(), 100u);
  ASSERT_EQ(a->size(), b->size());
  for (std::size_t i = 0; i < a->size(); ++i) {
    EXPECT_TRUE(testing::same_star((*a)[i], (*b)[i])) << i;
    if (i > 0) {
      EXPECT_LT((*a)[i - 1].id, (*a)[i].id);
    }
  }
}

TEST(SyntheticCatalog, SeedChangesTheSky) {
  SyntheticCatalogOptions other;
  other.seed = 2;
  auto a = make()->cone({200, -40, 0.3, 17});
  auto b = make(other)->cone({200, -40, 0.3, 17});
  ASSERT_TRUE(a && b);
  ASSERT_FALSE(a->empty());
  EXPECT_FALSE(a->size() == b->size() && (*a)[0].ra_deg == (*b)[0].ra_deg);
}

TEST(SyntheticCatalog, EveryStarInsideRadiusAndUnderMagLimit) {
  auto catalog = make();
  for (const ConeQuery& q : {ConeQuery{10, 10, 0.5, 17}, ConeQuery{266.4, -28.9, 0.2, 14.5},
                             ConeQuery{0, -90, 1.0, 17}, ConeQuery{359.9, 45, 0.7, 12.3}}) {
    auto r = catalog->cone(q);
    ASSERT_TRUE(r);
    ASSERT_FALSE(r->empty());
    for (const auto& s : *r) {
      // 1e-9 deg: double rounding between the chord test and Vincenty's formula.
      EXPECT_LE(separation_deg(s, q), q.radius_deg + 1e-9);
      EXPECT_LE(s.mag, q.mag_limit);
      EXPECT_GE(s.mag, 10.0);  // default bright_mag
      EXPECT_LT(s.mag, 17.0);  // default faint_mag, exclusive
      EXPECT_GE(s.ra_deg, 0.0);
      EXPECT_LT(s.ra_deg, 360.0);
      EXPECT_EQ(source_of(s.id), CatalogSource::kSynthetic);
    }
  }
}

TEST(SyntheticCatalog, OverlappingConesAgreeInTheirOverlap) {
  auto catalog = make();
  const ConeQuery a{150.0, 2.0, 0.5, 17};
  const ConeQuery b{150.6, 2.3, 0.5, 17};
  auto ra = catalog->cone(a);
  auto rb = catalog->cone(b);
  ASSERT_TRUE(ra && rb);
  auto a_in_b = testing::inside(*ra, b, 1e-7, nullptr);
  auto b_in_a = testing::inside(*rb, a, 1e-7, nullptr);
  ASSERT_GT(a_in_b.size(), 20u);
  ASSERT_EQ(a_in_b.size(), b_in_a.size());
  for (const auto& [id, s] : a_in_b) {
    ASSERT_TRUE(b_in_a.contains(id));
    EXPECT_TRUE(testing::same_star(s, b_in_a.at(id)));
  }
}

TEST(SyntheticCatalog, NoSeamAtRaZero) {
  // A cone straddling RA 0 holds exactly the stars that two cones on either side find in it.
  EXPECT_EQ(compare_with_union(*make(), {0.0, 30.0, 0.4, 17},
                               {{359.7, 30.0, 0.5, 17}, {0.3, 30.0, 0.5, 17}}),
            "");
}

TEST(SyntheticCatalog, NoSeamAtThePoles) {
  for (double pole : {90.0, -90.0}) {
    const double off = pole > 0 ? pole - 0.3 : pole + 0.3;
    EXPECT_EQ(
        compare_with_union(
            *make(), {0.0, pole, 0.5, 17},
            {{0, off, 0.5, 17}, {90, off, 0.5, 17}, {180, off, 0.5, 17}, {270, off, 0.5, 17}}),
        "")
        << "pole " << pole;
  }
}

TEST(SyntheticCatalog, NoSeamAtCellBorders) {
  // Cones centred where cells meet: the centre of a base pixel (RA 45, z = 2/3) is a corner of
  // four cells at every nside > 1; the other lies across ordinary borders. Seven covering cones
  // around each (six at 0.2 deg, one at the centre) cover it.
  SyntheticCatalogOptions coarse;
  coarse.nside = 64;  // big cells so the cone lies across only a few borders
  auto catalog = make(coarse);
  const double z_corner = 2.0 / 3.0;
  const double dec_corner = std::asin(z_corner) / kDegToRad;
  for (const ConeQuery& c :
       {ConeQuery{45.0, dec_corner, 0.3, 17}, ConeQuery{120.5, -5.0, 0.3, 17}}) {
    std::vector<ConeQuery> covering;
    for (int k = 0; k < 6; ++k) {
      const double pa = k * 60.0 * kDegToRad;
      covering.push_back({c.ra_deg + 0.2 * std::sin(pa) / std::cos(c.dec_deg * kDegToRad),
                          c.dec_deg + 0.2 * std::cos(pa), 0.3, 17});
    }
    covering.push_back({c.ra_deg, c.dec_deg, 0.15, 17});
    EXPECT_EQ(compare_with_union(*catalog, c, covering), "") << c.ra_deg << " " << c.dec_deg;
  }
}

TEST(SyntheticCatalog, StarsAreUniformInsideTheirCells) {
  // Each star's NESTED pixel at 4 x nside is one of 16 equal-area sub-cells of its cell. A
  // rejection sampler that missed the cell corners or favoured its centre would skew the 16
  // counts; a chi^2 with 15 dof above 45 has probability < 1e-4 for a uniform sampler. Only
  // cells wholly inside the cone count (centre within 1 - 0.3 deg; cells are 0.23 deg).
  constexpr long kNside = 256;
  SyntheticCatalogOptions o;
  o.nside = kNside;
  const ConeQuery q = galactic_cone(30, 5, 1.0);
  auto r = make(o)->cone(q);
  ASSERT_TRUE(r);
  std::array<double, 16> counts{};
  double total = 0.0;
  for (const auto& s : *r) {
    long cell = 0;
    ang2pix_nest(kNside, (90.0 - s.dec_deg) * kDegToRad, s.ra_deg * kDegToRad, &cell);
    double theta = 0.0;
    double phi = 0.0;
    pix2ang_nest(kNside, cell, &theta, &phi);
    if (separation_deg(phi / kDegToRad, 90.0 - theta / kDegToRad, q.ra_deg, q.dec_deg) > 0.7) {
      continue;
    }
    long sub = 0;
    ang2pix_nest(4 * kNside, (90.0 - s.dec_deg) * kDegToRad, s.ra_deg * kDegToRad, &sub);
    ASSERT_EQ(sub / 16, cell);
    counts[sub % 16] += 1;
    total += 1;
  }
  const double expected = total / 16.0;
  ASSERT_GT(expected, 500.0);
  double chi2 = 0.0;
  for (double c : counts) chi2 += (c - expected) * (c - expected) / expected;
  EXPECT_LT(chi2, 45.0);
}

TEST(SyntheticCatalog, DensityPerGuideFrameFollowsLatitude) {
  auto catalog = make();
  // Issue 2: "tens of stars per guide frame at high latitude, thousands near the plane".
  const double per_frame_pole =
      catalog->cone(galactic_cone(0, 90, 1.0))->size() * kFrameDeg2 / (std::numbers::pi * 1.0);
  const double per_frame_south =
      catalog->cone(galactic_cone(0, -90, 1.0))->size() * kFrameDeg2 / (std::numbers::pi * 1.0);
  const double per_frame_plane =
      catalog->cone(galactic_cone(120, 0, 0.3))->size() * kFrameDeg2 / (std::numbers::pi * 0.09);
  EXPECT_GE(per_frame_pole, 20.0);
  EXPECT_LE(per_frame_pole, 100.0);
  EXPECT_GE(per_frame_south, 20.0);
  EXPECT_LE(per_frame_south, 100.0);
  EXPECT_GE(per_frame_plane, 1000.0);
  EXPECT_LE(per_frame_plane, 5000.0);
}

TEST(SyntheticCatalog, CountsMatchTheModelWithinPoissonNoise) {
  auto catalog = make();
  for (double b : {90.0, 45.0, 15.0}) {
    const ConeQuery q = galactic_cone(200, b, 1.5);
    auto r = catalog->cone(q);
    ASSERT_TRUE(r);
    // Model integral over the cone (small-angle area of the cap, density at the centre; the
    // density gradient across 1.5 deg averages out to first order).
    const double area =
        2.0 * std::numbers::pi * (1.0 - std::cos(1.5 * kDegToRad)) / (kDegToRad * kDegToRad);
    const double expected = catalog->density_per_deg2(b, 17.0) * area;
    // 5 sigma Poisson plus 3% for the density gradient at b = 15 (second order, ~1.5%).
    EXPECT_NEAR(static_cast<double>(r->size()), expected, 5 * std::sqrt(expected) + 0.03 * expected)
        << "b = " << b;
  }
}

TEST(SyntheticCatalog, MagnitudesRiseAboutAThirdDexPerMag) {
  auto r = make()->cone(galactic_cone(60, 30, 1.5));
  ASSERT_TRUE(r);
  double n14 = 0;
  double n16 = 0;
  for (const auto& s : *r) {
    if (s.mag < 14) ++n14;
    if (s.mag < 16) ++n16;
  }
  // Issue 2 / Allen's Astrophysical Quantities: 0.3-0.4 dex/mag; 0.25-0.45 for sampling noise
  // and the flatter high-latitude counts.
  const double slope = std::log10(n16 / n14) / 2.0;
  EXPECT_GT(slope, 0.25);
  EXPECT_LT(slope, 0.45);
}

TEST(SyntheticCatalog, MagLimitOnlyFiltersTheSameStars) {
  auto catalog = make();
  auto faint = catalog->cone({300, -20, 0.5, 17});
  auto bright = catalog->cone({300, -20, 0.5, 13.2});
  ASSERT_TRUE(faint && bright);
  std::vector<CatalogStar> filtered;
  for (const auto& s : *faint) {
    if (s.mag <= 13.2) filtered.push_back(s);
  }
  ASSERT_EQ(filtered.size(), bright->size());
  for (std::size_t i = 0; i < filtered.size(); ++i) {
    EXPECT_TRUE(testing::same_star(filtered[i], (*bright)[i]));
  }
  EXPECT_TRUE(catalog->cone({300, -20, 0.5, 9.0})->empty());  // brighter than bright_mag
}

TEST(SyntheticCatalog, ProperMotionsAreAFewMasPerYear) {
  auto r = make()->cone({30, -60, 1.0, 17});
  ASSERT_TRUE(r);
  double sum2 = 0.0;
  for (const auto& s : *r) sum2 += s.pmra_mas_yr * s.pmra_mas_yr + s.pmdec_mas_yr * s.pmdec_mas_yr;
  const double rms_per_axis = std::sqrt(sum2 / (2.0 * r->size()));
  EXPECT_NEAR(rms_per_axis, 4.0, 0.4);  // default sigma 4 mas/yr; ~10^3 stars give ~3%
}

}  // namespace
}  // namespace lvmagp::astrometry
