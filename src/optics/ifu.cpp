#include "optics/ifu.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

namespace lvmagp::optics {

namespace {
// e^-x I0(x): the scaled modified Bessel function, asymptotic beyond where I0 overflows.
double i0e(double x) {
  if (x < 200.0) return std::cyl_bessel_i(0.0, x) * std::exp(-x);
  const double y = 1.0 / (8.0 * x);
  return (1.0 + y + 4.5 * y * y) / std::sqrt(2.0 * std::numbers::pi * x);
}
}  // namespace

IfuLayout lvm_ifu_layout(int rings) {
  IfuLayout l;
  l.pitch_px = 330.0 / 9.0;
  l.core_radius_px = 0.5 * 35.3 / 1.009;
  l.fibres.push_back({"C", 0.0, 0.0});
  // Ring r of a hexagonal packing: 6 r fibres along the hexagon whose corners are r pitches out.
  for (int r = 1; r <= rings; ++r) {
    int k = 0;
    for (int side = 0; side < 6; ++side) {
      const double a0 = side * std::numbers::pi / 3.0, a1 = (side + 1) * std::numbers::pi / 3.0;
      for (int j = 0; j < r; ++j) {
        const double f = static_cast<double>(j) / r;
        const double x = r * l.pitch_px * ((1 - f) * std::cos(a0) + f * std::cos(a1));
        const double z = r * l.pitch_px * ((1 - f) * std::sin(a0) + f * std::sin(a1));
        l.fibres.push_back({fmt::format("R{}.{}", r, ++k), x, z});
      }
    }
  }
  return l;
}

double gaussian_disc_fraction(double rho, double radius, double sigma) {
  if (!(sigma > 0.0) || !(radius > 0.0)) return 0.0;
  rho = std::abs(rho);
  const double lo = std::max(0.0, rho - 8.0 * sigma), hi = std::min(radius, rho + 8.0 * sigma);
  if (!(hi > lo)) return rho < radius ? 1.0 : 0.0;
  // P = int_0^R (r / s^2) exp(-(r - rho)^2 / 2 s^2) i0e(r rho / s^2) dr.
  const double s2 = sigma * sigma;
  auto f = [&](double r) {
    return r / s2 * std::exp(-(r - rho) * (r - rho) / (2.0 * s2)) * i0e(r * rho / s2);
  };
  constexpr int kN = 200;  // even
  const double h = (hi - lo) / kN;
  double sum = f(lo) + f(hi);
  for (int i = 1; i < kN; ++i) sum += (i % 2 ? 4.0 : 2.0) * f(lo + i * h);
  return std::clamp(sum * h / 3.0, 0.0, 1.0);
}

}  // namespace lvmagp::optics
