#include "optics/focal_plane.hpp"

#include <cmath>
#include <numbers>

namespace lvmagp::optics {

namespace {
// lvmguider's pivot (800, 550), 0-based, in FITS pixels.
constexpr double kPivotX = 801.0;
constexpr double kPivotY = 551.0;
}  // namespace

std::vector<CameraPlacement> lvm_camera_placements() {
  // lvmguider transformations.py (reference/lvm-software.md §3.3).
  return {
      {"skyw", "west", -89.85, -76.53, 430.64}, {"skyw", "east", 90.16, 3512.90, 433.74},
      {"sci", "west", -89.84, -28.26, 415.33},  {"sci", "east", 89.98, 3512.74, 447.25},
      {"spec", "east", 89.60, 3193.11, 504.26}, {"skye", "west", -90.69, -79.54, 436.38},
      {"skye", "east", 89.71, 3476.00, 457.13},
  };
}

core::Result<CameraPlacement> lvm_camera_placement(std::string_view telescope,
                                                   std::string_view camera) {
  for (const auto& p : lvm_camera_placements()) {
    if (p.telescope == telescope && p.camera == camera) return p;
  }
  return core::fail(core::ErrorCode::kNotFound,
                    "no guide camera '" + std::string(camera) + "' on telescope '" +
                        std::string(telescope) +
                        "' (known: sci, skye, skyw: east, west; spec: east)");
}

core::Result<CameraPlacement> configured_camera_placement(std::string_view telescope,
                                                          const core::TelescopeConfig& tc,
                                                          std::string_view camera) {
  auto it = tc.camera_placements.find(camera);
  if (it == tc.camera_placements.end()) {
    auto lvm = lvm_camera_placement(telescope, camera);
    if (!lvm)
      return core::fail(core::ErrorCode::kNotFound,
                        lvm.error().message +
                            "; a telescope that is not LVM's lists its cameras under telescopes." +
                            std::string(telescope) + ".camera_placements");
    return lvm;
  }
  const core::CameraPlacementConfig& c = it->second;
  return CameraPlacement{std::string(telescope), std::string(camera), c.rotation_deg, c.shift_x_px,
                         c.shift_z_px,           c.width_px,          c.height_px};
}

std::array<double, 2> camera_to_full_frame(const CameraPlacement& p, double x, double y) {
  const double t = p.rotation_deg * std::numbers::pi / 180.0;
  const double dx = x - kPivotX, dy = y - kPivotY;
  return {kPivotX + std::cos(t) * dx - std::sin(t) * dy + p.shift_x_px,
          kPivotY + std::sin(t) * dx + std::cos(t) * dy + p.shift_z_px};
}

std::array<double, 2> full_frame_to_camera(const CameraPlacement& p, double x_ff, double z_ff) {
  const double t = p.rotation_deg * std::numbers::pi / 180.0;
  const double dx = x_ff - p.shift_x_px - kPivotX, dz = z_ff - p.shift_z_px - kPivotY;
  return {kPivotX + std::cos(t) * dx + std::sin(t) * dz,
          kPivotY - std::sin(t) * dx + std::cos(t) * dz};
}

}  // namespace lvmagp::optics
