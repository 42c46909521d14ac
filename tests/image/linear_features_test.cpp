// flag_linear_features on detection lists placed by hand: chains on a line at any angle, columns
// of defects, and the crowded random fields that must not lose stars to chance alignments.
#include "image/linear_features.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace lvmagp::image {
namespace {

Detection at(double x, double y, double roundness2 = 0.0) {
  Detection d;
  d.x_px = x;
  d.y_px = y;
  d.roundness2 = roundness2;
  return d;
}

// n round detections uniform over a 1600 x 1100 chip.
std::vector<Detection> crowd(int n, std::uint64_t seed, bool pixel_locked = false) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(1.0, 1600.0), y(1.0, 1100.0), r(-0.2, 0.2);
  std::vector<Detection> out;
  for (int k = 0; k < n; ++k) {
    double px = x(rng), py = y(rng);
    if (pixel_locked) px = std::round(px), py = std::round(py);
    out.push_back(at(px, py, r(rng)));
  }
  return out;
}

bool on_line(const Detection& d) {
  return (d.flags & kDetectionOnLine) != 0;
}

// A trail's chain, 12 px apart with 0.3 px of centroid noise at 37 deg, inside 2000 random stars:
// every link is flagged and at most a handful of the stars (those within 2 px of its path).
TEST(LinearFeatures, AChainAtAnyAngleIsFlaggedInACrowd) {
  for (double angle_deg : {0.0, 37.0, 90.0, 128.0}) {
    std::vector<Detection> d = crowd(2000, 11);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0.0, 0.3);
    const double a = angle_deg * std::numbers::pi / 180.0;
    const std::size_t first = d.size();
    for (int k = 0; k < 60; ++k) {
      const double t = -350.0 + 12.0 * k;
      d.push_back(at(800.0 + t * std::cos(a) + noise(rng), 550.0 + t * std::sin(a) + noise(rng)));
    }
    const int flagged = flag_linear_features(d, {});
    int links = 0, stars = 0;
    for (std::size_t k = 0; k < d.size(); ++k) (k >= first ? links : stars) += on_line(d[k]);
    EXPECT_EQ(links, 60) << angle_deg << " deg";
    // The path is ~720 px long: 2000 stars put ~3.3 in its 4 px band.
    EXPECT_LE(stars, 10) << angle_deg << " deg";
    EXPECT_EQ(flagged, links + stars);
  }
}

// A chain broken where it crosses stars (a 56 px gap, under 3 x max_gap_px) is one line: its far
// part is flagged too, but not a detection 400 px further along the same line.
TEST(LinearFeatures, ARunReachesAlongItsLineAcrossGaps) {
  std::vector<Detection> d;
  for (int k = 0; k < 10; ++k) d.push_back(at(100.0 + 10.0 * k, 200.0 + 5.0 * k));
  for (int k = 0; k < 3; ++k) d.push_back(at(240.0 + 10.0 * k, 270.0 + 5.0 * k));
  d.push_back(at(800.0, 550.0));
  flag_linear_features(d, {});
  for (int k = 0; k < 13; ++k) EXPECT_TRUE(on_line(d[k])) << k;
  EXPECT_FALSE(on_line(d[13]));
}

// A warm column: detections drawn out along y (roundness2 > 0) at one x, 80 px apart (a bright
// defect is a smooth ridge with few peaks); a row likewise. The same positions with round
// shapes are pixel-locked stars and stay.
TEST(LinearFeatures, ColumnsAndRowsOfDefectsAreFlaggedRoundStarsOnThemAreNot) {
  std::vector<Detection> d = crowd(2000, 5, true);
  const std::size_t first = d.size();
  for (int k = 0; k < 12; ++k) d.push_back(at(300.0 + 0.05 * (k % 3), 40.0 + 85.0 * k, 1.4));
  for (int k = 0; k < 9; ++k) d.push_back(at(60.0 + 170.0 * k, 700.0 - 0.1 * (k % 2), -1.3));
  for (int k = 0; k < 12; ++k) d.push_back(at(900.0, 45.0 + 85.0 * k, 0.05));
  flag_linear_features(d, {});
  for (std::size_t k = first; k < first + 21; ++k) EXPECT_TRUE(on_line(d[k])) << k;
  for (std::size_t k = first + 21; k < d.size(); ++k) EXPECT_FALSE(on_line(d[k])) << k;
  int stars = 0;
  for (std::size_t k = 0; k < first; ++k) stars += on_line(d[k]);
  EXPECT_LE(stars, 5) << "of 2000 pixel-locked round stars";
}

// Crowds alone: 3000 round stars (a Galactic-centre frame), pixel-locked or not, lose at most
// a few to chance alignments; a sparse frame loses none.
TEST(LinearFeatures, ACrowdAloneLosesAlmostNothing) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    for (bool locked : {false, true}) {
      std::vector<Detection> d = crowd(3000, seed, locked);
      EXPECT_LE(flag_linear_features(d, {}), 10) << "seed " << seed << (locked ? " locked" : "");
      std::vector<Detection> sparse = crowd(300, seed, locked);
      EXPECT_EQ(flag_linear_features(sparse, {}), 0) << "seed " << seed;
    }
  }
}

TEST(LinearFeatures, OffAndBadOptions) {
  std::vector<Detection> d;
  for (int k = 0; k < 20; ++k) d.push_back(at(100.0 + 10.0 * k, 100.0, -1.4));
  LinearFeatureOptions off;
  off.min_members = 0;
  EXPECT_EQ(flag_linear_features(d, off), 0);
  EXPECT_TRUE(off.validate());
  LinearFeatureOptions o;
  o.min_members = 2;
  EXPECT_NE(o.validate().error().message.find("min_members 2"), std::string::npos);
  o = {};
  o.max_gap_px = 5.0;
  EXPECT_NE(o.validate().error().message.find("max_gap_px 5"), std::string::npos);
  o = {};
  o.width_px = 0.0;
  EXPECT_NE(o.validate().error().message.find("width_px 0"), std::string::npos);
  o = {};
  o.min_pixel_line_members = 1;
  EXPECT_NE(o.validate().error().message.find("min_pixel_line_members 1"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::image
