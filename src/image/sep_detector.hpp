// image/sep_detector.hpp: SEP (libsep, SExtractor's extraction) behind the Detector interface.
//
// The frame minus the Background is thresholded at threshold_sigma times the noise of the frame
// after SExtractor's default 3x3 filter (SepOptions::sextractor_threshold: of the pixel RMS),
// connected pixels (>= min_area) are deblended (deblend_nthresh levels, deblend_cont contrast) and
// cleaned. Each object then gets the DAOFIND statistics at its peak pixel (daofind.hpp, kernel of
// shape.fwhm_px) and, with reject_hot_pixels, the DAOFIND sharpness/hot-pixel test: SEP alone
// reports lone hot pixels as stars (15-16 per LVM frame at 5 sigma). SEP works 0-based; positions
// out are FITS pixels (+1 at the call). SEP's process-wide settings (pixel stack, sub-object limit)
// are left untouched; a pixel-stack overflow in a very crowded frame is returned as an error.
#pragma once

#include "image/daofind.hpp"
#include "image/detect.hpp"

namespace lvmagp::image {

struct SepOptions {
  // Threshold in units of the noise of the filtered frame (with filter; threshold_sigma times
  // sqrt(sum k^2) / sum k of the global background RMS, 0.375 for the 3x3 kernel), or of the global
  // background RMS without the filter or with sextractor_threshold. Default 5.
  double threshold_sigma = 5.0;
  // true: SExtractor's (and python sep's) units, threshold_sigma times the pixel RMS applied to
  // the normalized filtered frame, whose noise is only 0.375 of it: 5 sigma is then 13.3 sigma of
  // the filtered noise, and measured on rendered uncrowded frames SEP found only 118-122 of 136
  // stars of PSF SNR > 10. Default false.
  bool sextractor_threshold = false;
  // Minimum connected pixels above threshold. Default 5 (SExtractor DETECT_MINAREA).
  int min_area = 5;
  // Filter with SExtractor's default 3x3 kernel {1 2 1; 2 4 2; 1 2 1}. Default true.
  bool filter = true;
  // Deblending levels and minimum contrast. Defaults 32, 0.005 (SExtractor).
  int deblend_nthresh = 32;
  double deblend_cont = 0.005;
  // Cleaning of spurious detections near bright objects. Defaults true, 1.0 (SExtractor).
  bool clean = true;
  double clean_param = 1.0;
  // Apply DAOFIND's sharpness and hot-pixel limits (shape.sharp_*, shape.hot_pixel_ratio) at each
  // object's peak. Default true.
  bool reject_hot_pixels = true;
  // Kernel and limits for those statistics; shape.threshold_sigma is not used.
  DaofindOptions shape;

  core::Status validate() const;
};

class SepDetector final : public Detector {
 public:
  explicit SepDetector(SepOptions options) : options_(std::move(options)) {}
  core::Result<DetectionList> detect(const ImageF& image, const Background& background,
                                     const Mask* mask = nullptr) const override;
  DetectorKind kind() const override { return DetectorKind::kSep; }
  const SepOptions& options() const { return options_; }

 private:
  SepOptions options_;
};

}  // namespace lvmagp::image
