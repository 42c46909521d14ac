#include "sim/world.hpp"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "sim/rng.hpp"

namespace lvmagp::sim {

namespace {
core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("focal_plane.{} is {}, {}", field, value, rule));
}
}  // namespace

core::Status FocalPlaneErrorOptions::validate() const {
  if (!(camera_offset_max_arcsec >= 0.0 && camera_offset_max_arcsec <= 600.0))
    return invalid("camera_offset_max_arcsec", camera_offset_max_arcsec, "must be in [0, 600]");
  if (!(camera_rotation_max_deg >= 0.0 && camera_rotation_max_deg <= 5.0))
    return invalid("camera_rotation_max_deg", camera_rotation_max_deg, "must be in [0, 5]");
  if (!(ifu_offset_max_arcsec >= 0.0 && ifu_offset_max_arcsec <= 600.0))
    return invalid("ifu_offset_max_arcsec", ifu_offset_max_arcsec, "must be in [0, 600]");
  if (!(plate_scale_error_max >= 0.0 && plate_scale_error_max <= 0.05))
    return invalid("plate_scale_error_max", plate_scale_error_max, "must be in [0, 0.05]");
  // A cubic term folds the frame where d(r (1 + k r^2))/dr = 1 + 3 k r^2 reaches 0: at the far
  // corner 3 |k| r^2 = 3 d / r, so |d| < r / 3 keeps it monotonic; 50 px is far inside that and
  // far beyond any refractor.
  if (!(std::abs(distortion_corner_px) <= 50.0))
    return invalid("distortion_corner_px", distortion_corner_px,
                   "must be within +-50 px (more folds or tears the frame)");
  if (!(std::abs(flexure_arcsec_per_sin_alt) <= 120.0))
    return invalid("flexure_arcsec_per_sin_alt", flexure_arcsec_per_sin_alt,
                   "must be within +-120");
  if (!(std::abs(flexure_arcsec_per_degc) <= 10.0))
    return invalid("flexure_arcsec_per_degc", flexure_arcsec_per_degc, "must be within +-10");
  return core::ok();
}

std::pair<double, double> BuiltFocalPlane::flexure_px(const FocalPlaneErrorOptions& o,
                                                      double altitude_deg, double temperature_degc,
                                                      double arcsec_per_px) const {
  const double s =
      std::sin(altitude_deg * std::numbers::pi / 180.0) - std::sin(60.0 * std::numbers::pi / 180.0);
  const double arcsec =
      o.flexure_arcsec_per_sin_alt * s + o.flexure_arcsec_per_degc * (temperature_degc - 10.0);
  const double px = arcsec / arcsec_per_px;
  return {px * flexure_dir_x, px * flexure_dir_z};
}

BuiltFocalPlane draw_focal_plane(const FocalPlaneErrorOptions& o, std::uint64_t seed,
                                 const std::vector<std::string>& cameras, double far_corner_px,
                                 double arcsec_per_px) {
  Rng rng(seed);
  auto in_disc = [&rng](double radius, double& x, double& z) {
    const double r = radius * std::sqrt(rng.uniform());
    const double a = 2.0 * std::numbers::pi * rng.uniform();
    x = r * std::cos(a);
    z = r * std::sin(a);
  };
  auto symmetric = [&rng](double max) { return max * (2.0 * rng.uniform() - 1.0); };
  BuiltFocalPlane b;
  for (const std::string& name : cameras) {
    BuiltFocalPlane::Camera c;
    in_disc(o.camera_offset_max_arcsec / arcsec_per_px, c.shift_x_px, c.shift_z_px);
    c.rotation_deg = symmetric(o.camera_rotation_max_deg);
    b.cameras.emplace(name, c);
  }
  in_disc(o.ifu_offset_max_arcsec / arcsec_per_px, b.ifu_x_px, b.ifu_z_px);
  b.scale_factor = 1.0 + symmetric(o.plate_scale_error_max);
  const double sign = rng.uniform() < 0.5 ? -1.0 : 1.0;
  b.distortion_k =
      far_corner_px > 0.0 ? sign * o.distortion_corner_px / std::pow(far_corner_px, 3) : 0.0;
  const double a = 2.0 * std::numbers::pi * rng.uniform();
  b.flexure_dir_x = std::cos(a);
  b.flexure_dir_z = std::sin(a);
  return b;
}

std::string world_names() {
  return "ideal, lco";
}

}  // namespace lvmagp::sim
