// control/pointing_model.hpp: a few-term pointing model for the LVM siderostat, fitted from
// (commanded axes, solved direction) pairs, and the axis correction it predicts.
//
// The model is the siderostat's own geometry with small errors, ray-traced through its two
// mirrors (optics/siderostat.hpp): axis index offsets, a tilt of the polar axis in azimuth and
// elevation, non-perpendicularity of axis1 to the polar axis, a sideways tilt of M1 (collimation)
// and a tilt of the fixed telescope's optical axis against the polar axis (two components).
// Flexure and refraction errors are not modelled. Terms are radians in the struct, fitted by
// Gauss-Newton with an SVD that drops directions the pairs cannot see (a min-norm solution; e.g.
// the polar-axis azimuth tilt and the telescope tilt are nearly degenerate over a small patch).
// Directions are unit vectors in the local horizontal frame (x east, y north, z up), observed
// (refracted) places; axes are geometric. Pure; thread-safe; bad input is a core::Error.
#pragma once

#include <array>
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

  static constexpr int kCount = 8;
  std::array<double, kCount> as_array() const;
  static PointingTerms from_array(const std::array<double, kCount>& a);
  // "zero0=+12.3" zero1=-4.0" ..." in arcsec.
  std::string brief() const;
};

// Where the beam really goes for commanded (geometric) axes under `terms`.
optics::Vector3 model_direction(const optics::Siderostat& siderostat, const PointingTerms& terms,
                                const optics::SiderostatAxes& commanded);

struct PointingSample {
  optics::SiderostatAxes commanded;  // geometric axes the mount was at (from_mechanical)
  optics::Vector3 solved;            // observed direction of the solved field centre
};

struct PointingFitOptions {
  // Gauss-Newton iterations. Default 8 (the model is nearly linear in its small terms).
  int max_iterations = 8;
  // Singular values below this fraction of the largest are dropped. Default 1e-6.
  double svd_threshold = 1e-6;
  // Fewest samples. Default 4 (8 unknowns, 2 equations each).
  int min_samples = 4;
  core::Status validate() const;
};

struct PointingFit {
  PointingTerms terms;
  int rank = 0;                         // independent combinations the samples determined
  double rms_arcsec = 0.0;              // of |model - solved| after the fit
  double rms_before_arcsec = 0.0;       // with all terms 0
  std::vector<double> residual_arcsec;  // per sample
};

core::Result<PointingFit> fit_pointing_model(const optics::Siderostat& siderostat,
                                             std::span<const PointingSample> samples,
                                             const PointingFitOptions& options = {});

// The commanded axes that put the beam on `target` under `terms` (Newton on the axis angles;
// converges to < 1e-10 rad in a few steps for terms of arcminutes). This is the correction a
// pointing-model hook applies: ideal axes_for(target) -> corrected commanded axes.
core::Result<optics::SiderostatAxes> corrected_axes(const optics::Siderostat& siderostat,
                                                    const PointingTerms& terms,
                                                    const optics::Vector3& target);

}  // namespace lvmagp::control
