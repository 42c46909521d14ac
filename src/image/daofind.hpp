// image/daofind.hpp: DAOFIND (Stetson 1987) with photutils DAOStarFinder semantics, in C++.
//
// The frame is convolved with DAOFIND's kernel: a round Gaussian of fwhm_px, peak 1, cut to
// pixels within sigma_radius sigma, minus its mean and scaled so the result is the least-squares
// amplitude of a Gaussian-plus-constant at each pixel (photutils _StarFinderKernel). The circular
// footprint is split into rows of equal half-width, so the convolution is separable per row width
// (exactly the photutils kernel, ~2(2h+1) operations per pixel, no per-pixel allocation). Peaks
// are local maxima over the footprint above threshold_sigma times the filter's amplitude noise
// (default: the known-background Gaussian filter, DaofindFilter::kMatched; photutils' zero-mean
// kernel with rms * relerr as DaofindFilter::kPhotutils). Each peak gets sharpness, roundness1/2
// and the marginal-fit centroid, and is kept only inside the limits. Pixels within the kernel
// half-width of the frame edge are never peaks (photutils exclude_border=True). Positions out are
// FITS pixels. Notes: (1) DAOFIND's centroid is 1.4-6x above the Cramer-Rao bound; final positions
// come from psf_fit. (2) A lone hot pixel has sharpness 1/K(0,0) (the kernel's central weight),
// which for small kernels lies inside photutils' [0.2, 1.0]; hot_pixel_ratio rejects it.
#pragma once

#include <limits>
#include <vector>

#include "core/result.hpp"
#include "image/detect.hpp"

namespace lvmagp::image {

// The filter whose local maxima are the candidate peaks. threshold_sigma is always in units of
// that filter's own noise at the pixel (white noise of the background RMS through the weights),
// so a noise frame gives the same false-peak rate under either filter.
enum class DaofindFilter {
  // The background-subtracted frame convolved with the footprint's Gaussian g (not zero-mean),
  // scaled to the least-squares amplitude with the background known: weights g / sum g^2, noise
  // rms / sqrt(sum g^2). Measured for Moffat (beta 3) stars of FWHM 2.5-3 px at sigma_radius 2:
  // 0.89-0.97 of the optimal (PSF-fit) SNR; on rendered uncrowded 1600x1100 frames at 5 sigma,
  // 100 % of stars of PSF SNR > 10 and 0-1 noise peaks per frame (tests/sim/
  // detect_on_rendered_test.cpp). It relies on the Background level being unbiased (a 0.3 sigma
  // bias gave 11-22 noise peaks per frame before background.cpp's quantized median).
  kMatched,
  // photutils DAOStarFinder, as the paper used it: the zero-mean kernel (Gaussian plus a free
  // constant), noise rms * relerr(). Immune to background errors, but reaches only 0.32-0.41 of
  // the optimal SNR, so at 5 sigma it misses 2-4 % of stars of PSF SNR 10-14.
  kPhotutils,
};

struct DaofindOptions {
  // FWHM of the Gaussian kernel, px. Default 3.0 (2-3" seeing on LVM's 1.01"/px guiders). The
  // footprint is r <= sigma_radius sigma: below fwhm_px = 2.36 / sigma_radius (1.18 px at the
  // default 2) it is the centre pixel alone and nothing is ever detected (no sharpness).
  double fwhm_px = 3.0;
  // Detection threshold in units of the detection filter's own noise at the pixel (DaofindFilter).
  // Default 5.5: the matched filter reads stars of PSF SNR 10 at 9-9.7 sigma, and on rendered
  // 1600x1100 frames 5 sigma let ~0.9 noise peaks per frame through (7 of 1203 detections over 8
  // frames), 5.5 sigma 3 of 1196 with the same completeness (a blank sky: none).
  double threshold_sigma = 5.5;
  // Kernel truncation radius in Gaussian sigmas (photutils sigma_radius). Default 2.0, not
  // photutils' 1.5: at 1.5 a 3 px FWHM footprint is only 3x3 and at 5 sigma misses ~12 % of SNR
  // 10-20 stars (tests/image/daofind_test.cpp measures 100 % with 2.0, no extra spurious).
  double sigma_radius = 2.0;
  // Sharpness limits (photutils sharplo/sharphi). Defaults 0.2, 1.0. DAOFIND's sharp_hi = 1 also
  // cuts undersampled stars: against a 3 px kernel a FWHM 1 px star reads sharpness 0.98-1.41
  // (photutils and this port alike; 2/25 kept by photutils, 3/25 here), FWHM 1.5 px 0.73-0.98.
  // For such seeing raise sharp_hi (2.0 keeps them all; hot_pixel_ratio still rejects hot
  // pixels: tests/image/daofind_test.cpp); a kernel of the stars' own 1 px FWHM does not help
  // (see fwhm_px).
  double sharp_lo = 0.2;
  double sharp_hi = 1.0;
  // Roundness limits, applied to roundness1 and roundness2 (photutils roundlo/roundhi).
  double round_lo = -1.0;
  double round_hi = 1.0;
  // The sharpness and roundness limits are widened by this many of the statistic's own noise
  // (Detection::sharpness_err, roundness*_err: white background noise through the statistic), so
  // a faint star is not dropped for the noise in its shape. Default 3; 0 = photutils' fixed
  // limits. Measured on rendered frames: with fixed limits 1-2 % of stars of PSF SNR 10-12 fall
  // outside (sharpness 1.18, roundness1 -1.09 at zero-mean SNR ~4, where sharpness scatters by
  // ~0.25). hot_pixel_ratio is never widened, so hot pixels stay rejected.
  double shape_noise_sigma = 3.0;
  // Reject peaks whose highest pixel above background exceeds this (photutils peakmax). Default:
  // none (saturation is a selection rule, select.hpp).
  double peak_max_adu = std::numeric_limits<double>::infinity();
  // Reject a peak whose sharpness exceeds this fraction of a lone hot pixel's sharpness
  // (1/K(0,0)). Default 0.8. Measured for the default 3 px kernel (1/K(0,0) = 2.09, noiseless
  // Gaussian stars): a star of the kernel FWHM sits at 0.29 of it, FWHM 1.5 px at 0.48, FWHM
  // 1 px at 0.71; a hot pixel at 1.0 (minus noise). 0 disables.
  double hot_pixel_ratio = 0.8;
  // Detection filter (see DaofindFilter). Default kMatched.
  DaofindFilter filter = DaofindFilter::kMatched;
  // With kMatched: a peak must also stand out of its surroundings, its zero-mean
  // (photutils) amplitude above local_threshold_sigma * rms * relerr() (a star's zero-mean SNR
  // is ~0.4 of its known-background SNR; noise on a bright star's wings has no such contrast).
  double local_threshold_sigma = 2.5;
  // Keep only the brightest N by SNR (photutils brightest). Default 0 = all.
  int max_stars = 0;

  core::Status validate() const;
};

// The DAOFIND kernel of one FWHM: weights and the per-star statistics. A plain value.
class DaofindKernel {
 public:
  explicit DaofindKernel(const DaofindOptions& options);
  int half_size() const { return half_; }
  int npix() const { return npix_; }         // pixels in the circular footprint
  double relerr() const { return relerr_; }  // 1/sqrt(denom): noise gain of the kernel
  double center_weight() const { return weight(0, 0); }
  // Masked, zero-mean kernel weight at offset (i, j), |i|,|j| <= half_size().
  double weight(int i, int j) const { return kernel_[(j + half_) * size_ + (i + half_)]; }
  // Known-background matched filter over the same footprint: g / sum g^2 (0 outside), and its
  // noise gain 1 / sqrt(sum g^2).
  double match_weight(int i, int j) const { return match_[(j + half_) * size_ + (i + half_)]; }
  double match_relerr() const { return match_relerr_; }
  bool in_footprint(int i, int j) const { return mask_[(j + half_) * size_ + (i + half_)] != 0; }
  // Half-width of footprint row j (-1 if the row is empty).
  int row_half_width(int j) const { return row_width_[j + half_]; }
  double gauss_1d(int i) const { return g1_[i + half_]; }
  // A pixel more than 10 rms above the background whose 4-neighbours all lie below this fraction
  // of its excess is a lone hot pixel: min(0.2, half the neighbour/peak ratio of a Gaussian star
  // of the kernel FWHM), so no star of that FWHM is ever taken for one (0.2 at 3 px, 0.15 at
  // 1.5 px, 0.03 at 1 px).
  double lone_ratio() const { return lone_ratio_; }

  // DAOFIND statistics of the peak at 0-based (ix, iy): all Detection fields. Returns false if
  // the marginal fits have non-positive amplitude (DAOFIND rejects such a peak) or the kernel
  // does not fit inside the frame.
  bool measure(const ImageF& image, const Background& bkg, const Mask* mask, int ix, int iy,
               Detection& out) const;

 private:
  double sigma_ = 1.0;
  int half_ = 2, size_ = 5, npix_ = 0;
  double denom_ = 1.0, relerr_ = 1.0, gbar_ = 0.0, match_relerr_ = 1.0;
  // Sums of squared weights of the linear numerators of sharpness, roundness1 and the marginal
  // amplitude difference of roundness2 (noise propagation, Detection::*_err).
  double sharp_w2_ = 1.0, round1_w2_ = 1.0, round2_w2_ = 1.0;
  double lone_ratio_ = 0.2;
  std::vector<double> g1_, gauss_, kernel_, match_;
  std::vector<int> row_width_;
  std::vector<unsigned char> mask_;
};

class DaofindDetector final : public Detector {
 public:
  explicit DaofindDetector(DaofindOptions options) : options_(options) {}
  core::Result<DetectionList> detect(const ImageF& image, const Background& background,
                                     const Mask* mask = nullptr) const override;
  DetectorKind kind() const override { return DetectorKind::kDaofind; }
  const DaofindOptions& options() const { return options_; }

 private:
  DaofindOptions options_;
};

// Applies the shared DAOFIND limits (sharpness, roundness, hot pixel, peak) to one detection;
// returns 0 if kept, else 1 = sharpness/hot pixel, 2 = roundness, 3 = peak.
int daofind_reject_reason(const Detection& d, const DaofindOptions& options,
                          const DaofindKernel& kernel);

}  // namespace lvmagp::image
