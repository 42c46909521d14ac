// sim/nebula.hpp: diffuse emission on the sky, the structured background of LVM's science fields.
//
// LVM observes HII regions and the Galactic plane, so the sci guide cameras see arcminute-scale
// nebulosity over the sky background; a star finder that assumes a flat sky finds false stars on
// it and a background mesh coarser than the structure leaves humps. The emission is a property of
// the sky, not of a frame: it is fixed in RA/Dec, the same for every telescope and every frame
// that looks there, so a guide frame's nebulosity moves with its stars. It is a set of round
// Gaussian clouds drawn per HEALPix cell (nside 64, ~0.84 deg^2), seeded by the cell and the
// world's seed, their number per deg^2 and their brightness falling as exp(-|b| / scale height)
// with Galactic latitude b (ERFA's ICRS-to-Galactic rotation). Surface brightness in the guide
// band, mag/arcsec^2. Pure values and functions; thread-safe. Errors: core::Error naming the field.
#pragma once

#include <cstdint>
#include <vector>

#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::sim {

struct NebulaOptions {
  // Clouds per deg^2 at the Galactic plane (b = 0). Default 0: no emission (the ideal sky).
  double clouds_per_deg2 = 0.0;
  // Galactic scale height of the density and the brightness, deg, > 0. Default 5.
  double scale_height_deg = 5.0;
  // Gaussian sigma of a cloud, arcsec, log-uniform in [min, max]. Defaults 30-300 (0.5-5').
  double sigma_min_arcsec = 30.0;
  double sigma_max_arcsec = 300.0;
  // Peak surface brightness of the brightest clouds at b = 0, mag/arcsec^2; a cloud is up to
  // brightness_range_mag fainter (uniform in magnitude), and fainter still off the plane.
  double brightest_mag_per_arcsec2 = 19.5;
  double brightness_range_mag = 3.0;

  core::Status validate() const;
};

// One cloud: centre (ICRS), Gaussian sigma and peak surface brightness.
struct NebulaCloud {
  double ra_deg = 0.0;
  double dec_deg = 0.0;
  double sigma_arcsec = 60.0;
  double peak_mag_per_arcsec2 = 20.0;
};

// The clouds that can add light within radius_deg of centre (their centres within the radius
// plus 4 sigma), in a fixed order. Empty when clouds_per_deg2 is 0. Precondition: the options
// validate.
std::vector<NebulaCloud> nebula_near(const core::SkyPosition& centre, double radius_deg,
                                     const NebulaOptions& options, std::uint64_t seed);

}  // namespace lvmagp::sim
