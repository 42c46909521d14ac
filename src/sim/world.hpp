// sim/world.hpp: the instrument as built, which the guider never sees.
//
// The guider's config describes the observatory as believed (optics::lvm_camera_placement, the
// IFU at the full frame's centre, the nominal plate scale, K-mirror and mount models). The
// simulator builds the observatory from SimulatedObservatoryOptions (sim/observatory.hpp), the
// instrument as built: every simulator's options plus the focal plane's hidden errors here. Two
// presets name whole worlds:
//   "ideal": the believed instrument exactly (placements, scale, a K-mirror that derotates the
//            true field, linear drift); for tests that isolate one mechanism.
//   "lco":   everything off by what a real unit is off by (docs/simulation.md lists each value and
//            its source): cameras and IFU off their believed places, scale and distortion, flexure,
//            a K-mirror on its own nominal model with gear and axis errors, random-walk drift,
//            gusts, offset execution errors, seeing that changes frame to frame.
// Each telescope draws its own errors from the magnitudes, seeded by its name and the world's
// seed. Pure values and functions; thread-safe. Errors: core::Error naming the field and rule.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/result.hpp"

namespace lvmagp::sim {

// Magnitudes of the hidden focal-plane errors; each telescope draws its own values.
struct FocalPlaneErrorOptions {
  // Largest shift of a camera's true placement from the believed one, arcsec (uniform in a disc),
  // and largest rotation, deg (uniform). lco: 30", 0.1 deg.
  double camera_offset_max_arcsec = 0.0;
  double camera_rotation_max_deg = 0.0;
  // Largest offset of the IFU's true centre from its believed full-frame pixel, arcsec. lco: 3".
  double ifu_offset_max_arcsec = 0.0;
  // Largest fractional error of the plate scale (uniform in +-). lco: 0.003.
  double plate_scale_error_max = 0.0;
  // Radial (cubic) distortion about the IFU centre: its displacement at the farthest chip corner,
  // px (sign drawn per telescope). lco: 1.
  double distortion_corner_px = 0.0;
  // Flexure: the cameras move against the IFU along a direction drawn per telescope, by this many
  // arcsec per unit of sin(altitude) away from sin(60 deg), and per deg C away from 10 C.
  // lco: 2" and 0.15"/C.
  double flexure_arcsec_per_sin_alt = 0.0;
  double flexure_arcsec_per_degc = 0.0;

  core::Status validate() const;
};

// One telescope's drawn focal plane as built.
struct BuiltFocalPlane {
  struct Camera {
    double shift_x_px = 0.0, shift_z_px = 0.0;  // added to the believed placement's shift
    double rotation_deg = 0.0;                  // added to the believed rotation
  };
  std::map<std::string, Camera, std::less<>> cameras;
  double ifu_x_px = 0.0, ifu_z_px = 0.0;            // true IFU centre - believed, full-frame px
  double scale_factor = 1.0;                        // true rad per px / believed
  double distortion_k = 0.0;                        // r' = r (1 + k r^2), r in full-frame px
  double flexure_dir_x = 1.0, flexure_dir_z = 0.0;  // unit vector of the flexure

  // The cameras' common shift against the IFU from flexure, px, at an altitude and temperature.
  std::pair<double, double> flexure_px(const FocalPlaneErrorOptions& o, double altitude_deg,
                                       double temperature_degc, double arcsec_per_px) const;
};

// Draws a telescope's focal plane. `far_corner_px` is the distance from the IFU centre to the
// farthest chip corner (the distortion's reference); `arcsec_per_px` converts the arcsec limits.
BuiltFocalPlane draw_focal_plane(const FocalPlaneErrorOptions& options, std::uint64_t seed,
                                 const std::vector<std::string>& cameras, double far_corner_px,
                                 double arcsec_per_px);

// The preset names, "ideal, lco", for messages and --help.
std::string world_names();

}  // namespace lvmagp::sim
