// web/frame_png.hpp: an AG frame as the page shows it: block-averaged to at most `max_width`
// pixels across, stretched so that faint stars show (asinh from 2 sigma below the sky to the
// brightest 0.1 % or 50 sigma above the sky), 8-bit grey, PNG-encoded (libpng). Rows keep the
// frame's storage order: PNG row 0 is FITS row 1, so 0-based frame pixels (x, y) are at (x / f, y /
// f) in the PNG, f = the returned `binning`. Errors: kInvalidArgument for an empty image or
// max_width < 1; kInternal when libpng fails. Threads: pure; safe from any thread.
#pragma once

#include <cstdint>
#include <string>

#include "core/result.hpp"
#include "image/image.hpp"

namespace lvmagp::web {

struct FramePng {
  std::string png;  // the encoded bytes
  int width = 0;    // of the PNG
  int height = 0;
  int binning = 1;  // frame pixels per PNG pixel along each axis
};

core::Result<FramePng> render_frame_png(const image::ImageF& frame, int max_width = 1024);

}  // namespace lvmagp::web
