// image/measure.hpp: measurement of detected stars: PSF fits, FWHM, HFD/HFR, flux, SNR, peak.
//
// For each Detection a box of (2 cutout_half + 1)^2 pixels is fitted with the elliptical
// Gaussian and (optionally) the elliptical Moffat of psf_fit.hpp, the Moffat started from the
// Gaussian solution (FWHM x 0.9, beta 3: a Gaussian fit reads a beta = 3 Moffat ~10 % wide). The
// reported position, FWHM and flux come from the model that fits: the Moffat when its chi2 is lower
// by more than moffat_aic_margin (Akaike's 2 per extra parameter), else the Gaussian (a Gaussian
// fit reads a beta = 3 Moffat 10-12 % wide). HFR is the radius enclosing half the
// background-subtracted flux inside the box (pixels sorted by distance from the fitted centre,
// linear interpolation), HFD = 2 HFR. Positions in and out: FITS pixels. A fit that fails never
// throws: the star keeps the detector's values and carries kStarFitFailed. Pure functions;
// thread-safe.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "image/background.hpp"
#include "image/detect.hpp"
#include "image/psf_fit.hpp"

namespace lvmagp::image {

enum StarFlag : std::uint32_t {
  kStarFitFailed = 1u << 0,     // no usable Gaussian fit: position/flux are the detector's
  kStarMoffatFailed = 1u << 1,  // the Moffat fit was tried and is not usable
  kStarTruncated = 1u << 2,     // the fit box was clipped by the frame edge
  kStarMasked = 1u << 3,        // masked pixels inside the fit box
  kStarMoffatTried = 1u << 4,   // a Moffat fit was run (usable or not)
};

struct MeasureOptions {
  PsfFitOptions fit;
  // Start FWHM of the fits, px; set it to the detector's FWHM. Default 3.0.
  double fwhm_guess_px = 3.0;
  // Half-size of the fit box, px; 0 = automatic, ceil(2 * fwhm_guess_px) + 1, at least 5.
  // Default 0.
  int cutout_half_px = 0;
  // measure_star() also fits a Moffat (started from the Gaussian solution) and reports the better
  // model. Default true. find_stars() sets it per star (FindStarsOptions::max_moffat).
  bool fit_moffat = true;
  // Moffat wins only if chi2_moffat + margin < chi2_gaussian. Default 2 (AIC).
  double moffat_aic_margin = 2.0;

  core::Status validate() const;
  int cutout_half() const;
};

struct Star {
  Detection detection;            // what the detector said
  double x_px = 0.0, y_px = 0.0;  // FITS pixels, from the reported model's fit
  double x_err_px = 0.0, y_err_px = 0.0;
  double flux_adu = 0.0, flux_err_adu = 0.0;
  // Flux / flux error of the Gaussian fit whichever model reports the rest (detector SNR if no
  // fit): the Moffat's total flux is degenerate with beta at low SNR (stars of PSF SNR 15 read
  // 2.3-4.8 from it), and one model for every star keeps the SNR ranking consistent.
  double snr = 0.0;
  double fwhm_px = 0.0;                  // geometric mean of the principal FWHMs
  double fwhm_x_px = 0.0;                // FWHM along the major principal axis
  double fwhm_y_px = 0.0;                // FWHM along the minor principal axis
  double angle_deg = 0.0;                // major axis from +x towards +y, (-90, 90]
  double peak_adu = 0.0;                 // highest raw pixel (background included)
  double background_adu = 0.0;           // fitted local background
  double hfr_px = 0.0, hfd_px = 0.0;     // half-flux radius / diameter
  PsfModel model = PsfModel::kGaussian;  // which fit the values above come from
  PsfFit gaussian, moffat;
  std::uint32_t flags = 0;  // StarFlag bits
  // Significance of the strongest residual peak beside the star (select.hpp blend test), sigma;
  // NaN when not tested.
  double blend_snr = std::numeric_limits<double>::quiet_NaN();
  bool measured() const { return (flags & kStarFitFailed) == 0; }
};

// Half-flux radius (px) about 0-based (cx, cy) of cutout minus background_adu; NaN when the
// total flux in the box is not positive.
double half_flux_radius(const Cutout& cutout, double cx, double cy, double background_adu);

Star measure_star(const ImageF& image, const Background& bkg, const Mask* mask,
                  const Detection& detection, const MeasureOptions& options);

// Adds the Moffat fit to a star measured without it (started from its Gaussian solution) and
// re-chooses the reported model; a star whose Gaussian fit failed is left as it is.
void add_moffat_fit(const ImageF& image, const Background& bkg, const Mask* mask, Star& star,
                    const MeasureOptions& options);

std::vector<Star> measure_stars(const ImageF& image, const Background& bkg, const Mask* mask,
                                std::span<const Detection> detections,
                                const MeasureOptions& options);

}  // namespace lvmagp::image
