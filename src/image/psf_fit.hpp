// image/psf_fit.hpp: weighted 2-D PSF fits of one star: elliptical Gaussian and elliptical Moffat.
//
// A Cutout (background-subtracted-free data of a small box, with its background RMS) is fitted
// by bounded Levenberg-Marquardt (Eigen normal equations, hand-written analytic Jacobians) under
// the noise model var_i = rms_bkg^2 + max(model_i - B, 0) / gain (ADU^2; rms_bkg from the
// Background already holds sky and read noise, floored at read_noise/gain). Pass 1 weights from
// the data, pass 2 from the pass-1 model, so the estimate is the weighted least-squares / Gaussian
// approximation to Poisson+read-noise maximum likelihood. Models (q = dx^T P dx, P symmetric
// positive definite, x,y = pixel centres):
//   Gaussian: B + A exp(-q/2), P = (Sigma + I/12)^-1: pixel integration approximated by adding
//             the box's variance 1/12 px^2 (FWHM reported from Sigma, i.e. deconvolved from the
//             pixel); flux = 2 pi A / sqrt(det P).
//   Moffat:   B + A <(1 + q/beta)^-beta>, q = dx^T P' dx, averaged over 2x2 Gauss-Legendre
//             points per pixel; fitted in eta = 1/beta, so the Gaussian exp(-q) is the smooth
//             eta -> 0 limit (beta on its upper bound = a Gaussian star: kAtBound);
//             FWHM = 2 alpha sqrt(2^(1/beta) - 1) per axis (alpha^2 = beta x eigenvalues of P'^-1);
//             flux = pi A alpha_1 alpha_2 / (beta - 1).
// Uncertainties are sqrt(diag((J^T W J)^-1)) at the solution (not rescaled by chi2); derived ones
// (FWHM, flux) by linear propagation. Positions in and out are FITS pixels. Nothing throws: a fit
// that fails, diverges or hits a bound says so in PsfFit::status. Pure functions, thread-safe.
// Cramer-Rao bound used by the tests: var(x) >= [F^-1]_xx with F_kl = sum_i (dmu_i/dk)(dmu_i/dl)
// / var_i (mu_i the pixel-integrated model, var_i = mu_i/gain + (rn/gain)^2, all ADU). On rendered
// frames (tests/sim/detect_on_rendered_test.cpp) theta = (x0, y0, flux, B) with the renderer's
// PSF shape known, and var_i gains the renderer's ADU rounding, + 1/12 ADU^2; the fitted centroid
// RMS must stay within 1.15x sqrt([F^-1]_xx) for SNR 20-1000.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "image/background.hpp"
#include "image/image.hpp"

namespace lvmagp::image {

enum class PsfModel { kGaussian, kMoffat };
std::string_view to_string(PsfModel model);

enum class FitStatus {
  kConverged,      // the relative chi2 change fell below tolerance; parameters usable
  kMaxIterations,  // stopped at max_iterations; parameters are the best found, usable with care
  kAtBound,        // converged with FWHM or beta on a bound: shape not measured
  kDiverged,       // the centre left the cutout's inner half: not a fit of this star
  kFailed,         // too few pixels, singular normal equations or a non-finite model: no answer
};
std::string_view to_string(FitStatus status);

struct PsfFitOptions {
  // Detector gain, e-/ADU. Default 5 (FLIR BFS-PGE-16S7M at LVM).
  double gain_e_per_adu = 5.0;
  // Read noise, e-. Default 5.6 (LVM guide cameras). Floors the per-pixel variance.
  double read_noise_e = 5.6;
  // Iteration limit per pass. Default 60.
  int max_iterations = 60;
  // Relative chi2 change that ends a pass (a relative step below 1e-7 ends it too). Default
  // 1e-7: chi2 ~ 200 for a 15x15 box, so a change below 2e-5 is noise-free irrelevance.
  double tolerance = 1e-7;
  // FWHM bounds, px, each principal axis. Defaults 0.5, 40.
  double min_fwhm_px = 0.5;
  double max_fwhm_px = 40.0;
  // Moffat beta bounds. Defaults 1.5, 25 (beta -> infinity is a Gaussian).
  double min_beta = 1.5;
  double max_beta = 25.0;

  core::Status validate() const;
};

// A box of pixels around a star. Pixel (i, j) of the box is array pixel (x0 + i, y0 + j).
struct Cutout {
  int x0 = 0, y0 = 0, width = 0, height = 0;  // 0-based origin and size
  std::vector<double> data;                   // ADU, row-major; background NOT subtracted
  std::vector<unsigned char> good;            // 0 = masked / non-finite, excluded from fits
  double background_adu = 0.0;                // local background level (start value of B)
  double rms_adu = 0.0;                       // local background RMS
};

// Cuts a (2 half + 1)^2 box centred on 0-based pixel (ix, iy), clipped to the frame.
Cutout make_cutout(const ImageF& image, const Background& bkg, const Mask* mask, int ix, int iy,
                   int half);

struct PsfFit {
  PsfModel model = PsfModel::kGaussian;
  FitStatus status = FitStatus::kFailed;
  std::string message;            // why, when not kConverged
  double x_px = 0.0, y_px = 0.0;  // FITS pixels
  double x_err_px = 0.0, y_err_px = 0.0;
  double fwhm_px = 0.0;  // geometric mean of the principal FWHMs
  double fwhm_err_px = 0.0;
  double fwhm_major_px = 0.0, fwhm_minor_px = 0.0;
  double angle_deg = 0.0;  // major axis from +x towards +y, (-90, 90]
  double amplitude_adu = 0.0, amplitude_err_adu = 0.0;
  double flux_adu = 0.0, flux_err_adu = 0.0;
  double background_adu = 0.0, background_err_adu = 0.0;
  double beta = 0.0, beta_err = 0.0;  // Moffat only
  double chi2 = 0.0;
  int n_pixels = 0;
  int iterations = 0;
  double reduced_chi2() const;
  bool usable() const {
    return status == FitStatus::kConverged || status == FitStatus::kMaxIterations;
  }
  std::string brief() const;
};

// Starting point: FITS position and a FWHM guess (px); amplitude and background are estimated
// from the cutout unless given (e.g. a Moffat fit started from the Gaussian fit's solution).
struct PsfStart {
  double x_px = 0.0, y_px = 0.0;
  double fwhm_px = 3.0;
  double amplitude_adu = std::numeric_limits<double>::quiet_NaN();   // NaN: peak minus background
  double background_adu = std::numeric_limits<double>::quiet_NaN();  // NaN: Cutout::background_adu
  double beta = 3.0;  // Moffat only: start beta (typical atmospheric seeing)
};

PsfFit fit_psf(const Cutout& cutout, PsfModel model, const PsfStart& start,
               const PsfFitOptions& options);

}  // namespace lvmagp::image
