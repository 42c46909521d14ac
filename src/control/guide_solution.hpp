// control/guide_solution.hpp: the pointing, PA and scale errors of a guide frame, from stars.
//
// `full` mode: matched pairs of measured star positions and reference positions, both in
// full-frame FITS pixels (optics/focal_plane.hpp), are fitted by a weighted least-squares
// similarity (reference -> measured: translation, rotation, scale; closed form) with iterative
// outlier rejection. Through the reference WCS (a full-frame TAN WCS describing where the
// telescope should point) this gives, at the guide pixel, the measured pointing, its error on the
// sky (arcsec, measured - reference), the PA error (deg), the scale change and per-star
// residuals. Reference positions come from a catalog through the reference WCS
// (pairs_from_catalog) or from a reference frame's pixels. `paper` mode (paper Sec. 4.3): the
// centroid of three registered stars, the 30 % flux check and the 0.3 px threshold. Pure
// functions; thread-safe. Bad input (too few or coincident stars, non-finite numbers, invalid
// options) is a core::Error; poor quality (rejected stars, large RMS) stays in the value.
// Notes:
//   1. Sign: errors are measured - reference. The mount offset that corrects the pointing is
//      MINUS the error (devices::MountOffset), the K-mirror turn
//      control::kmirror_turn_for_pa_error.
//   2. scale = measured / reference pixel distances; the plate scale changed by 1 / scale.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "astrometry/wcs.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::control {

// One star seen in this frame and where it should be.
struct StarPair {
  double x_ff = 0.0, z_ff = 0.0;          // measured, full-frame FITS pixels
  double ref_x_ff = 0.0, ref_z_ff = 0.0;  // reference, full-frame FITS pixels
  double weight = 1.0;                    // > 0; e.g. 1 / centroid variance
};

// Reference pixels of catalog stars through the reference WCS: pairs[i] = {measured[i],
// wcs.sky_to_pixel(catalog[i]), weights[i] or 1}. Sizes must match.
struct PixelPosition {
  double x_ff = 0.0, z_ff = 0.0;
};
core::Result<std::vector<StarPair>> pairs_from_catalog(std::span<const PixelPosition> measured,
                                                       std::span<const core::SkyPosition> catalog,
                                                       const astrometry::Wcs& reference_wcs,
                                                       std::span<const double> weights = {});

struct GuideSolutionOptions {
  // Fit the rotation (Req. 13). Default true; false fits translation (and scale) only.
  bool fit_rotation = true;
  // Fit the scale. Default true.
  bool fit_scale = true;
  // The rotation (counter-clockwise in the pixel axes) and scale held when not fitted, e.g. a
  // two-camera fit's while one camera is left. Defaults 0 and 1 (the reference's).
  core::Angle held_rotation;
  double held_scale = 1.0;
  // A star is rejected when its residual exceeds clip_sigma x the robust per-axis scatter
  // sigma = sqrt(median(|r|^2) / ln 4), which is never taken below min_clip_scale_px. Default 3.
  double clip_sigma = 3.0;
  // Floor of the scatter used for clipping, px. Default 0.1 (a good centroid's error): a
  // noiseless fit never clips.
  double min_clip_scale_px = 0.1;
  // Rejection rounds. Default 5.
  int max_clip_iterations = 5;
  // Fewest stars kept: 2 when rotation or scale is fitted, else 1 is enough. Default 2.
  int min_stars = 2;
  // Weighted RMS spread of the reference positions below this is "coincident stars" (no
  // rotation or scale can be measured), px. Default 1.
  double min_spread_px = 1.0;

  core::Status validate() const;
};

struct StarResidual {
  double dx_px = 0.0, dz_px = 0.0;  // measured - fitted, full-frame px
  bool rejected = false;
};

struct GuideSolution {
  // The fitted map reference -> measured: m = scale R(rotation) (r - g) + g + translation, with
  // g the guide pixel and R counter-clockwise in (x, z).
  double translation_x_px = 0.0, translation_z_px = 0.0;  // where the guide pixel's star went
  core::Angle rotation;                                   // counter-clockwise in the pixel axes
  double scale = 1.0;                                     // Note 2
  // At the guide pixel: the sky there now, and what the reference WCS puts there.
  core::SkyPosition measured_pointing;
  core::SkyPosition reference_pointing;
  // measured - reference on the sky (Note 1): gnomonic standard coordinates of the measured
  // pointing about the reference (east ~ dRA cos Dec, north), arcsec.
  double ra_error_arcsec = 0.0, dec_error_arcsec = 0.0;
  // PA of the measured field's +y (east of north at the measured pointing) minus the
  // reference's (at the reference pointing), wrapped to [-180, 180) deg.
  core::Angle pa_error;
  // Per pair, in input order.
  std::vector<StarResidual> residuals;
  int n_used = 0, n_rejected = 0;
  double rms_px = 0.0, rms_arcsec = 0.0;  // weighted RMS of |residual| over the used stars

  // Total pointing error on the sky, arcsec.
  double error_arcsec() const;
  // "n=38/40 dRA=+0.12" dDec=-0.31" dPA=+0.004deg scale=1.000012 rms=0.08px".
  std::string brief() const;
};

// The full-mode solution. guide_x/z_ff: the guide (reference) pixel in full-frame FITS pixels
// (the IFU centre (2501, 1001) by default, or a fiber's pixel). Fails on < min_stars pairs (also
// after rejection), coincident stars, a non-positive weight, non-finite positions, invalid
// options, or a WCS that cannot convert the guide pixel.
core::Result<GuideSolution> solve_guide(std::span<const StarPair> pairs,
                                        const astrometry::Wcs& reference_wcs, double guide_x_ff,
                                        double guide_z_ff,
                                        const GuideSolutionOptions& options = {});

// ---- paper mode (paper Sec. 4.3) ----------------------------------------------------------------

// A registered (or re-found) star: pixel position and flux, in one frame's pixels.
struct GuideStar {
  double x_px = 0.0, y_px = 0.0;
  double flux_adu = 0.0;
};

struct PaperGuideOptions {
  // A frame is rejected when any star's flux changed by more than this fraction. Default 0.30.
  double max_flux_change = 0.30;
  // Correct only when the centroid moved by more than this, px. Default 0.3.
  double correction_threshold_px = 0.3;
  // Side of the search window around each registered star, px (for the caller's re-finding).
  // Default 30.
  double search_box_px = 30.0;
  // Stars registered. Default 3.
  int n_stars = 3;

  core::Status validate() const;
};

struct PaperGuideStep {
  bool flux_ok = false;  // every star within max_flux_change; if false nothing else is to be used
  std::vector<double> flux_ratio;                   // current / registered, per star
  double centroid_x_px = 0.0, centroid_y_px = 0.0;  // of the current triangle
  double dx_px = 0.0, dy_px = 0.0;                  // current - registered centroid
  double offset_px = 0.0;                           // |(dx, dy)|
  bool correct = false;  // flux_ok and offset_px > correction_threshold_px
  std::string brief() const;
};

// Compares the re-found stars (same order as registered) with the registered ones. Fails on
// different sizes, fewer than 1 star, a registered flux <= 0 or non-finite numbers. The pixel
// offset goes to the sky by control::pixel_to_sky_offset (Eqs. 1-2).
core::Result<PaperGuideStep> paper_guide_step(std::span<const GuideStar> registered,
                                              std::span<const GuideStar> current,
                                              const PaperGuideOptions& options = {});

}  // namespace lvmagp::control
