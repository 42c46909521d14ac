// image/background.hpp: a smooth sky background and its RMS, as a coarse mesh evaluated anywhere.
//
// The frame is cut into meshes of mesh_px x mesh_px; each mesh gets a robust level and RMS
// (SExtractor's estimator), the mesh grid is median-filtered, and level/RMS at any pixel come
// from bilinear interpolation between mesh centres. Two estimators fill the same grid: SEP's
// sep_background (libsep, SExtractor's own code) and a faster built-in mesh median that the tests
// show agrees with SEP. Units: ADU. Pixel arguments of the evaluators are 0-based array indices
// (internal helpers); no star positions cross this header. Background is a plain value, safe to
// share const across threads. Failures (empty frame, mesh too large, no finite pixel) return
// core::Result errors; nothing throws.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "image/image.hpp"

namespace lvmagp::image {

// Bad-pixel mask: same size as the frame, non-zero marks a pixel to ignore.
using Mask = Image<std::uint8_t>;

enum class BackgroundMethod {
  kMesh,  // built-in: median/MAD of a subsample per mesh, SExtractor mode; fast (default)
  kSep,   // libsep sep_background (SExtractor's histogram mode), the reference
};

struct BackgroundOptions {
  BackgroundMethod method = BackgroundMethod::kMesh;
  // Mesh size in pixels, both axes. Default 128 (SExtractor's BACK_SIZE is 64; the LVM guide
  // sky is smooth on 2' scales, and 128 px meshes of 1024 samples cost a quarter of 64 px ones).
  int mesh_px = 128;
  // Median filter over the mesh grid, in meshes (odd). Default 3 (SExtractor BACK_FILTERSIZE).
  int filter_meshes = 3;
  // kMesh only: use every sample_stride-th pixel along both axes of a mesh. Default 4 (a 128 px
  // mesh gives 1024 samples: the mode scatters by ~0.07 sigma; background_test shows the result
  // matches SEP's, which reads every pixel, to 0.2 sigma).
  int sample_stride = 4;
  // kMesh only: clipping half-width in RMS units for the clipped mean. Default 3 (SExtractor).
  double clip_sigma = 3.0;

  core::Status validate() const;
};

class Background {
 public:
  Background() = default;
  // A grid of nx x ny mesh values for a width x height frame meshed by mesh_px (for tests and the
  // estimators; level/rms are row-major, x fastest).
  Background(int width, int height, int mesh_px, int nx, int ny, std::vector<float> level,
             std::vector<float> rms);
  // A constant background (level, rms) over a width x height frame.
  static Background constant(int width, int height, double level_adu, double rms_adu);

  int width() const { return width_; }
  int height() const { return height_; }
  // Level and RMS (ADU) at 0-based pixel (ix, iy), bilinear between mesh centres, clamped at
  // the outer half-meshes.
  double level_at(double ix, double iy) const { return interpolate(level_, ix, iy); }
  double rms_at(double ix, double iy) const { return interpolate(rms_, ix, iy); }
  // Medians over the mesh grid.
  double global_level_adu() const { return global_level_; }
  double global_rms_adu() const { return global_rms_; }
  // Smallest mesh RMS (a lower bound of rms_at anywhere).
  double min_rms_adu() const { return min_rms_; }
  // Full-frame maps (allocates width x height floats).
  ImageF level_map() const;
  ImageF rms_map() const;
  // Writes row iy of level into out (width floats), for streaming subtraction.
  void level_row(int iy, float* out) const;
  // out[k] = level_at(x0 + k, iy) for k < n, the same values at a fraction of the cost (the
  // row's interpolation weights once); any x0, n.
  void level_span(int iy, int x0, int n, double* out) const;

  std::string brief() const;

 private:
  double interpolate(const std::vector<float>& grid, double ix, double iy) const;
  void fill_xrows();
  int width_ = 0, height_ = 0, mesh_px_ = 1, nx_ = 0, ny_ = 0;
  std::vector<float> level_, rms_;
  std::vector<float> xrows_;  // ny_ rows of width_: level_ interpolated along x (level_row)
  double global_level_ = 0.0, global_rms_ = 0.0, min_rms_ = 0.0;
};

// Estimates the background of image (mask optional, same size, non-zero = ignore; NaN pixels are
// ignored too). Meshes with fewer than half their samples usable take the median of the others.
core::Result<Background> estimate_background(const ImageF& image, const BackgroundOptions& options,
                                             const Mask* mask = nullptr);

// out[x] = in[x] - level[x] for x < n, 0 where in[x] is non-finite or mask[x] != 0 (mask may be
// null); returns how many in[x] were non-finite. Branch-free and vectorised (the detectors' row
// cleaning); the four arrays must not overlap.
int subtract_level_row(const float* in, const float* level, const std::uint8_t* mask, float* out,
                       int n);

// Converts a Mono16 frame to float (the type every detector works on).
ImageF to_float(const ImageU16& image);
// The same minus a scaled dark (same size, else an empty image), in one pass: each pixel is
// float(frame) - float(dark_scale * dark), as subtracting from to_float(image) would give.
ImageF to_float(const ImageU16& image, const ImageF& dark, double dark_scale);

}  // namespace lvmagp::image
