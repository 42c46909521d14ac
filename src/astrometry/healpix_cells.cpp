#include "astrometry/healpix_cells.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>

#include <chealpix.h>

namespace lvmagp::astrometry {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

void unit_vector(double ra_deg, double dec_deg, double out[3]) {
  const double ra = ra_deg * kDegToRad, dec = dec_deg * kDegToRad;
  out[0] = std::cos(dec) * std::cos(ra);
  out[1] = std::cos(dec) * std::sin(ra);
  out[2] = std::sin(dec);
}

double angle_between(const double a[3], const double b[3]) {
  const double cx = a[1] * b[2] - a[2] * b[1];
  const double cy = a[2] * b[0] - a[0] * b[2];
  const double cz = a[0] * b[1] - a[1] * b[0];
  return std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz),
                    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}

}  // namespace

bool valid_healpix_nside(long nside) {
  return nside >= 1 && nside <= 8192 && (nside & (nside - 1)) == 0;
}

double healpix_max_pixel_radius_rad(long nside) {
  // Healpix_Base::max_pixrad: from the vertex at z = 2/3, phi = pi / (4 nside) to the one at
  // z = 1 - (1 - 1/nside)^2 / 3, phi = 0.
  auto from_z_phi = [](double z, double phi, double out[3]) {
    const double s = std::sqrt((1.0 - z) * (1.0 + z));
    out[0] = s * std::cos(phi);
    out[1] = s * std::sin(phi);
    out[2] = z;
  };
  double va[3], vb[3];
  from_z_phi(2.0 / 3.0, std::numbers::pi / (4.0 * static_cast<double>(nside)), va);
  double t1 = 1.0 - 1.0 / static_cast<double>(nside);
  t1 *= t1;
  from_z_phi(1.0 - t1 / 3.0, 0.0, vb);
  return angle_between(va, vb);
}

long healpix_cell(long nside, double ra_deg, double dec_deg) {
  long pix = 0;
  ang2pix_nest(nside, (90.0 - dec_deg) * kDegToRad, ra_deg * kDegToRad, &pix);
  return pix;
}

std::vector<long> healpix_cells_in_cone(long nside, const ConeQuery& query) {
  assert(valid_healpix_nside(nside));  // else the descent below never reaches nside
  double centre[3];
  unit_vector(query.ra_deg, query.dec_deg, centre);
  const double radius = query.radius_deg * kDegToRad;
  std::vector<long> cells;
  struct Cell {
    long nside, pix;
  };
  std::vector<Cell> todo;
  for (long base = 0; base < 12; ++base) todo.push_back({1, base});
  while (!todo.empty()) {
    const Cell c = todo.back();
    todo.pop_back();
    double v[3];
    pix2vec_nest(c.nside, c.pix, v);
    // 1% and 1e-9 rad of slack: a wider net costs a few cells, a narrower one loses stars.
    const double reach = radius + 1.01 * healpix_max_pixel_radius_rad(c.nside) + 1e-9;
    if (angle_between(centre, v) > reach) continue;
    if (c.nside == nside) {
      cells.push_back(c.pix);
      continue;
    }
    for (long k = 0; k < 4; ++k) todo.push_back({2 * c.nside, 4 * c.pix + k});
  }
  std::sort(cells.begin(), cells.end());
  return cells;
}

ConeTest::ConeTest(const ConeQuery& query) : mag_limit_(query.mag_limit) {
  unit_vector(query.ra_deg, query.dec_deg, centre_);
  // Squared chord length of the radius: exact at all radii, unlike 1 - cos(r) near 0.
  const double half_chord = std::sin(0.5 * query.radius_deg * kDegToRad);
  chord2_ = 4.0 * half_chord * half_chord;
}

bool ConeTest::contains(double ra_deg, double dec_deg) const {
  double v[3];
  unit_vector(ra_deg, dec_deg, v);
  const double dx = v[0] - centre_[0], dy = v[1] - centre_[1], dz = v[2] - centre_[2];
  return dx * dx + dy * dy + dz * dz <= chord2_;
}

}  // namespace lvmagp::astrometry
