#include "optics/focal_plane.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace lvmagp::optics {
namespace {

TEST(FocalPlane, RoundTripEveryCamera) {
  for (const auto& p : lvm_camera_placements()) {
    for (double x : {1.0, 400.0, 1600.0}) {
      for (double y : {1.0, 551.0, 1100.0}) {
        const auto ff = camera_to_full_frame(p, x, y);
        const auto back = full_frame_to_camera(p, ff[0], ff[1]);
        EXPECT_NEAR(back[0], x, 1e-9) << p.telescope << "." << p.camera;
        EXPECT_NEAR(back[1], y, 1e-9);
      }
    }
  }
}

// Hand-derived: lvmguider rotates about the 0-based pivot (800, 550) = FITS (801, 551) and then
// shifts. The pivot itself only shifts; a point 100 px along camera +x from it, rotated by
// 89.98 deg, goes (almost) along full-frame +z.
TEST(FocalPlane, SciEastByHand) {
  const auto p = lvm_camera_placement("sci", "east");
  ASSERT_TRUE(p);
  const auto pivot = camera_to_full_frame(*p, 801, 551);
  EXPECT_NEAR(pivot[0], 801 + 3512.74, 1e-9);
  EXPECT_NEAR(pivot[1], 551 + 447.25, 1e-9);
  const auto along_x = camera_to_full_frame(*p, 901, 551);
  EXPECT_NEAR(along_x[0] - pivot[0], 100 * std::cos(89.98 * std::numbers::pi / 180), 1e-9);
  EXPECT_NEAR(along_x[1] - pivot[1], 100 * std::sin(89.98 * std::numbers::pi / 180), 1e-9);
  // The east camera's centre sits about 30' (1.009"/px) east of the IFU centre.
  const FullFrame ff;
  EXPECT_NEAR((pivot[0] - ff.centre_x) * 1.009 / 60.0, 30.5, 0.5);
}

TEST(FocalPlane, UnknownCamera) {
  const auto p = lvm_camera_placement("spec", "west");
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("spec"), std::string::npos);
}

}  // namespace
}  // namespace lvmagp::optics
