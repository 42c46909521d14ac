// Learning the cameras' placements: the moves refine_placements makes for hand-made deviations.
#include "agp/placements.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace lvmagp::agp {
namespace {

std::array<double, 2> centre(const optics::CameraPlacement& p) {
  return optics::camera_to_full_frame(p, 0.5 * (p.width_px + 1), 0.5 * (p.height_px + 1));
}

std::vector<optics::CameraPlacement> sci() {
  return {*optics::lvm_camera_placement("sci", "east"),
          *optics::lvm_camera_placement("sci", "west")};
}

// Opposite chip rotations: each chip turns by its own angle, the centres stay.
TEST(Placements, OwnRotationsTurnTheChipsAndLeaveTheCentres) {
  const auto before = sci();
  const std::vector<PlacementDeviation> d{{0, 0.1, 0, 0, 0}, {1, -0.1, 0, 0, 0}};
  const auto after = refine_placements(before, d, 1.0, {2501, 1001});
  EXPECT_NEAR(after[0].rotation_deg - before[0].rotation_deg, 0.1, 1e-12);
  EXPECT_NEAR(after[1].rotation_deg - before[1].rotation_deg, -0.1, 1e-12);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(centre(after[i])[0], centre(before[i])[0], 1e-9);
    EXPECT_NEAR(centre(after[i])[1], centre(before[i])[1], 1e-9);
  }
}

// The same angle on both: the centres turn the other way about the pivot, the chips do not.
TEST(Placements, ACommonAngleTurnsTheCentresAboutThePivot) {
  const auto before = sci();
  const std::array<double, 2> pivot{2501, 1001};
  const std::vector<PlacementDeviation> d{{0, 0.2, 0, 0, 0}, {1, 0.2, 0, 0, 0}};
  const auto after = refine_placements(before, d, 1.0, pivot);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(after[i].rotation_deg, before[i].rotation_deg, 1e-12);
    const auto c0 = centre(before[i]), c1 = centre(after[i]);
    const double a0 = std::atan2(c0[1] - pivot[1], c0[0] - pivot[0]);
    const double a1 = std::atan2(c1[1] - pivot[1], c1[0] - pivot[0]);
    EXPECT_NEAR((a1 - a0) * 180 / M_PI, -0.2, 1e-9);
    EXPECT_NEAR(std::hypot(c1[0] - pivot[0], c1[1] - pivot[1]),
                std::hypot(c0[0] - pivot[0], c0[1] - pivot[1]), 1e-6);
  }
}

// A joint scale 1 % short of the cameras' own: the centres move 1 % closer to the pivot (at half
// gain, 1/(1 + 0.005)); local offsets less their mean move each centre.
TEST(Placements, ScaleAndLocalOffsetsMoveTheCentres) {
  const auto before = sci();
  const std::array<double, 2> pivot{2501, 1001};
  const std::vector<PlacementDeviation> d{{0, 0, 0.01, 2.0, 1.0}, {1, 0, 0.01, 0.0, -1.0}};
  const auto after = refine_placements(before, d, 0.5, pivot);
  const double k = 1.0 / 1.005;
  const double dx[2] = {0.5 * (2.0 - 1.0), 0.5 * (0.0 - 1.0)}, dz[2] = {0.5, -0.5};
  for (int i = 0; i < 2; ++i) {
    const auto c0 = centre(before[i]), c1 = centre(after[i]);
    EXPECT_NEAR(c1[0], pivot[0] + k * (c0[0] - pivot[0]) + dx[i], 1e-9);
    EXPECT_NEAR(c1[1], pivot[1] + k * (c0[1] - pivot[1]) + dz[i], 1e-9);
  }
}

TEST(Placements, OneCameraOrNoGainChangesNothing) {
  const auto before = sci();
  const std::vector<PlacementDeviation> one{{0, 0.3, 0.01, 5, 5}};
  EXPECT_EQ(refine_placements(before, one, 1.0, {2501, 1001})[0].shift_x_px, before[0].shift_x_px);
  const std::vector<PlacementDeviation> two{{0, 0.3, 0, 0, 0}, {1, -0.3, 0, 0, 0}};
  EXPECT_EQ(refine_placements(before, two, 0.0, {2501, 1001})[0].rotation_deg,
            before[0].rotation_deg);
}

}  // namespace
}  // namespace lvmagp::agp
