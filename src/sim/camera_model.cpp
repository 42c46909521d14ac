#include "sim/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "sim/rng.hpp"

namespace lvmagp::sim {

namespace {
constexpr double kArcsecPerRad = 180.0 * 3600.0 / std::numbers::pi;

core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("camera {} = {} is invalid: {}", field, value, rule));
}

bool finite_positive(double v) {
  return std::isfinite(v) && v > 0.0;
}
}  // namespace

double CameraModel::plate_scale_arcsec_per_px() const {
  return kArcsecPerRad * (pixel_size_um * 1e-3) / focal_length_mm;
}

double CameraModel::half_diagonal_deg() const {
  return 0.5 * std::hypot(width_px, height_px) * plate_scale_arcsec_per_px() / 3600.0;
}

double CameraModel::focal_ratio() const {
  return focal_length_mm / aperture_mm;
}

double CameraModel::collecting_area_cm2() const {
  const double d_cm = aperture_mm / 10.0;
  return std::numbers::pi / 4.0 * d_cm * d_cm * (1.0 - central_obstruction * central_obstruction);
}

double CameraModel::star_e_per_s(double mag) const {
  return zero_point_e_per_s_cm2 * collecting_area_cm2() * std::pow(10.0, -0.4 * mag);
}

double CameraModel::sky_e_per_px_s(double mag_per_arcsec2) const {
  const double scale = plate_scale_arcsec_per_px();
  return star_e_per_s(mag_per_arcsec2) * scale * scale;
}

core::Status CameraModel::validate() const {
  if (name.empty())
    return core::fail(core::ErrorCode::kInvalidArgument, "camera name is empty: it must be set");
  if (width_px < 1 || width_px > 65536)
    return invalid("width_px", width_px, "must be in [1, 65536]");
  if (height_px < 1 || height_px > 65536)
    return invalid("height_px", height_px, "must be in [1, 65536]");
  if (!finite_positive(pixel_size_um))
    return invalid("pixel_size_um", pixel_size_um, "must be > 0");
  if (!finite_positive(focal_length_mm))
    return invalid("focal_length_mm", focal_length_mm, "must be > 0");
  if (!finite_positive(aperture_mm)) return invalid("aperture_mm", aperture_mm, "must be > 0");
  if (!(central_obstruction >= 0.0 && central_obstruction < 1.0))
    return invalid("central_obstruction", central_obstruction, "must be in [0, 1)");
  if (!finite_positive(zero_point_e_per_s_cm2))
    return invalid("zero_point_e_per_s_cm2", zero_point_e_per_s_cm2, "must be > 0");
  if (!finite_positive(gain_e_per_adu))
    return invalid("gain_e_per_adu", gain_e_per_adu, "must be > 0");
  if (!(std::isfinite(read_noise_e) && read_noise_e >= 0.0))
    return invalid("read_noise_e", read_noise_e, "must be >= 0");
  if (!(std::isfinite(dark_e_per_s) && dark_e_per_s >= 0.0))
    return invalid("dark_e_per_s", dark_e_per_s, "must be >= 0");
  if (!(std::isfinite(bias_adu) && bias_adu >= 0.0 && bias_adu < max_adu))
    return invalid("bias_adu", bias_adu, "must be in [0, max_adu)");
  if (!finite_positive(full_well_e)) return invalid("full_well_e", full_well_e, "must be > 0");
  if (max_adu < 1 || max_adu > 65535) return invalid("max_adu", max_adu, "must be in [1, 65535]");
  const long long pixels = static_cast<long long>(width_px) * height_px;
  if (hot_pixel_count < 0 || hot_pixel_count > pixels / 4)
    return invalid("hot_pixel_count", hot_pixel_count, "must be in [0, a quarter of the pixels]");
  if (!finite_positive(hot_pixel_min_e_per_s))
    return invalid("hot_pixel_min_e_per_s", hot_pixel_min_e_per_s, "must be > 0");
  if (!(std::isfinite(hot_pixel_max_e_per_s) && hot_pixel_max_e_per_s >= hot_pixel_min_e_per_s))
    return invalid("hot_pixel_max_e_per_s", hot_pixel_max_e_per_s,
                   "must be finite and >= hot_pixel_min_e_per_s");
  if (!finite_positive(focus_um_per_dt))
    return invalid("focus_um_per_dt", focus_um_per_dt, "must be > 0");
  if (warm_column_count < 0 || warm_column_count > width_px / 4)
    return invalid("warm_column_count", warm_column_count,
                   "must be in [0, a quarter of the columns]");
  if (!finite_positive(warm_column_min_e_per_s))
    return invalid("warm_column_min_e_per_s", warm_column_min_e_per_s, "must be > 0");
  if (!(std::isfinite(warm_column_max_e_per_s) &&
        warm_column_max_e_per_s >= warm_column_min_e_per_s))
    return invalid("warm_column_max_e_per_s", warm_column_max_e_per_s,
                   "must be finite and >= warm_column_min_e_per_s");
  if (!(prnu_rms >= 0.0 && prnu_rms <= 0.1))
    return invalid("prnu_rms", prnu_rms, "must be in [0, 0.1]");
  if (!(vignetting_at_far_corner >= 0.0 && vignetting_at_far_corner <= 0.9))
    return invalid("vignetting_at_far_corner", vignetting_at_far_corner, "must be in [0, 0.9]");
  if (optical_axis_px &&
      !(std::isfinite((*optical_axis_px)[0]) && std::isfinite((*optical_axis_px)[1])))
    return invalid("optical_axis_px", (*optical_axis_px)[0], "must be finite");
  return core::ok();
}

std::vector<WarmColumn> warm_column_map(const CameraModel& camera) {
  // Its own stream of the camera's seed, so adding columns moves no hot pixel.
  Rng rng(seed_from_name(camera.name.c_str(),
                         0x77a2c01u ^ static_cast<std::uint64_t>(camera.width_px)));
  std::set<int> taken;
  std::vector<WarmColumn> map;
  const double log_min = std::log(camera.warm_column_min_e_per_s);
  const double log_max = std::log(camera.warm_column_max_e_per_s);
  while (static_cast<int>(map.size()) < camera.warm_column_count) {
    const int x =
        1 + static_cast<int>(rng.next_u64() % static_cast<std::uint64_t>(camera.width_px));
    const double rate = std::exp(log_min + (log_max - log_min) * rng.uniform());
    if (!taken.insert(x).second) continue;
    map.push_back(WarmColumn{x, rate});
  }
  std::sort(map.begin(), map.end(),
            [](const WarmColumn& a, const WarmColumn& b) { return a.x_px < b.x_px; });
  return map;
}

double prnu_factor(std::uint64_t salt, double prnu_rms, int ix, int iy) {
  // splitmix64 of (salt, pixel); the sum of two uniforms on [-0.5, 0.5) has variance 1/6.
  std::uint64_t z = salt ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(iy)) << 32 |
                            static_cast<std::uint32_t>(ix));
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  const double u1 = static_cast<double>(z & 0xffffffffu) / 4294967296.0 - 0.5;
  const double u2 = static_cast<double>(z >> 32) / 4294967296.0 - 0.5;
  return 1.0 + prnu_rms * (u1 + u2) * 2.449489742783178;  // sqrt(6)
}

std::vector<HotPixel> hot_pixel_map(const CameraModel& camera) {
  // Seeded by the name and the chip size only, so the map is a property of the camera.
  const std::uint64_t salt = (static_cast<std::uint64_t>(camera.width_px) << 32) ^
                             static_cast<std::uint64_t>(camera.height_px);
  Rng rng(seed_from_name(camera.name.c_str(), salt));
  std::set<std::pair<int, int>> taken;
  std::vector<HotPixel> map;
  map.reserve(static_cast<std::size_t>(camera.hot_pixel_count));
  const double log_min = std::log(camera.hot_pixel_min_e_per_s);
  const double log_max = std::log(camera.hot_pixel_max_e_per_s);
  while (static_cast<int>(map.size()) < camera.hot_pixel_count) {
    const int x =
        1 + static_cast<int>(rng.next_u64() % static_cast<std::uint64_t>(camera.width_px));
    const int y =
        1 + static_cast<int>(rng.next_u64() % static_cast<std::uint64_t>(camera.height_px));
    const double rate = std::exp(log_min + (log_max - log_min) * rng.uniform());
    if (!taken.insert({y, x}).second) continue;
    map.push_back(HotPixel{x, y, rate});
  }
  std::sort(map.begin(), map.end(), [](const HotPixel& a, const HotPixel& b) {
    return a.y_px != b.y_px ? a.y_px < b.y_px : a.x_px < b.x_px;
  });
  return map;
}

}  // namespace lvmagp::sim
