// agp/ifu_calibration.hpp: registering the IFU on the guide cameras' full frame with its own light.
//
// The guide cameras see the sky around the IFU, never the fibres; where the central fibre sits on
// the full frame (core::TelescopeConfig::ifu_pixel) is what an observatory measures by putting a
// star through the fibres. calibrate_ifu() acquires a bright star on the believed IFU pixel, then
// rasters it over rings around that pixel. At each raster point the spectrograph and the guide
// cameras expose together: the cameras' solved full-frame WCS says where the star was (on the
// full frame, as the guider believes it), the spectrograph how much of it each fibre took. A fit of
// the fibres' design layout (optics/ifu.hpp) over those counts, with the star image a circular
// Gaussian of free width, gives the central fibre's pixel. The raster moves the mount by RA/Dec
// offsets; where they land is measured, not assumed, so offset errors do not enter the fit.
// Threads: the unit's executor (like its sequences). Failures: core::Result (kUnavailable without
// a spectrograph; kInvalidArgument for a bad request; a failed fit, with its reason, is an error).
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <asio/awaitable.hpp>

#include "agp/telescope_unit.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"
#include "devices/spectrograph.hpp"
#include "optics/ifu.hpp"

namespace lvmagp::agp {

struct IfuCalibrationRequest {
  // ICRS at the night's epoch (proper motion applied); bright enough for the fibres (guide-band
  // mag 6-12).
  core::SkyPosition star;
  double exptime_s = 5.0;  // spectrograph and guide cameras, > 0
  // Raster rings around the believed pixel, full-frame px, and points per ring; plus the centre.
  // The fibre core's edge (17.5 px) is where the counts say most. Defaults 9, 14, 18, 22 px.
  std::vector<double> ring_radii_px{9.0, 14.0, 18.0, 22.0};
  int points_per_ring = 8;  // >= 3
  // The pixel to start from; nullopt: the config's ifu_pixel.
  std::optional<std::array<double, 2>> believed_pixel;

  core::Status validate() const;
};

// One raster point: where the star was on the full frame, and the fibres' counts.
struct IfuSample {
  std::array<double, 2> star_px{0.0, 0.0};
  std::vector<devices::FibreCounts> fibres;
};

struct IfuFit {
  std::array<double, 2> pixel{0.0, 0.0};        // the central fibre, FITS full frame
  std::array<double, 2> pixel_sigma{0.0, 0.0};  // 1-sigma, px (NaN when not computable)
  double sigma_px = 0.0;                        // the star image's Gaussian sigma
  double flux_e = 0.0;  // the star's counts per exposure (median over the raster points)
  double reduced_chi2 = 0.0;
  int n_counts = 0;  // fibre counts fitted
};

// Fits the central fibre's pixel to the samples (Ceres, Levenberg-Marquardt, numeric
// derivatives), starting at `start`: the pixel and the star image's width shared, each raster
// point's flux its own (clouds change it between exposures). kInvalidArgument with fewer than 8
// samples or a fit that does not converge (the reason named).
core::Result<IfuFit> fit_ifu_centre(std::span<const IfuSample> samples,
                                    const optics::IfuLayout& layout, std::array<double, 2> start);

struct IfuCalibration {
  std::array<double, 2> believed_pixel{0.0, 0.0};
  IfuFit fit;
  // The measured pixel minus the believed one, px and arcsec (at the solved scale).
  std::array<double, 2> shift_px{0.0, 0.0};
  double shift_arcsec = 0.0;
  std::vector<IfuSample> samples;
};

asio::awaitable<core::Result<IfuCalibration>> calibrate_ifu(TelescopeUnit& unit,
                                                            IfuCalibrationRequest request);

}  // namespace lvmagp::agp
