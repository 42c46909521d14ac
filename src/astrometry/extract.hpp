// astrometry/extract.hpp: the star list a plate solve starts from, extracted from a frame.
//
// extract_stars() runs image/'s mesh background and DAOFIND on a float frame and returns the
// detections as ImageStars (FITS pixels, (1, 1) = centre of the first pixel; flux = DAOFIND's
// kernel-footprint flux above background, ADU). Its DAOFIND settings differ from image/'s
// defaults in one place, the sharpness upper limit (see ExtractOptions::daofind). Pure function,
// thread-safe; a frame without stars is an empty list; bad options or a frame the background
// cannot be estimated on are core::Errors.
#pragma once

#include <limits>
#include <vector>

#include "astrometry/solver.hpp"
#include "core/result.hpp"
#include "image/background.hpp"
#include "image/daofind.hpp"
#include "image/image.hpp"

namespace lvmagp::astrometry {

// image/'s DAOFIND defaults with no sharpness upper limit (sharp_hi = +inf): hot pixels are
// rejected by hot_pixel_ratio (0.8 of a lone hot pixel's sharpness) alone. photutils' sharp_hi 1.0
// is below that for the default 3 px kernel (1/K(0,0) = 2.09, so 0.8 of it is 1.67) and cuts
// stars narrower than the kernel: in 1" seeing (~1 px FWHM on LVM's guiders) rendered stars sit at
// 0.38-0.59 of a hot pixel's sharpness (0.8-1.2 absolute), hot pixels at 0.96-1.01, and
// sharp_hi = 1 dropped 160 of 214 real stars of such a frame
// (tests/sim/solve_on_rendered_test.cpp).
image::DaofindOptions solve_daofind_options();

struct ExtractOptions {
  // Background mesh. Default image/'s defaults.
  image::BackgroundOptions background;
  // DAOFIND. Default solve_daofind_options().
  image::DaofindOptions daofind = solve_daofind_options();

  core::Status validate() const;
};

core::Result<std::vector<ImageStar>> extract_stars(const image::ImageF& pixels,
                                                   const ExtractOptions& options = {});

}  // namespace lvmagp::astrometry
