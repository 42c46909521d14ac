// sim/psf.hpp: the point-spread function of the renderer, integrated over pixels.
//
// The PSF is the seeing, a circular Moffat profile (FWHM, beta), convolved with the geometric
// image of the telescope pupil that a focus offset produces: a uniform disc of diameter
// |dz| / N (N the focal ratio), an annulus when the pupil has a central obstruction. PixelPsf
// tabulates that profile already integrated over a 1x1 px box on a grid of 1/S px (S >= 4) once
// per frame; stars are then placed by bilinear interpolation in the table, which keeps each
// star's flux-weighted centroid and its total flux exact up to the stamp truncation (< 1e-4 of the
// light). Lengths in px; offsets are star-to-pixel-centre. Build once, share const across
// threads. PixelPsf::build reports bad options as core::Error (kInvalidArgument).
#pragma once

#include <vector>

#include "core/result.hpp"
#include "image/image.hpp"

namespace lvmagp::sim {

struct PsfOptions {
  // Seeing FWHM in pixels, > 0 (accuracy is verified for FWHM >= 1 px; the grid refines below).
  double fwhm_px = 2.0;
  // Moffat power-law index beta, > 1; ~3 fits ground-based seeing (Trujillo et al. 2001 give
  // 4.765 for pure Kolmogorov turbulence; the wings of real guide-camera stars are heavier).
  double moffat_beta = 3.0;
  // Diameter of the geometric defocus disc, px, >= 0: |dz| / N / pixel size.
  double defocus_diameter_px = 0.0;
  // Central obstruction, fraction of the pupil diameter in [0, 1): the hole of the donut.
  double obstruction = 0.0;
};

core::Status validate(const PsfOptions& options);

class PixelPsf {
 public:
  static core::Result<PixelPsf> build(const PsfOptions& options);

  // Fraction of the light of a star at (0, 0) that falls in a pixel centred at (du, dv) px;
  // zero beyond radius_px(). Sums to 1 over any unit lattice of pixel centres.
  double pixel_fraction(double du, double dv) const;

  // The pixels of a star of flux_e electrons at 0-based position (x, y): a square of size x size
  // pixels, size = 2 stamp_radius_px(flux_e) + 1, around the nearest pixel, whose first pixel is
  // (x0, y0) (0-based, may lie off any image); values row-major, electrons per pixel.
  struct Stamp {
    int x0 = 0;
    int y0 = 0;
    int size = 0;  // 0: empty (no light, or a non-finite or absurd position)
    std::vector<float> values;
  };
  Stamp stamp(double x, double y, double flux_e) const;

  // Adds the stamp of a star (as stamp()) into image, clipped to the image.
  void add_star(image::ImageF& image, double x, double y, double flux_e) const;

  // The continuous (not pixel-integrated) profile, per px^2, at radius r_px from the star.
  double profile(double r_px) const;

  // Half-width of the table, px: the profile beyond it holds < 1e-4 of the light.
  int radius_px() const { return radius_px_; }
  // Half-width of the stamp drawn for a star of flux_e electrons: out to where the seeing
  // profile falls below 1e-3 e-/px, and at least to where it holds all but 1e-3 of the light,
  // plus the defocus disc radius (at most radius_px() - 1).
  int stamp_radius_px(double flux_e) const;
  // Grid points per pixel of the table.
  int oversampling() const { return oversampling_; }
  const PsfOptions& options() const { return options_; }

 private:
  PixelPsf() = default;
  PsfOptions options_;
  int radius_px_ = 0;
  int oversampling_ = 8;
  int size_ = 0;                // table points per axis: 2 * radius_px * S + 1
  std::vector<float> table_;    // pixel-integrated PSF on the 1/S px grid, centre at the middle
  std::vector<double> radial_;  // continuous profile K(r) at r = j * radial_step_px_
  double radial_step_px_ = 0.0;
  double alpha_px_ = 0.0;                    // Moffat core width: FWHM / (2 sqrt(2^(1/beta) - 1))
  double min_stamp_seeing_radius_px_ = 0.0;  // seeing radius holding all but 1e-3 of the light
};

}  // namespace lvmagp::sim
