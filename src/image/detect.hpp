// image/detect.hpp: the star-detector interface shared by DAOFIND and SEP.
//
// A Detector finds candidate stars in a float frame given its Background (background.hpp) and an
// optional bad-pixel Mask, and returns Detections: positions in FITS pixels ((1, 1) = centre of
// the first pixel), fluxes and peaks in ADU above the local background, and DAOFIND's shape
// statistics (sharpness, roundness) for every detector, so hot pixels are rejected the same way
// whichever detector ran. Detectors hold only their options: detect() is const and may be called
// from several threads at once. A frame without stars is an empty list, not an error; errors
// (frame/background/mask size mismatch, a library failure) come back as core::Error.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "image/background.hpp"
#include "image/image.hpp"

namespace lvmagp::image {

// Per-detection flags (bit mask).
enum DetectionFlag : std::uint32_t {
  kDetectionTruncated = 1u << 0,  // the detection footprint touches the frame edge
  kDetectionDeblended = 1u << 1,  // SEP: the object was split from a blend
  kDetectionMasked = 1u << 2,     // a masked pixel lies in the detection footprint
  kDetectionOnLine =
      1u << 3,  // part of a chain on a line: a trail or a column (linear_features.hpp)
};

struct Detection {
  double x_px = 0.0;  // FITS pixel x of the detector's centroid
  double y_px = 0.0;  // FITS pixel y
  int peak_ix = 0;    // 0-based pixel of the (unconvolved) peak
  int peak_iy = 0;
  double peak_adu = 0.0;  // highest raw pixel value (background included): saturation tests
  double peak_above_bkg_adu = 0.0;
  double flux_adu = 0.0;        // detector's flux above background (DAOFIND: kernel footprint sum)
  double background_adu = 0.0;  // local background level at the peak
  double snr = 0.0;             // matched-filter significance of the peak (convolved / its noise)
  double sharpness = 0.0;       // DAOFIND sharpness (Stetson 1987); a lone hot pixel is ~1/K(0,0)
  double roundness1 = 0.0;      // DAOFIND symmetry roundness
  double roundness2 = 0.0;      // DAOFIND marginal-fit roundness
  // Standard deviations of the three statistics from the background noise alone (the background
  // RMS propagated through each statistic's linear numerator at the measured denominator).
  double sharpness_err = 0.0;
  double roundness1_err = 0.0;
  double roundness2_err = 0.0;
  int npix = 0;             // pixels above threshold (SEP) or in the footprint (DAOFIND)
  std::uint32_t flags = 0;  // DetectionFlag bits
};

struct DetectionList {
  std::vector<Detection> stars;
  int n_rejected_sharp = 0;  // candidates dropped by the sharpness/hot-pixel test
  int n_rejected_round = 0;  // ... by the roundness limits
  int n_rejected_peak = 0;   // ... by peak_max_adu
  int n_on_lines = 0;        // kept, but flagged kDetectionOnLine (find_stars, find_sources)
  std::string brief() const;
};

enum class DetectorKind { kDaofind, kSep };
std::string_view to_string(DetectorKind kind);
core::Result<DetectorKind> parse_detector_kind(std::string_view name);  // "daofind" | "sep"

class Detector {
 public:
  virtual ~Detector() = default;
  // Finds stars; mask (optional, same size, non-zero = bad) pixels never contribute to a star.
  virtual core::Result<DetectionList> detect(const ImageF& image, const Background& background,
                                             const Mask* mask = nullptr) const = 0;
  virtual DetectorKind kind() const = 0;
};

}  // namespace lvmagp::image
