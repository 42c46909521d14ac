// control/pointing_model.hpp: a pointing model for the LVM siderostat, fitted from
// (commanded axes, solved direction) pairs, and the axis correction it predicts.
//
// The model is the siderostat's own geometry with small errors, ray-traced through its two
// mirrors (optics/siderostat.hpp): axis index offsets, a tilt of the polar axis in azimuth and
// elevation, non-perpendicularity of axis1 to the polar axis, M1 and M2 tilted on their cells,
// the fixed telescope's optical axis tilted against the polar axis (the error the paper's PointXP
// terms could not describe: 9' left), and flexure: each mirror's tilt changing with its cell's
// turn against gravity, as first harmonics (cos, sin) of the angle the cell has turned through
// (M2: axis0; M1: axis0 + axis1), TPOINT's harmonic terms for a siderostat; and the telescope's
// optical axis tilting with temperature (the bench and pier bending as they cool), linear in the
// difference from the fit's reference temperature (the mean of the samples'). Refraction is not
// modelled (the mount computes observed places itself).
//
// The fit is Gauss-Newton with an SVD (directions the pairs cannot see are dropped: a min-norm
// solution), then term selection: a term whose uncertainty exceeds max_term_sigma_arcsec and
// max_noise_gain x the scatter (the data cannot determine it, e.g. the polar-axis azimuth tilt
// against the telescope tilt over a small patch) is fixed at 0 and the fit repeated, the least
// significant (|value| / sigma) first. The flexure harmonics and the thermal pair join only as
// (cos, sin) or (x, z) pairs that explain what the others leave (chi-square gain > 16); the
// thermal pair needs samples at different temperatures.
// Each term is reported with its value, 1-sigma uncertainty (from the residuals' scatter) and
// whether it was used. Terms are radians in the struct, arcsec in the report (the thermal pair:
// radians per deg C, arcsec per deg C). Directions are unit
// vectors in the local horizontal frame (x east, y north, z up), observed (refracted) places; axes
// are geometric. Pure; thread-safe; bad input is a core::Error (kInvalidArgument naming it).
#pragma once

#include <array>
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "optics/siderostat.hpp"

namespace lvmagp::control {

struct PointingTerms {
  double zero0_rad = 0.0;                 // axis0 index: the mount turns axis0 + zero0
  double zero1_rad = 0.0;                 // axis1 index
  double polar_azimuth_rad = 0.0;         // polar axis turned about the vertical
  double polar_elevation_rad = 0.0;       // polar axis turned about axis1's home direction
  double non_perpendicularity_rad = 0.0;  // axis1 tilted towards the polar axis
  double m1_tilt_rad = 0.0;           // M1 tilted sideways (out of the axis1 plane): collimation
  double telescope_tilt_x_rad = 0.0;  // telescope optical axis vs the polar axis, along axis1 home
  double telescope_tilt_z_rad = 0.0;  // ... and along the vertical
  double m2_tilt_up_rad = 0.0;        // M2's normal tilted towards the vertical at axis0 = 0
  double m2_tilt_side_rad = 0.0;      // ... and within the plane of the polar axis and axis1
  double m1_flex_cos_rad = 0.0;       // M1's sideways tilt * cos(axis0 + axis1)
  double m1_flex_sin_rad = 0.0;       // ... * sin(axis0 + axis1)
  double m2_flex_up_cos_rad = 0.0;    // M2's up tilt * cos(axis0)
  double m2_flex_up_sin_rad = 0.0;    // ... * sin(axis0)
  double m2_flex_side_cos_rad = 0.0;  // M2's side tilt * cos(axis0)
  double m2_flex_side_sin_rad = 0.0;  // ... * sin(axis0)
  double telescope_thermal_x_rad_per_degc = 0.0;  // telescope_tilt_x per deg C from the reference
  double telescope_thermal_z_rad_per_degc = 0.0;  // ... telescope_tilt_z

  static constexpr int kCount = 18;
  // Short names in as_array() order: "zero0", "zero1", "polar_az", ... (the YAML and JSON keys).
  static const std::array<const char*, kCount>& names();
  std::array<double, kCount> as_array() const;
  static PointingTerms from_array(const std::array<double, kCount>& a);
  // "zero0=+12.3" zero1=-4.0" ..." in arcsec, the terms that are not 0.
  std::string brief() const;
};

// Where the beam really goes for commanded (geometric) axes under `terms`, `delta_t_degc` from
// the model's reference temperature (0: at it, or no temperature known).
optics::Vector3 model_direction(const optics::Siderostat& siderostat, const PointingTerms& terms,
                                const optics::SiderostatAxes& commanded, double delta_t_degc = 0.0);

struct PointingSample {
  optics::SiderostatAxes commanded;        // geometric axes the mount was at (from_mechanical)
  optics::Vector3 solved;                  // observed direction of the solved field centre
  double temperature_degc = std::nan("");  // telescope (bench) temperature; NaN: not known
};

struct PointingFitOptions {
  // Gauss-Newton iterations. Default 8 (the model is nearly linear in its small terms).
  int max_iterations = 8;
  // Singular values below this fraction of the largest are dropped. Default 1e-6.
  double svd_threshold = 1e-6;
  // Fewest samples. Default 4 (2 equations each; term selection keeps fewer terms than
  // equations).
  int min_samples = 4;
  // The samples must span at least this angle on the sky (the largest separation of two of
  // them), deg: a patch cannot tell the terms apart. Default 30.
  double min_spread_deg = 30.0;
  // A term is undetermined (dropped: fixed at 0) when its 1-sigma uncertainty exceeds both this,
  // arcsec, and max_noise_gain times the samples' per-coordinate scatter (> 0): the data's noise
  // amplified that much says the samples barely see the term. Defaults 30 and 8.
  double max_term_sigma_arcsec = 30.0;
  double max_noise_gain = 8.0;
  // Terms the fit may use, by as_array() index (default all). Unused terms stay 0.
  std::array<bool, PointingTerms::kCount> use = filled(true);
  core::Status validate() const;

  static constexpr std::array<bool, PointingTerms::kCount> filled(bool v) {
    std::array<bool, PointingTerms::kCount> a{};
    for (bool& b : a) b = v;
    return a;
  }
};

// One term of a fit, arcsec.
struct PointingTermReport {
  std::string name;
  double value_arcsec = 0.0;
  double sigma_arcsec = 0.0;  // 1-sigma; infinity for a term the data do not determine
  bool used = false;          // false: dropped by the selection (or by options.use), value 0
};

struct PointingFit {
  PointingTerms terms;
  // Mean temperature of the samples that have one, deg C (NaN: none had; the thermal pair is then
  // unused). Apply the model at temperature T with delta_t_degc = T - this.
  double reference_temperature_degc = std::nan("");
  int rank = 0;                         // independent combinations the samples determined
  double rms_arcsec = 0.0;              // of |model - solved| after the fit
  double rms_before_arcsec = 0.0;       // with all terms 0
  double sigma_arcsec = 0.0;            // per-coordinate scatter of the residuals (dof-corrected)
  std::vector<double> residual_arcsec;  // per sample
  std::vector<PointingTermReport> report;  // every term, as_array() order
};

core::Result<PointingFit> fit_pointing_model(const optics::Siderostat& siderostat,
                                             std::span<const PointingSample> samples,
                                             const PointingFitOptions& options = {});

// The commanded axes that put the beam on `target` under `terms` (Newton on the axis angles;
// converges to < 1e-10 rad in a few steps for terms of arcminutes). This is the correction a
// pointing-model hook applies: ideal axes_for(target) -> corrected commanded axes.
core::Result<optics::SiderostatAxes> corrected_axes(const optics::Siderostat& siderostat,
                                                    const PointingTerms& terms,
                                                    const optics::Vector3& target,
                                                    double delta_t_degc = 0.0);
// delta_t_degc for a fit at `temperature_degc`: 0 when either is unknown (NaN).
double delta_t_degc(const PointingFit& fit, double temperature_degc);

}  // namespace lvmagp::control
