// sim/renderer.hpp: the sky renderer, successor of LVM's skymakercam: a pointing in, a guide frame
// out.
//
// Renderer turns a pointing (ICRS RA/Dec of the frame centre, PA of the image +y axis east of
// north, parity), an exposure and an atmosphere (seeing, sky) into a frame of the CameraModel:
// catalog stars (proper motion applied to the observation time) projected through the true TAN
// WCS (astrometry::Wcs::from_pointing, CRPIX at the chip centre), drawn with the pixel-integrated
// seeing x defocus PSF (psf.hpp), plus sky, dark current and the camera's fixed hot pixels, bias,
// Poisson and read noise, 16-bit saturation. Returns the image, a header (true WCS + camera
// cards) and the truth table of the stars on the chip. Pixels: FITS convention (1, 1) = centre of
// the first pixel, in the truth table and the WCS. The Renderer is immutable and const methods
// are thread-safe; the Rng passed in is not (one per thread). Bad options or a failing catalog
// query are core::Error; nothing throws.
//
// Notes
// 1. Noise: a pixel's electrons are Poisson(mean) for mean < 30 (exact: a table inversion for the
//    uniform background, Knuth's method elsewhere) and N(mean, mean) above, in one Gaussian draw
//    together with the read noise. That keeps the mean and the variance of every pixel exactly
//    those of Poisson + read noise (what the blank-sky variance test checks); what is dropped is
//    the skewness 1/sqrt(mean) < 0.18. ADU = round(bias + e-/gain), clipped to [0, max_adu]:
//    the rounding adds 1/12 ADU^2 of variance.
// 2. Epoch: proper motion is applied linearly on the tangent plane from J2000.0 to the given
//    time (its JD, whatever its scale: a minute is irrelevant for stars). Without a time the
//    catalog's J2000.0 positions are drawn.
// 3. noiseless: the expected value of every pixel in ADU as float (bias + sky + dark + stars, and
//    the flat field, vignetting and nebulosity when the camera and options have them), no noise,
//    no hot pixels, warm columns, cosmic rays or trails, no clipping; the truth image of the noisy
//    frames.
// 4. Detector and sky effects (issue 16's lco world; each off by default): the camera's warm
//    columns, pixel response (prnu_rms) and vignetting about its optical axis; the options'
//    cosmic rays and satellite trails, recorded in the frame (cosmic_rays, satellite_trails), and
//    nebulosity (sim/nebula.hpp) fixed on the sky. A chip whose light or dark varies takes a
//    per-pixel noise pass (light on a 16 px grid, bilinear); a uniform one the fast pass above.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "astrometry/catalog.hpp"
#include "astrometry/wcs.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/time.hpp"
#include "image/image.hpp"
#include "sim/camera_model.hpp"
#include "sim/nebula.hpp"
#include "sim/psf.hpp"
#include "sim/rng.hpp"

namespace lvmagp::sim {

// Where the camera looks: the true pointing of the frame.
struct Pointing {
  // ICRS position of the chip centre, FITS pixel ((width + 1) / 2, (height + 1) / 2).
  core::SkyPosition centre;
  // Position angle of the image +y axis, east of north.
  core::Angle pa;
  // +1: east is to the left of north when +y is up (the sky as seen on the sky); -1: mirrored.
  int parity = 1;
  // The chip's CD matrix (CD1_1, CD1_2, CD2_1, CD2_2, deg/px) when the sky reaches it distorted
  // (the observatory's: the differential refraction compresses the field by ~0.03-0.06 % along
  // the vertical); none: the camera's plate scale at pa and parity.
  std::optional<std::array<double, 4>> cd = std::nullopt;
};

enum class ImageType {
  kObject,  // stars, sky, dark, bias
  kDark,    // dark current and bias only (a closed shutter; the LVM cameras have none)
  kBias,    // bias and read noise only (exposure time taken as 0)
};

// Largest cosmic-ray rate (hits per cm^2 per s) and satellite-trail rate (per hour of exposure)
// the options take; CameraSimOptions checks its own against the same.
inline constexpr double kMaxCosmicRayRatePerCm2S = 100.0;
inline constexpr double kMaxSatelliteTrailsPerHour = 36000.0;

struct RenderOptions {
  // Exposure time, s, >= 0 (lvmguider's default guide exposure is 5 s).
  double exposure_s = 5.0;
  // Seeing FWHM, arcsec, > 0 (LCO median ~1"; the LVM guide stars, through a 16 cm aperture and
  // a siderostat, measure 1.5-3").
  double seeing_fwhm_arcsec = 2.0;
  // Moffat beta of the seeing profile, in (1, 20].
  double moffat_beta = 3.0;
  // Focuser position minus the true best focus, DT; converted with camera.focus_um_per_dt.
  double focus_offset_dt = 0.0;
  // Sky surface brightness, mag/arcsec^2 in the guide band (dark LCO sky ~21.5 in V; a bit
  // brighter in the broad red-sensitive guide band). Ignored when sky_e_per_px_s is set.
  double sky_mag_per_arcsec2 = 21.0;
  // Sky background in e-/px/s, >= 0, overriding sky_mag_per_arcsec2.
  std::optional<double> sky_e_per_px_s;
  // Faintest catalog magnitude drawn (the synthetic catalog stops at G = 17).
  double mag_limit = 17.0;
  // Expected values only (Note 3).
  bool noiseless = false;
  // Draw the camera's hot pixels (never in noiseless mode).
  bool hot_pixels = true;
  ImageType image_type = ImageType::kObject;
  // Cosmic rays: hits per cm^2 of chip per second of exposure, Poisson per frame, each a short
  // straight track (0-8 px, random direction) depositing 300-3000 e- per pixel crossed, not
  // through the flat field. Default 0 (none).
  double cosmic_ray_rate_per_cm2_s = 0.0;
  // Satellite trails crossing the chip per hour of exposure, Poisson per frame: a straight line
  // through a random point at a random angle, the seeing's profile across it, the light of a
  // magnitude 5-9 satellite moving at 0.3-1 deg/s (it crosses the chip within the exposure).
  // Default 0 (none).
  double satellite_trails_per_hour = 0.0;
  // Diffuse emission in the field (sim/nebula.hpp), drawn through the WCS as sky light.
  std::vector<NebulaCloud> nebula;

  // Checks every field; the message names the field, its value and the rule.
  core::Status validate() const;
};

// One catalog star that falls on the chip (its centre within the chip's outer pixel edges).
struct TruthStar {
  std::uint64_t id = 0;
  double x_px = 0.0;  // FITS pixel coordinates of the star's centre
  double y_px = 0.0;
  double flux_e = 0.0;  // electrons collected in the exposure (all of them, even off the chip)
  double mag = 0.0;     // catalog magnitude
  double ra_deg = 0.0;  // ICRS position at the observation epoch (what the WCS projects)
  double dec_deg = 0.0;
};

// One pixel a cosmic ray deposited charge in (0-based pixel, electrons).
struct CosmicRayHit {
  int ix = 0, iy = 0;
  double e = 0.0;
};

// One satellite trail: the line through FITS pixel (x_px, y_px) at angle_deg from +x towards +y,
// its electrons per pixel of length (before vignetting) and its Gaussian sigma across, px.
struct SatelliteTrail {
  double x_px = 0.0, y_px = 0.0, angle_deg = 0.0;
  double e_per_px = 0.0;
  double sigma_px = 1.0;
  // Distance of FITS pixel (x, y) from the trail's line, px.
  double distance_px(double x, double y) const;
};

struct RenderedFrame {
  bool noiseless = false;
  // The frame in ADU (empty when noiseless).
  image::ImageU16 image;
  // Expected ADU per pixel (only when noiseless).
  image::ImageF expected_adu;
  // TAN WCS of the true pointing and the camera cards (EXPTIME, GAIN, PIXSCALE, CAMNAME, ...).
  image::Header header;
  astrometry::Wcs wcs;
  // The stars on the chip, in catalog (id) order.
  std::vector<TruthStar> truth;
  // Stars drawn, including those just off the chip whose light reaches it.
  int stars_drawn = 0;
  // Mean sky + dark electrons per pixel in the exposure (of the sky before vignetting and
  // without nebulosity: the uniform part).
  double background_e = 0.0;
  // The detector events of a noisy frame (none in a noiseless one): each cosmic ray's pixels
  // (cosmic_ray_events tracks, each starting on the chip) and each trail.
  int cosmic_ray_events = 0;
  std::vector<CosmicRayHit> cosmic_rays;
  std::vector<SatelliteTrail> satellite_trails;

  // "1600x1100 noisy, 87 stars on chip (92 drawn), background 110.0 e-/px".
  std::string brief() const;
};

class Renderer {
 public:
  // Validates the camera and computes its hot-pixel map once.
  static core::Result<Renderer> create(const CameraModel& camera);

  // Renders one frame. time: observation time for proper motions and DATE-OBS (optional).
  // rng: advanced by the noise draws (unused when noiseless).
  core::Result<RenderedFrame> render(const astrometry::Catalog& catalog, const Pointing& pointing,
                                     const RenderOptions& options,
                                     const std::optional<core::Time>& time, Rng& rng) const;

  // The PSF render() uses for these options (seeing and defocus through this camera's optics).
  core::Result<PixelPsf> psf_for(const RenderOptions& options) const;

  const CameraModel& camera() const { return camera_; }
  const std::vector<HotPixel>& hot_pixels() const { return hot_pixels_; }
  const std::vector<WarmColumn>& warm_columns() const { return warm_columns_; }
  // The light that reaches FITS pixel (x, y), relative to the optical axis (1 - vignetting).
  double illumination(double x, double y) const;

 private:
  explicit Renderer(const CameraModel& camera);
  CameraModel camera_;
  std::vector<HotPixel> hot_pixels_;
  std::vector<WarmColumn> warm_columns_;
  // The vignetting's optical axis (FITS px) and squared distance to the farthest chip corner.
  double axis_x_ = 0.0, axis_y_ = 0.0, far2_ = 1.0;
};

// The truth table as CSV: a header line "id,x,y,flux_e,mag,ra_deg,dec_deg", then one star a line
// (FITS pixels, full double precision).
std::string truth_to_csv(std::span<const TruthStar> truth);

}  // namespace lvmagp::sim
