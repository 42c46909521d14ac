// astrometry/pattern_match.hpp: the catalog side of the hinted solver: a SkyIndex of one region.
//
// A SkyIndex holds the catalog stars of a cone (to a magnitude limit chosen so that the region
// has enough stars), a uniformised subset (the brightest stars_per_cell per grid cell, as
// astrometry.net's index builder does) and the quads of that subset (quad_hash.hpp) whose widest
// pair lies in [min_quad_deg, max_quad_deg], each pair with the brightest stars inside its
// circle as C and D, in a 4-D k-d tree (nanoflann) of codes. Codes are computed in the exact
// gnomonic plane at each pair's midpoint with xi east, eta north. Triangles, for frames too
// sparse for a quad, are built on first use, once (std::once_flag); otherwise immutable once
// built; const methods are thread-safe. Built by HintedSolver and cached per region
// (hinted_solver.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>

#include <nanoflann.hpp>

#include "astrometry/catalog.hpp"
#include "astrometry/fit_tan.hpp"
#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::astrometry {

namespace detail {
// A nanoflann dataset of D-dimensional double points.
template <int D>
struct PointCloud {
  std::vector<std::array<double, D>> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return pts[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
template <int D>
using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointCloud<D>>,
                                        PointCloud<D>, D, std::uint32_t>;
}  // namespace detail

struct SkyIndexOptions {
  // Widest-pair separations of the quads, deg (the solver derives them from the frame: 0.15 to
  // 0.9 of the frame height at the scale hint's extremes).
  double min_quad_deg = 0.04;
  double max_quad_deg = 0.30;
  // Uniformisation: a grid of cells of this size (deg) in the region's tangent plane keeps the
  // brightest stars_per_cell stars of each cell for quads.
  double cell_deg = 0.08;
  int stars_per_cell = 2;
  // Wide quads, for sparse catalogs (a handful of stars on the chip, often further apart than
  // max_quad_deg): widest pairs in (max_quad_deg, wide_max_quad_deg], from the brightest
  // 2 * stars_per_cell stars of cells of wide_cell_deg. wide_max_quad_deg <= max_quad_deg: none.
  double wide_max_quad_deg = 0.0;
  double wide_cell_deg = 0.16;
  // Triangles, for frames with too few catalog stars for a quad (HintedSolver's sparse case): of
  // the brightest triangle_stars_per_cell stars of each cell (cell_deg), those whose longest
  // side lies in [min_quad_deg, triangle_max_deg] and whose shortest side is at least
  // triangle_min_side_deg, built on the first find_triangles(). triangle_max_deg <= min_quad_deg:
  // none.
  double triangle_min_side_deg = 0.0;
  double triangle_max_deg = 0.0;
  int triangle_stars_per_cell = 4;
  // Positions moved by proper motion from J2000.0 to this Julian epoch; NaN: as catalogued.
  double epoch_jyear = std::numeric_limits<double>::quiet_NaN();
  // Quads per pair: C, D from the brightest four stars in the pair's circle, pairs (1,2), (1,3),
  // (2,3), (1,4), (2,4), (3,4) in that order, at most this many (<= 6).
  int quads_per_pair = 6;
  // The magnitude limit is raised in steps (11, 12.5, 14, 15.5, 17) until the cone holds at least
  // min_stars_per_cell stars per cell on average, or it reaches max_mag.
  double min_stars_per_cell = 4.0;
  double max_mag = 17.0;
};

class SkyIndex {
 public:
  struct Star {
    CatalogStar star;
    std::array<double, 3> unit{};  // ICRS unit vector
    double plane_xi_deg = 0.0;     // in the region's tangent plane
    double plane_eta_deg = 0.0;
  };
  struct Quad {
    std::array<std::uint32_t, 4> star{};  // indices into stars(): A, B, C, D of the code
    double ab_deg = 0.0;
  };
  struct Triangle {
    // Indices into stars(), of the vertices opposite the longest, the middle and the shortest
    // side.
    std::array<std::uint32_t, 3> star{};
    double longest_deg = 0.0;
  };

  // Builds the index of the cone (centre, radius_deg). Errors: the catalog's.
  static core::Result<std::unique_ptr<SkyIndex>> build(const Catalog& catalog,
                                                       core::SkyPosition centre, double radius_deg,
                                                       const SkyIndexOptions& options);

  core::SkyPosition centre() const { return centre_; }
  double radius_deg() const { return radius_deg_; }
  const SkyIndexOptions& options() const { return options_; }
  double mag_limit() const { return mag_limit_; }
  const std::vector<Star>& stars() const { return stars_; }  // sorted by magnitude
  const std::vector<Quad>& quads() const { return quads_; }
  const TangentPlane& plane() const { return plane_; }

  // Indices of quads whose code lies within `tolerance` (4-D Euclidean) of `code`.
  void find_quads(const std::array<double, 4>& code, double tolerance,
                  std::vector<std::pair<std::uint32_t, double>>& out) const;
  // Indices into triangles() of those whose shape code (middle / longest, shortest / longest
  // side; the same in both parities) lies within `tolerance` (2-D Euclidean) of `code`. The
  // triangles are built on the first call (thread-safe), so an index whose frames all solve by
  // quads never pays for them.
  void find_triangles(const std::array<double, 2>& code, double tolerance,
                      std::vector<std::pair<std::uint32_t, double>>& out) const;
  const std::vector<Triangle>& triangles() const;
  // Indices of stars within radius_deg (angular) of a sky position, brightest first.
  std::vector<std::uint32_t> stars_near(double ra_deg, double dec_deg, double radius_deg) const;

 private:
  SkyIndex() = default;
  // astrometry.net's uniformisation: the brightest per_cell stars (indices into stars_, which is
  // brightest first) of each cell_deg x cell_deg cell of the region's tangent plane.
  std::vector<std::uint32_t> uniformised(double cell_deg, int per_cell) const;
  // Adds the quads of a uniformised subset whose widest pair lies in [min_ab_deg, max_ab_deg].
  void build_quads(const std::vector<std::uint32_t>& uniform, double min_ab_deg, double max_ab_deg);
  void build_triangles() const;

  core::SkyPosition centre_;
  double radius_deg_ = 0.0;
  SkyIndexOptions options_;
  double mag_limit_ = 0.0;
  TangentPlane plane_;
  std::vector<Star> stars_;
  std::vector<std::uint32_t> uniform_;       // indices of the uniformised subset
  std::vector<std::uint32_t> uniform_wide_;  // ... of the wide quads' coarser subset
  std::vector<Quad> quads_;
  detail::PointCloud<2> star_points_;
  std::unique_ptr<detail::KdTree<2>> star_tree_;
  detail::PointCloud<4> codes_;
  std::unique_ptr<detail::KdTree<4>> code_tree_;
  // Built once, on first use, under triangles_once_.
  mutable std::once_flag triangles_once_;
  mutable std::vector<Triangle> triangles_;
  mutable detail::PointCloud<2> triangle_codes_;
  mutable std::unique_ptr<detail::KdTree<2>> triangle_tree_;
};

}  // namespace lvmagp::astrometry
