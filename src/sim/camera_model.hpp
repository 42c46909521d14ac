// sim/camera_model.hpp: the guide camera the sky renderer images through (sensor + optics).
//
// CameraModel is a plain options struct whose defaults are an LVM guide camera: a FLIR Blackfly S
// BFS-PGE-16S7M (1600x1100 px of 9 um, Mono16) behind the 161 mm f/11.4 refractor (focal length
// 1839.8 mm, 1.009"/px); sources in reference/lvm-software.md §4.3, §4.4, §6 and at each field.
// Electrons (e-), ADU, um and arcsec are in the names. Pixel coordinates are FITS (first pixel
// centre = 1, 1). hot_pixel_map() is a pure function of the model (seeded by the camera name), so
// every frame of a camera shows the same hot pixels. Values; thread-safe; validate() reports a bad
// field as core::Error (kInvalidArgument) naming the field, its value and the rule.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/result.hpp"

namespace lvmagp::sim {

struct CameraModel {
  // Camera name: CAMNAME card and the seed of the hot-pixel map ("sci.east" etc. in lvmcam terms).
  std::string name = "lvm.sci.agcam.east";
  // Read-out size (the 1608x1104 sensor read as 1600x1100, lvmcam/araviscam).
  int width_px = 1600;
  int height_px = 1100;
  // Pixel pitch, um (lvmcam etc/lvm.camera_param.agcam.yml).
  double pixel_size_um = 9.0;
  // Effective focal length, mm (lvmcam, araviscam, lvmtipo): 8.92 um per arcsec.
  double focal_length_mm = 1839.8;
  // Clear aperture, mm: 161 mm gives f/11.43 with the focal length above.
  double aperture_mm = 161.0;
  // Central obstruction as a fraction of the aperture diameter, [0, 1). The LVM refractor has
  // none; a reflector (e.g. 0.35) turns a strongly defocused star into a donut.
  double central_obstruction = 0.0;
  // Detected electrons per second per cm^2 of collecting area from a magnitude-0 star in the guide
  // band: skymakercam's 1.6e6 (params/lvm_common.py). Cross-check: with these defaults a 5 s frame
  // reaches S/N ~ 5-9 at G = 16.5 in 2" seeing, the measured limit (Pellegrini et al., SPIE).
  double zero_point_e_per_s_cm2 = 1.6e6;
  // Conversion gain, e-/ADU (lvmcam gain 5.0).
  double gain_e_per_adu = 5.0;
  // Read noise, e- rms (measured 5.6 e-, Pellegrini et al.).
  double read_noise_e = 5.6;
  // Dark current, e-/s per pixel (measured 21 e-/s at 20 degC, Pellegrini et al.).
  double dark_e_per_s = 21.0;
  // Bias (offset) level, ADU. skymakercam used 100; lvmcam clamps nothing (BlackLevelClamping
  // off), so any small positive pedestal keeps the read noise from clipping at 0.
  double bias_adu = 100.0;
  // Pixel full well, e-. The default sits just above 65535 ADU * 5 e-/ADU, so the 16-bit ADC clip
  // is what saturates, as the LVM guiders' 60000 ADU cut (applied elsewhere) presumes.
  double full_well_e = 330000.0;
  // Largest ADU the camera outputs (Mono16).
  int max_adu = 65535;
  // Hot pixels: a fixed map per camera (seeded by name) of hot_pixel_count pixels whose dark rates
  // are log-uniform in [hot_pixel_min_e_per_s, hot_pixel_max_e_per_s]; about a third are hotter
  // than 1e4 e-/s and so reach thousands of ADU, star-like single pixels, within a second.
  int hot_pixel_count = 40;
  double hot_pixel_min_e_per_s = 100.0;
  double hot_pixel_max_e_per_s = 1.0e5;
  // Focuser scale, um of focal-plane displacement per DT unit. lvmtan's PI M-413.12S stage has
  // TRANS.DT = 0.002 DT/step and TRANS.UM = 0.001 "UM"/step (§4.2). Read literally (1 nm steps)
  // the 0.2 DT steps of lvmguider's focus sweep would move 0.1 um, far inside the f/11.4 depth of
  // focus (~+-150 um); read as 1 um per step it is 500 um/DT, which makes that +-0.6 DT sweep
  // span a 3"-wide defocus disc, comparable to the seeing, as a focus sweep needs, and matches
  // skymakercam's empirical blur (sigma ~ 2 px at 1 DT). Hence 500; configurable.
  double focus_um_per_dt = 500.0;
  // Warm columns: a fixed set per camera (seeded by name, like the hot pixels) of
  // warm_column_count columns whose every pixel has this much extra dark current, log-uniform in
  // [warm_column_min_e_per_s, warm_column_max_e_per_s]: a line of the chip's full height that a
  // star finder must not take for stars. Default none (the ideal camera).
  int warm_column_count = 0;
  double warm_column_min_e_per_s = 5.0;
  double warm_column_max_e_per_s = 50.0;
  // Flat field: pixel-to-pixel response non-uniformity, rms fraction (a fixed pattern per camera
  // name, from a hash of the pixel), and vignetting, the fraction of light lost at the chip's
  // farthest corner from optical_axis_px, growing as the squared distance. Both multiply the
  // light (sky, nebulosity, stars, trails), not the dark current. Defaults 0 (a flat camera).
  double prnu_rms = 0.0;
  double vignetting_at_far_corner = 0.0;
  // FITS pixel of the optical axis in this chip's coordinates (it lies off the off-axis guide
  // chips); none: the chip centre. Not a configuration key: the observatory sets it from the
  // camera's placement.
  std::optional<std::array<double, 2>> optical_axis_px;

  // 206264.806 * pixel / focal length: 1.00899 "/px by default.
  double plate_scale_arcsec_per_px() const;
  // Half the chip's diagonal on the sky, deg: the cone around the centre that holds the chip.
  double half_diagonal_deg() const;
  // Focal ratio N = focal length / aperture (11.43).
  double focal_ratio() const;
  // Unobstructed collecting area, cm^2: pi/4 D^2 (1 - obstruction^2).
  double collecting_area_cm2() const;
  // Electrons per second from a star of magnitude mag.
  double star_e_per_s(double mag) const;
  // Electrons per second per pixel from a sky of surface brightness mag_per_arcsec2.
  double sky_e_per_px_s(double mag_per_arcsec2) const;

  // Checks every field; the message names the field, its value and the rule.
  core::Status validate() const;
};

// One hot pixel, at FITS pixel (x_px, y_px), with its total dark rate (it replaces dark_e_per_s).
struct HotPixel {
  int x_px = 1;
  int y_px = 1;
  double dark_e_per_s = 0.0;
};

// One warm column: 1-based FITS column and its extra dark rate per pixel.
struct WarmColumn {
  int x_px = 1;
  double extra_e_per_s = 0.0;
};
// The camera's fixed warm columns: warm_column_count distinct columns, sorted by x, the same for
// the same name and width. Precondition: camera.validate() succeeded.
std::vector<WarmColumn> warm_column_map(const CameraModel& camera);

// The flat field's fixed pixel response at 0-based pixel (ix, iy): 1 + prnu_rms * n, n a unit
// variance draw from a hash of the camera's salt and the pixel (no table is kept).
double prnu_factor(std::uint64_t salt, double prnu_rms, int ix, int iy);

// The camera's fixed hot pixels: hot_pixel_count distinct pixels, the same for the same name and
// size, sorted by (y, x). Precondition: camera.validate() succeeded.
std::vector<HotPixel> hot_pixel_map(const CameraModel& camera);

}  // namespace lvmagp::sim
