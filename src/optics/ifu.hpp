// optics/ifu.hpp: the IFU's fibres near its centre, and the light a fibre takes from a star.
//
// LVM's science IFU packs 35.3" fibres on a 330 um (about 37") hexagonal pitch (Drory et al.
// 2024; reference/lvm-software.md §6). The design layout is the same on every unit; where its
// centre sits on the full frame is what an IFU registration measures. Positions here are
// full-frame pixels (optics/focal_plane.hpp) relative to the IFU's central fibre: 9 um pixels, so
// the layout does not depend on the plate scale. Pure values and functions; thread-safe.
#pragma once

#include <string>
#include <vector>

namespace lvmagp::optics {

struct IfuFibre {
  std::string name;  // "C" (central), then "R<ring>.<k>" counter-clockwise from +x
  double dx_px = 0.0, dz_px = 0.0;
};

struct IfuLayout {
  double pitch_px = 330.0 / 9.0;               // 36.7 full-frame px between fibre centres
  double core_radius_px = 0.5 * 35.3 / 1.009;  // 17.5 px
  std::vector<IfuFibre> fibres;
};

// The central fibre and `rings` hexagonal rings around it (1 + 3 r (r + 1) fibres): LVM's
// 35.3" fibre cores (radius 17.5 px at 1.009"/px) on its 330 um pitch.
IfuLayout lvm_ifu_layout(int rings = 2);

// The fraction of a circular Gaussian star image (sigma px) whose centre is rho px from a fibre's
// centre that falls on a fibre core of radius r px: the integral over the core of the offset
// Gaussian (Rice's encircled energy), by Simpson's rule over the radius. In [0, 1].
double gaussian_disc_fraction(double rho_px, double radius_px, double sigma_px);

}  // namespace lvmagp::optics
