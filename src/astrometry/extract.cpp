#include "astrometry/extract.hpp"

namespace lvmagp::astrometry {

image::DaofindOptions solve_daofind_options() {
  image::DaofindOptions o;
  o.sharp_hi = std::numeric_limits<double>::infinity();
  return o;
}

core::Status ExtractOptions::validate() const {
  if (auto v = background.validate(); !v) return v;
  return daofind.validate();
}

core::Result<std::vector<ImageStar>> extract_stars(const image::ImageF& pixels,
                                                   const ExtractOptions& options) {
  if (auto v = options.validate(); !v) return tl::unexpected(v.error());
  auto background = image::estimate_background(pixels, options.background);
  if (!background) return tl::unexpected(background.error());
  auto detections = image::DaofindDetector{options.daofind}.detect(pixels, *background);
  if (!detections) return tl::unexpected(detections.error());
  std::vector<ImageStar> stars;
  stars.reserve(detections->stars.size());
  for (const auto& d : detections->stars) stars.push_back({d.x_px, d.y_px, d.flux_adu});
  return stars;
}

}  // namespace lvmagp::astrometry
