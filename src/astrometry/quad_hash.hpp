// astrometry/quad_hash.hpp: similarity-invariant codes of four-star patterns (quads).
//
// As in astrometry.net (Lang et al. 2010, AJ 139, 1782, Sec. 2.1): of four points, A and B are
// the most widely separated pair; the similarity that maps A to (0, 0) and B to (1, 1) maps the
// other two, C and D, to (cx, cy) and (dx, dy), the 4-D code. It is invariant to translation,
// rotation and scale (not to a reflection: a mirrored quad has code (cy, cx, dy, dx)). The
// canonical code has cx <= dx and cx + dx <= 1 (swapping A/B and C/D as needed). Points are in
// any planar unit (pixels, tangent-plane degrees). Pure functions; thread-safe.
#pragma once

#include <array>

namespace lvmagp::astrometry {

struct QuadPoint {
  double x = 0.0;
  double y = 0.0;
};

struct QuadCode {
  std::array<double, 4> code{};  // cx, cy, dx, dy
  std::array<int, 4> order{};    // indices into the input of A, B, C, D
  double ab = 0.0;               // |AB| in the input unit
  bool c_and_d_inside = false;   // both C and D inside the circle with diameter AB
};

// The canonical code of four points p[0..3]. A and B are chosen as the widest pair.
QuadCode quad_code(const std::array<QuadPoint, 4>& p);

// The code of C and D for a given A, B (no canonicalisation, no widest-pair choice).
std::array<double, 4> quad_code_for(QuadPoint a, QuadPoint b, QuadPoint c, QuadPoint d);

}  // namespace lvmagp::astrometry
