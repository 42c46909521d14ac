// image/badpixel.hpp: a bad-pixel mask from dark frames (hot, cold and non-finite pixels).
//
// The darks (same size, same exposure) are median-combined pixel by pixel, which removes cosmic
// rays; the combined frame's median and robust sigma (1.4826 MAD) define the normal range; a
// pixel above median + hot_sigma * sigma (or above median + hot_adu when set) is hot, below
// median - cold_sigma * sigma cold, and a pixel that is non-finite in any dark is bad. The mask
// (non-zero = bad) is what every detector and background estimator takes. ADU throughout; pure
// function, thread-safe; a size mismatch or no frame is a core::Error.
#pragma once

#include <span>
#include <string>

#include "core/result.hpp"
#include "image/background.hpp"

namespace lvmagp::image {

struct BadPixelOptions {
  // Hot: combined dark above median + hot_sigma x robust sigma. Default 5.
  double hot_sigma = 5.0;
  // Cold/dead: below median - cold_sigma x robust sigma; 0 disables. Default 5.
  double cold_sigma = 5.0;
  // Also hot: above median + hot_adu, whatever sigma is; 0 disables. Default 0.
  double hot_adu = 0.0;

  core::Status validate() const;
};

struct BadPixelMap {
  Mask mask;  // 1 = bad
  int n_hot = 0, n_cold = 0, n_nonfinite = 0;
  double median_adu = 0.0;  // of the combined dark
  double sigma_adu = 0.0;   // robust sigma of the combined dark
  std::string brief() const;
};

core::Result<BadPixelMap> build_bad_pixel_mask(std::span<const ImageF> darks,
                                               const BadPixelOptions& options = {});

}  // namespace lvmagp::image
