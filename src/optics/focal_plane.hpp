// optics/focal_plane.hpp: where the guide cameras sit, and the "full frame" that ties them.
//
// The full frame is lvmguider's 5000 x 2000 virtual plane of guide-camera pixels centred on the
// IFU central fibre (reference/lvm-software.md §3.3, §6); its axes are the focal-plane axes after
// the K-mirror (optics/siderostat.hpp, optics/kmirror.hpp), one full-frame pixel = one 9 um
// camera pixel. Each camera maps to it by a rotation about its chip centre and a shift
// (lvmguider transformations.py). lvmguider works 0-based; this API is in FITS pixels (first pixel
// centre = 1), so its pivot (800, 550) is FITS (801, 551) and the IFU centre (2500, 1000) is FITS
// (2501, 1001). Pure values and functions; thread-safe.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/config.hpp"
#include "core/result.hpp"

namespace lvmagp::optics {

struct CameraPlacement {
  std::string telescope;      // "sci", "skye", "skyw", "spec"
  std::string camera;         // "east", "west"
  double rotation_deg = 0.0;  // counter-clockwise, camera axes to full-frame axes
  double shift_x_px = 0.0;    // full-frame shift after the rotation
  double shift_z_px = 0.0;
  int width_px = 1600;
  int height_px = 1100;
};

struct FullFrame {
  int width_px = 5000;
  int height_px = 2000;
  double centre_x = 2501.0;  // FITS pixel of the IFU central fibre (lvmgort (2500, 1000))
  double centre_z = 1001.0;
};

// The LVM placements measured by lvmguider (transformations.py), e.g. sci east: 89.98 deg,
// (3512.74, 447.25). Unknown telescope or camera: an error listing the known ones.
core::Result<CameraPlacement> lvm_camera_placement(std::string_view telescope,
                                                   std::string_view camera);
std::vector<CameraPlacement> lvm_camera_placements();
// The placement of `camera` on `telescope` as configured: its telescopes.T.camera_placements
// entry, else LVM's measured one (lvm_camera_placement); kNotFound naming the key to add.
core::Result<CameraPlacement> configured_camera_placement(std::string_view telescope,
                                                          const core::TelescopeConfig& tc,
                                                          std::string_view camera);

// Camera FITS pixel -> full-frame FITS pixel, and back.
std::array<double, 2> camera_to_full_frame(const CameraPlacement& placement, double x, double y);
std::array<double, 2> full_frame_to_camera(const CameraPlacement& placement, double x_ff,
                                           double z_ff);

}  // namespace lvmagp::optics
