// image/select.hpp: selection of guide/focus stars as in the paper, and the whole per-frame chain.
//
// select_stars() applies the paper's rules (§3), each a named option with the paper's default:
// a raw peak above saturation_adu (60000 ADU), a centre within edge_px (20 px) of the frame edge,
// or any other detection within isolation_fwhm (5) x FWHM excludes a star (neighbours from a
// nanoflann k-d tree over every detection) or a residual neighbour beside it (blend_sigma); the
// rest rank by SNR and the best n_best (3) are selected. The frame FWHM is the
// frame_fwhm_percentile (25th, as lvmguider) of the valid stars' FWHM (only those with a Moffat
// fit, when any has one), its spread the robust sigma (IQR / 1.349). find_stars() runs background
// -> detector -> pre-selection -> measurement (the max_measured best candidates) -> selection on
// one frame. Positions are FITS pixels. Pure functions, thread-safe; a frame without stars is an
// empty StarList, an error only for bad options or a frame the background cannot be estimated on.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "image/background.hpp"
#include "image/daofind.hpp"
#include "image/detect.hpp"
#include "image/linear_features.hpp"
#include "image/measure.hpp"
#include "image/sep_detector.hpp"

namespace lvmagp::image {

enum class RejectReason {
  kNone,         // valid (selected or ranked below n_best)
  kNotMeasured,  // the fit failed or the star was not fitted (beyond max_measured)
  kSaturated,    // raw peak above saturation_adu
  kEdge,         // centre within edge_px of the frame edge
  kNeighbour,    // another detection within isolation_fwhm x FWHM
  kBlend,        // an undetected neighbour: Star::blend_snr above blend_sigma
};
std::string_view to_string(RejectReason reason);

struct SelectOptions {
  // Raw peak (background included) above which a star is excluded, ADU. Default 60000 (paper).
  double saturation_adu = 60000.0;
  // Minimum distance of the centre from the frame edge, px. Default 20 (paper).
  double edge_px = 20.0;
  // Isolation radius in FWHM: no other detection within it. Default 5 (paper).
  double isolation_fwhm = 5.0;
  // Blend test (find_stars): the star minus its own radial profile (median in 0.5 px rings about
  // the fitted centre) is filtered with the detection Gaussian between blend_inner_fwhm and
  // isolation_fwhm x FWHM from the centre; a residual peak above blend_sigma (its noise from the
  // background RMS and the star's Poisson noise) is a neighbour the detector did not separate
  // (faint stars on the wing of a bright one: on crowded rendered fields the detectors missed
  // neighbours of 1-2.5 % of the flux at 4.6-10 px). Defaults 4.5 sigma, 1.5 FWHM; 0 disables.
  double blend_sigma = 3.5;
  double blend_inner_fwhm = 1.5;
  // How many of the best-SNR valid stars are selected. Default 3 (paper).
  int n_best = 3;
  // Percentile of the valid stars' FWHM used as the frame FWHM. Default 25 (lvmguider).
  double frame_fwhm_percentile = 25.0;

  core::Status validate() const;
};

struct Selection {
  std::vector<int> selected;          // indices into the stars, best SNR first
  std::vector<RejectReason> reasons;  // one per star
  int n_valid = 0;
  double frame_fwhm_px = 0.0;         // NaN when no valid star has a FWHM
  double frame_fwhm_spread_px = 0.0;  // IQR / 1.349 of the valid FWHMs (0 for one star)
};

// Selects among stars (measured); neighbours are searched among all_positions (FITS x, y of
// every detection, the stars' own included). isolation_fwhm_px is the FWHM the isolation
// radius is scaled by (the frame FWHM, or the detector's when none is measured yet).
Selection select_stars(std::span<const Star> stars, std::span<const Detection> all_detections,
                       int width, int height, double isolation_fwhm_px,
                       const SelectOptions& options);

// Robust frame FWHM (percentile, spread) of the usable stars' FWHM values.
void frame_fwhm(std::span<const double> fwhms, double percentile, double* fwhm, double* spread);

struct FindStarsOptions {
  BackgroundOptions background;
  DetectorKind detector = DetectorKind::kDaofind;
  DaofindOptions daofind;
  SepOptions sep;
  MeasureOptions measure;
  SelectOptions select;
  // Chains of detections on a line (trails, warm columns) are no stars: flagged after detection
  // and left out of the sources and the candidates (linear_features.hpp).
  LinearFeatureOptions lines;
  // Fit at most this many candidates (best detector SNR first, after the edge, saturation and
  // isolation rules). Default 20: enough for a robust frame FWHM within the 10 ms budget.
  int max_measured = 20;
  // Of those, the best max_moffat (and every selected star) also get the Moffat fit, and the frame
  // FWHM comes from them. Default 5: the Moffat costs ~4x the Gaussian, and the frame FWHM
  // (a percentile) needs a handful of well-measured stars, not all of them.
  int max_moffat = 5;

  core::Status validate() const;
};

struct StarList {
  int width = 0, height = 0;
  double background_adu = 0.0, background_rms_adu = 0.0;
  int n_detected = 0;
  DetectionList detections;  // every detection
  std::vector<Star> stars;   // the measured candidates
  Selection selection;       // over stars
  std::string brief() const;
};

core::Result<StarList> find_stars(const ImageF& image, const FindStarsOptions& options,
                                  const Mask* mask = nullptr);

// The detections a plate solver matches: find_stars' first stage (background, the detector of
// options.detector) and its rules that need no fit: a raw peak at or above
// select.saturation_adu, a centre within select.edge_px of the frame edge, a masked pixel in the
// footprint (distances from the frame's edge at 0.5 and w + 0.5, as select_stars measures them;
// find_stars applies the same rules before its isolation test). No isolation rule (a crowded star's
// centroid still matches), no cap; brightest (detector flux) first. n_detected counts the
// detections before the rules.
struct SourceList {
  int n_detected = 0;
  std::vector<Detection> sources;
};
core::Result<SourceList> find_sources(const ImageF& image, const FindStarsOptions& options,
                                      const Mask* mask = nullptr);
// find_sources' rules and order over detections already made (a find_stars StarList's, of a
// width x height frame): the same SourceList find_sources gives with the same options, without
// a second background and detection pass.
SourceList sources_of(const DetectionList& detections, int width, int height,
                      const SelectOptions& select);

}  // namespace lvmagp::image
