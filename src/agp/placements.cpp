#include "agp/placements.hpp"

#include <cmath>
#include <numbers>
#include <optional>

namespace lvmagp::agp {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// A camera pixel's sky through the camera's own WCS, then onto the joint fit's full frame.
std::optional<std::array<double, 2>> through_own(const astrometry::Wcs& own,
                                                 const astrometry::Wcs& joint, double x, double y) {
  auto sky = own.pixel_to_sky(x, y);
  if (!sky) return std::nullopt;
  auto px = joint.sky_to_pixel(*sky);
  if (!px) return std::nullopt;
  return *px;
}

}  // namespace

std::vector<PlacementDeviation> placement_deviations(
    std::span<const optics::CameraPlacement> placements, std::span<const CameraMatches> cams,
    const astrometry::Wcs& joint) {
  std::vector<PlacementDeviation> out;
  for (const auto& c : cams) {
    if (!c.solution.solved || !c.wcs || c.matches.size() < 5 || c.index < 0 ||
        c.index >= static_cast<int>(placements.size()))
      continue;
    const auto& p = placements[c.index];
    const double cx = 0.5 * (p.width_px + 1), cy = 0.5 * (p.height_px + 1);
    constexpr double kArmPx = 400.0;
    const auto a = optics::camera_to_full_frame(p, cx, cy);
    const auto b = optics::camera_to_full_frame(p, cx, cy + kArmPx);
    const auto a2 = through_own(*c.wcs, joint, cx, cy);
    const auto b2 = through_own(*c.wcs, joint, cx, cy + kArmPx);
    if (!a2 || !b2) continue;
    const double ux = b[0] - a[0], uz = b[1] - a[1];
    const double vx = (*b2)[0] - (*a2)[0], vz = (*b2)[1] - (*a2)[1];
    PlacementDeviation d;
    d.index = c.index;
    d.rotation_deg = std::atan2(ux * vz - uz * vx, ux * vx + uz * vz) * kRadToDeg;
    d.scale = std::hypot(vx, vz) / std::hypot(ux, uz) - 1.0;
    d.dx_px = (*a2)[0] - a[0];
    d.dz_px = (*a2)[1] - a[1];
    // A camera mounted 2 deg, 2 % or 200 px off is not what this corrects: such a deviation is a
    // bad solution (a defocused frame, a false match), not a placement.
    if (!(std::abs(d.rotation_deg) < 2.0 && std::abs(d.scale) < 0.02 &&
          std::hypot(d.dx_px, d.dz_px) < 200.0))
      continue;
    out.push_back(d);
  }
  return out;
}

std::vector<optics::CameraPlacement> refine_placements(
    std::span<const optics::CameraPlacement> placements,
    std::span<const PlacementDeviation> deviations, double gain, std::array<double, 2> pivot) {
  std::vector<optics::CameraPlacement> out(placements.begin(), placements.end());
  if (deviations.size() < 2 || !(gain > 0.0 && gain <= 1.0)) return out;
  const double n = static_cast<double>(deviations.size());
  double rot = 0, scale = 0, dx = 0, dz = 0;
  const double mx = pivot[0], mz = pivot[1];
  std::vector<std::array<double, 2>> centres;
  for (const auto& d : deviations) {
    const auto& p = out[d.index];
    centres.push_back(
        optics::camera_to_full_frame(p, 0.5 * (p.width_px + 1), 0.5 * (p.height_px + 1)));
    rot += d.rotation_deg / n;
    scale += d.scale / n;
    dx += d.dx_px / n;
    dz += d.dz_px / n;
  }
  // The cameras' centres turned and scaled about the pivot so the joint fit takes the cameras'
  // own orientation and scale; each chip turned by its own angle less the mean.
  const double phi = -gain * rot / kRadToDeg, k = 1.0 / (1.0 + gain * scale);
  for (std::size_t i = 0; i < deviations.size(); ++i) {
    const auto& d = deviations[i];
    auto& p = out[d.index];
    const double rx = centres[i][0] - mx, rz = centres[i][1] - mz;
    const double nx = mx + k * (std::cos(phi) * rx - std::sin(phi) * rz) + gain * (d.dx_px - dx);
    const double nz = mz + k * (std::sin(phi) * rx + std::cos(phi) * rz) + gain * (d.dz_px - dz);
    p.rotation_deg += gain * (d.rotation_deg - rot);
    // The shift that puts the chip's centre at (nx, nz) with the new rotation.
    p.shift_x_px = 0.0;
    p.shift_z_px = 0.0;
    const auto c0 =
        optics::camera_to_full_frame(p, 0.5 * (p.width_px + 1), 0.5 * (p.height_px + 1));
    p.shift_x_px = nx - c0[0];
    p.shift_z_px = nz - c0[1];
  }
  return out;
}

}  // namespace lvmagp::agp
