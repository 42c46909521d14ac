#include "image/select.hpp"

#include <array>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "star_synth.hpp"

namespace lvmagp::image {
namespace {

constexpr double kGain = 5.0, kReadNoise = 5.6, kSky = 200.0;

TEST(Select, DefaultsAreThePapersAndValid) {
  const SelectOptions o;
  EXPECT_EQ(o.saturation_adu, 60000.0);
  EXPECT_EQ(o.edge_px, 20.0);
  EXPECT_EQ(o.isolation_fwhm, 5.0);
  EXPECT_EQ(o.n_best, 3);
  EXPECT_EQ(o.frame_fwhm_percentile, 25.0);
  EXPECT_TRUE(o.validate().has_value());
  EXPECT_TRUE(FindStarsOptions{}.validate().has_value());
  SelectOptions bad;
  bad.n_best = 0;
  ASSERT_FALSE(bad.validate().has_value());
  EXPECT_NE(bad.validate().error().message.find("n_best"), std::string::npos);
}

// Percentile by linear interpolation (numpy's default): 25th of 1..5 is 2, IQR/1.349 = 2/1.349.
TEST(Select, FrameFwhmPercentile) {
  const std::vector<double> v{5, 1, 4, 2, 3, std::nan(""), -1};
  double f = 0, s = 0;
  frame_fwhm(v, 25, &f, &s);
  EXPECT_DOUBLE_EQ(f, 2.0);
  EXPECT_DOUBLE_EQ(s, 2.0 / 1.349);
  frame_fwhm(std::vector<double>{}, 25, &f, &s);
  EXPECT_TRUE(std::isnan(f));
}

// A hand-built frame where each rule has one victim: a saturated star, one 12 px from the edge,
// a pair 9 px apart (inside 5 FWHM = 15 px), and five isolated stars of increasing flux. The
// three brightest isolated stars are selected, best SNR first; each victim carries its reason.
TEST(Select, PapersRulesOnAHandBuiltFrame) {
  const double sigma = 3.0 * test::kSigmaPerFwhm;
  ImageD mean(400, 300, kSky);
  struct P {
    double x, y, flux;
  };
  const std::vector<P> isolated{{60.3, 60.2, 4000},
                                {160.4, 70.1, 8000},
                                {260.2, 60.7, 16000},
                                {80.6, 200.3, 32000},
                                {200.1, 220.4, 64000}};
  for (const auto& p : isolated) test::add_gaussian(mean, p.flux, p.x, p.y, sigma);
  test::add_gaussian(mean, 2.0e6, 330.2, 150.3, sigma);  // peak ~ 2e6/(2 pi 1.62) >> 60000
  test::add_gaussian(mean, 30000, 12.0, 150.0, sigma);   // 12.5 px from the left edge
  test::add_gaussian(mean, 30000, 300.0, 250.0, sigma);  // the pair
  test::add_gaussian(mean, 30000, 309.0, 250.0, sigma);
  std::mt19937_64 rng(8);
  const ImageF im = test::add_noise(mean, kGain, kReadNoise, rng);
  FindStarsOptions o;
  auto r = find_stars(im, o);
  ASSERT_TRUE(r.has_value()) << r.error().brief();
  ASSERT_EQ(r->selection.selected.size(), 3u) << r->brief();
  auto star_near = [&](double x, double y) {
    for (std::size_t k = 0; k < r->stars.size(); ++k)
      if (std::hypot(r->stars[k].x_px - to_fits(x), r->stars[k].y_px - to_fits(y)) < 1.0)
        return int(k);
    return -1;
  };
  EXPECT_EQ(r->selection.selected[0], star_near(200.1, 220.4));
  EXPECT_EQ(r->selection.selected[1], star_near(80.6, 200.3));
  EXPECT_EQ(r->selection.selected[2], star_near(260.2, 60.7));
  // The victims never reach the fits (pre-selection) or are rejected with their reason.
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{
           {330.2, 150.3}, {12.0, 150.0}, {300.0, 250.0}, {309.0, 250.0}}) {
    const int k = star_near(x, y);
    if (k >= 0) {
      EXPECT_NE(r->selection.reasons[k], RejectReason::kNone) << x << "," << y;
    }
  }
  // And on the measured stars, select_stars names the reasons directly.
  std::vector<Star> stars(3);
  stars[0].x_px = 100, stars[0].y_px = 100, stars[0].peak_adu = 61000, stars[0].snr = 50;
  stars[1].x_px = 10, stars[1].y_px = 100, stars[1].snr = 40;
  stars[2].x_px = 200, stars[2].y_px = 200, stars[2].snr = 30;
  for (auto& s : stars) s.fwhm_px = 3, s.detection.x_px = s.x_px, s.detection.y_px = s.y_px;
  std::vector<Detection> all{stars[0].detection, stars[1].detection, stars[2].detection};
  Detection neighbour;
  neighbour.x_px = 210, neighbour.y_px = 205;  // 11 px from star 2: inside 15 px
  all.push_back(neighbour);
  const Selection sel = select_stars(stars, all, 400, 300, 3.0, {});
  EXPECT_EQ(sel.reasons[0], RejectReason::kSaturated);
  EXPECT_EQ(sel.reasons[1], RejectReason::kEdge);
  EXPECT_EQ(sel.reasons[2], RejectReason::kNeighbour);
  EXPECT_TRUE(sel.selected.empty());
  stars[0].flags = kStarFitFailed;
  EXPECT_EQ(select_stars(stars, all, 400, 300, 3.0, {}).reasons[0], RejectReason::kNotMeasured);
}

// The solver's sources on the hand-built frame of the rules above, with either detector: every
// star but the saturated one and the one 12 px from the edge, the crowded pair included (no
// isolation rule), brightest first; a masked footprint drops its star.
TEST(Select, SourcesKeepCrowdedStarsAndDropSaturatedEdgeAndMaskedOnes) {
  const double sigma = 3.0 * test::kSigmaPerFwhm;
  ImageD mean(400, 300, kSky);
  const std::vector<std::array<double, 3>> kept{
      {60.3, 60.2, 4000},    {160.4, 70.1, 8000},   {260.2, 60.7, 16000}, {80.6, 200.3, 32000},
      {200.1, 220.4, 64000}, {300.0, 250.0, 30000}, {309.0, 250.0, 30000}};
  for (const auto& p : kept) test::add_gaussian(mean, p[2], p[0], p[1], sigma);
  test::add_gaussian(mean, 2.0e6, 330.2, 150.3, sigma);
  test::add_gaussian(mean, 30000, 12.0, 150.0, sigma);
  std::mt19937_64 rng(8);
  const ImageF im = test::add_noise(mean, kGain, kReadNoise, rng);
  for (auto kind : {DetectorKind::kDaofind, DetectorKind::kSep}) {
    FindStarsOptions o;
    o.detector = kind;
    auto r = find_sources(im, o);
    ASSERT_TRUE(r.has_value()) << r.error().brief();
    auto found = [&](double x, double y) {
      for (const auto& d : r->sources)
        if (std::hypot(d.x_px - to_fits(x), d.y_px - to_fits(y)) < 1.5) return true;
      return false;
    };
    for (const auto& p : kept) EXPECT_TRUE(found(p[0], p[1])) << p[0] << "," << p[1];
    EXPECT_FALSE(found(330.2, 150.3));
    EXPECT_FALSE(found(12.0, 150.0));
    EXPECT_GE(r->n_detected, static_cast<int>(r->sources.size()));
    for (std::size_t k = 1; k < r->sources.size(); ++k)
      EXPECT_GE(r->sources[k - 1].flux_adu, r->sources[k].flux_adu);
    Mask m(400, 300, 0);
    m.at(199, 219) = 1;  // the 0-based pixel under the brightest kept star's centre
    auto masked = find_sources(im, o, &m);
    ASSERT_TRUE(masked.has_value());
    EXPECT_EQ(masked->sources.size() + 1, r->sources.size());
  }
}

// No stars is an answer: a flat noisy frame gives an empty, valid StarList with a NaN frame FWHM.
TEST(Select, NoStarsIsAValidAnswer) {
  std::mt19937_64 rng(9);
  const ImageF im = test::add_noise(ImageD(300, 200, kSky), kGain, kReadNoise, rng);
  for (auto kind : {DetectorKind::kDaofind, DetectorKind::kSep}) {
    FindStarsOptions o;
    o.detector = kind;
    auto r = find_stars(im, o);
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->n_detected, 0) << to_string(kind);
    EXPECT_TRUE(r->selection.selected.empty());
    EXPECT_TRUE(std::isnan(r->selection.frame_fwhm_px));
  }
}

}  // namespace
}  // namespace lvmagp::image
