// astrometry/healpix_cells.hpp: HEALPix NESTED cells for cone searches over bucketed catalogs.
//
// chealpix has no query_disc, so cells_in_cone() descends the NESTED hierarchy from the 12 base
// cells and keeps a cell while its centre lies within the cone's radius plus the cell's maximal
// radius (Healpix_Base::max_pixrad): a superset of the cells the cone touches, never missing one.
// nside is a power of two in [1, 8192]. Pure functions of their arguments; thread-safe.
// ConeTest is the exact membership test (squared chord, exact at all radii).
#pragma once

#include <cstdint>
#include <vector>

#include "astrometry/catalog.hpp"

namespace lvmagp::astrometry {

// True when nside is a power of two in [1, 8192].
bool valid_healpix_nside(long nside);

// The largest angular distance, rad, from a cell's centre to any point of the cell at this nside
// (Healpix_Base::max_pixrad, HEALPix C++; 48.19 deg at nside 1).
double healpix_max_pixel_radius_rad(long nside);

// The NESTED cell holding (ra_deg, dec_deg).
long healpix_cell(long nside, double ra_deg, double dec_deg);

// Every NESTED cell at nside that may hold a point of the cone (a superset), ascending. The
// query must be valid (validate(ConeQuery)).
std::vector<long> healpix_cells_in_cone(long nside, const ConeQuery& query);

// Whether a position lies inside a query's cone (and the star passes its magnitude limit).
class ConeTest {
 public:
  explicit ConeTest(const ConeQuery& query);
  bool contains(double ra_deg, double dec_deg) const;
  bool accepts(const CatalogStar& star) const {
    return star.mag <= mag_limit_ && contains(star.ra_deg, star.dec_deg);
  }

 private:
  double centre_[3];
  double chord2_;
  double mag_limit_;
};

}  // namespace lvmagp::astrometry
