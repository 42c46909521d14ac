// sim::export_sky: the simulated sky as a survey lists it. Truth: the sky's own cone answers.
#include "sim/sky_export.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "astrometry/catalog_synthetic.hpp"

namespace lvmagp::sim {
namespace {

std::shared_ptr<astrometry::SyntheticCatalog> sky() {
  return *astrometry::SyntheticCatalog::create({});
}

TEST(SkyExport, ListsEachStarOnceWithSurveySizedErrors) {
  const auto s = sky();
  const std::vector<astrometry::ConeQuery> cones{{120.0, -30.0, 0.3, 10.0},
                                                 {120.2, -30.0, 0.3, 10.0}};
  SkyExportOptions o;
  auto out = export_sky(*s, cones, o);
  ASSERT_TRUE(out) << out.error().brief();
  std::map<std::uint64_t, astrometry::CatalogStar> truth;
  for (const auto& q : cones) {
    auto cone = s->cone({q.ra_deg, q.dec_deg, q.radius_deg, o.faint_mag});
    ASSERT_TRUE(cone);
    for (const auto& t : *cone) truth[t.id] = t;
  }
  ASSERT_GT(truth.size(), 500u);
  // Each star once, sorted by id, about 1 % missing (binomial: 3 sigma bounds).
  EXPECT_TRUE(std::is_sorted(out->begin(), out->end(),
                             [](const auto& a, const auto& b) { return a.id < b.id; }));
  EXPECT_EQ(std::adjacent_find(out->begin(), out->end(),
                               [](const auto& a, const auto& b) { return a.id == b.id; }),
            out->end());
  const double missing = 1.0 - static_cast<double>(out->size()) / truth.size();
  const double sd = std::sqrt(0.01 * 0.99 / truth.size());
  EXPECT_NEAR(missing, 0.01, 3 * sd + 1e-9);
  double max_pos_mas = 0.0, sum_dmag = 0.0;
  for (const auto& e : *out) {
    ASSERT_TRUE(truth.count(e.id)) << e.id;
    const auto& t = truth.at(e.id);
    const double dra = (e.ra_deg - t.ra_deg) * std::cos(t.dec_deg * M_PI / 180.0) * 3.6e6;
    const double ddec = (e.dec_deg - t.dec_deg) * 3.6e6;
    max_pos_mas = std::max(max_pos_mas, std::hypot(dra, ddec));
    sum_dmag += e.mag - t.mag;
    EXPECT_LT(std::abs(e.pmra_mas_yr - t.pmra_mas_yr), 6 * o.pm_sigma_mas_yr);
  }
  // Position errors of a few tenths of a mas at most (6 sigma of 0.5 mas), nothing like a pixel;
  // the band offset shows in the mean.
  EXPECT_LT(max_pos_mas, 6 * std::sqrt(2.0) * o.position_sigma_mas);
  EXPECT_GT(max_pos_mas, 0.0);
  EXPECT_NEAR(sum_dmag / out->size(), o.band_offset_mag, 0.01);
}

TEST(SkyExport, TheSameStarHasTheSameErrorsWhateverTheCones) {
  const auto s = sky();
  const astrometry::ConeQuery small{200.0, 10.0, 0.1, 17.0}, large{200.0, 10.0, 0.4, 17.0};
  auto a = export_sky(*s, std::span(&small, 1));
  auto b = export_sky(*s, std::span(&large, 1));
  ASSERT_TRUE(a && b);
  std::map<std::uint64_t, astrometry::CatalogStar> in_b;
  for (const auto& e : *b) in_b[e.id] = e;
  for (const auto& e : *a) {
    ASSERT_TRUE(in_b.count(e.id));
    EXPECT_EQ(e.ra_deg, in_b[e.id].ra_deg);
    EXPECT_EQ(e.mag, in_b[e.id].mag);
  }
  SkyExportOptions other;
  other.seed = 2;
  auto c = export_sky(*s, std::span(&small, 1), other);
  ASSERT_TRUE(c);
  EXPECT_NE(c->front().ra_deg, a->front().ra_deg);
}

TEST(SkyExport, BadOptionsNameTheField) {
  const auto s = sky();
  const astrometry::ConeQuery q{0.0, 0.0, 0.1, 17.0};
  SkyExportOptions o;
  o.missing_fraction = 1.0;
  auto r = export_sky(*s, std::span(&q, 1), o);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("missing_fraction"), std::string::npos);
  o = {};
  o.position_sigma_mas = -1.0;
  r = export_sky(*s, std::span(&q, 1), o);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("position_sigma_mas"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::sim
