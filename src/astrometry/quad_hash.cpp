#include "astrometry/quad_hash.hpp"

#include <cmath>
#include <utility>

namespace lvmagp::astrometry {

std::array<double, 4> quad_code_for(QuadPoint a, QuadPoint b, QuadPoint c, QuadPoint d) {
  // In complex numbers: T(p) = (p - A) (1 + i) / (B - A) maps A to 0 and B to 1 + i.
  const double bx = b.x - a.x, by = b.y - a.y;
  const double n2 = bx * bx + by * by;
  auto map = [&](QuadPoint p, double& ox, double& oy) {
    const double px = p.x - a.x, py = p.y - a.y;
    // (px + i py) / (bx + i by) = (px + i py)(bx - i by) / n2
    const double qx = (px * bx + py * by) / n2, qy = (py * bx - px * by) / n2;
    // times (1 + i)
    ox = qx - qy;
    oy = qx + qy;
  };
  std::array<double, 4> out{};
  map(c, out[0], out[1]);
  map(d, out[2], out[3]);
  return out;
}

QuadCode quad_code(const std::array<QuadPoint, 4>& p) {
  QuadCode q;
  int ia = 0, ib = 1;
  double best = -1.0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) {
      const double dx = p[i].x - p[j].x, dy = p[i].y - p[j].y;
      const double d = dx * dx + dy * dy;
      if (d > best) {
        best = d;
        ia = i;
        ib = j;
      }
    }
  int ic = -1, id = -1;
  for (int i = 0; i < 4; ++i) {
    if (i == ia || i == ib) continue;
    (ic < 0 ? ic : id) = i;
  }
  q.ab = std::sqrt(best);
  auto code = quad_code_for(p[ia], p[ib], p[ic], p[id]);
  if (code[0] + code[2] > 1.0) {
    std::swap(ia, ib);
    code = {1.0 - code[0], 1.0 - code[1], 1.0 - code[2], 1.0 - code[3]};
  }
  if (code[0] > code[2]) {
    std::swap(ic, id);
    code = {code[2], code[3], code[0], code[1]};
  }
  q.code = code;
  q.order = {ia, ib, ic, id};
  // Inside the circle with diameter AB: distance from (0.5, 0.5) below sqrt(0.5).
  auto inside = [](double x, double y) {
    return (x - 0.5) * (x - 0.5) + (y - 0.5) * (y - 0.5) < 0.5;
  };
  q.c_and_d_inside = inside(code[0], code[1]) && inside(code[2], code[3]);
  return q;
}

}  // namespace lvmagp::astrometry
