#include "astrometry/pattern_match.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <unordered_map>

#include "astrometry/quad_hash.hpp"

namespace lvmagp::astrometry {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::array<double, 3> unit_vector(double ra_deg, double dec_deg) {
  const double ra = ra_deg * kDeg, dec = dec_deg * kDeg;
  return {std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra), std::sin(dec)};
}
double dot(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
std::array<double, 3> cross(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
std::array<double, 3> normalised(std::array<double, 3> a) {
  const double n = std::sqrt(dot(a, a));
  return {a[0] / n, a[1] / n, a[2] / n};
}
// Angle between unit vectors, accurate at small separations.
double angle_deg(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const auto c = cross(a, b);
  return std::atan2(std::sqrt(dot(c, c)), dot(a, b)) / kDeg;
}

// Gnomonic plane at a unit vector m: basis east e, north n.
struct LocalPlane {
  std::array<double, 3> m, e, n;
  explicit LocalPlane(const std::array<double, 3>& mid) : m(mid) {
    std::array<double, 3> z{0.0, 0.0, 1.0};
    auto east = cross(z, m);
    if (dot(east, east) < 1e-20) east = {0.0, 1.0, 0.0};  // at a pole any east will do
    e = normalised(east);
    n = cross(m, e);
  }
  QuadPoint project(const std::array<double, 3>& p) const {
    const double w = dot(p, m);
    return {dot(p, e) / w, dot(p, n) / w};
  }
};

}  // namespace

core::Result<std::unique_ptr<SkyIndex>> SkyIndex::build(const Catalog& catalog,
                                                        core::SkyPosition centre, double radius_deg,
                                                        const SkyIndexOptions& options) {
  std::unique_ptr<SkyIndex> index(new SkyIndex());
  index->centre_ = centre;
  index->radius_deg_ = radius_deg;
  index->options_ = options;
  index->plane_ = TangentPlane(centre.ra.deg(), centre.dec.deg());

  // Raise the magnitude limit until the region has enough stars per uniformisation cell.
  const double area_deg2 =
      2.0 * std::numbers::pi * (1.0 - std::cos(radius_deg * kDeg)) / (kDeg * kDeg);
  const double cells = area_deg2 / (options.cell_deg * options.cell_deg);
  std::vector<CatalogStar> stars;
  for (double mag : {11.0, 12.5, 14.0, 15.5, 17.0}) {
    mag = std::min(mag, options.max_mag);
    ConeQuery q{centre.ra.deg(), centre.dec.deg(), std::min(radius_deg, 180.0), mag};
    auto cone = catalog.cone(q);
    if (!cone) return tl::unexpected(cone.error());
    stars = std::move(*cone);
    index->mag_limit_ = mag;
    if (static_cast<double>(stars.size()) >= options.min_stars_per_cell * cells ||
        mag >= options.max_mag)
      break;
  }
  std::stable_sort(stars.begin(), stars.end(),
                   [](const CatalogStar& a, const CatalogStar& b) { return a.mag < b.mag; });
  if (std::isfinite(options.epoch_jyear))
    for (auto& s : stars) s = propagate_star(s, options.epoch_jyear - 2000.0);

  const bool wide = options.wide_max_quad_deg > options.max_quad_deg;
  for (const auto& s : stars) {
    Star st;
    st.star = s;
    st.unit = unit_vector(s.ra_deg, s.dec_deg);
    if (!index->plane_.sky_to_plane(s.ra_deg, s.dec_deg, st.plane_xi_deg, st.plane_eta_deg))
      continue;
    index->star_points_.pts.push_back({st.plane_xi_deg, st.plane_eta_deg});
    index->stars_.push_back(st);
  }
  index->uniform_ = index->uniformised(options.cell_deg, options.stars_per_cell);
  if (wide)
    index->uniform_wide_ = index->uniformised(options.wide_cell_deg, 2 * options.stars_per_cell);
  index->star_tree_ = std::make_unique<detail::KdTree<2>>(
      2, index->star_points_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  index->star_tree_->buildIndex();
  index->build_quads(index->uniform_, options.min_quad_deg, options.max_quad_deg);
  if (wide)
    index->build_quads(index->uniform_wide_, options.max_quad_deg, options.wide_max_quad_deg);
  index->code_tree_ = std::make_unique<detail::KdTree<4>>(
      4, index->codes_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  index->code_tree_->buildIndex();
  return index;
}

std::vector<std::uint32_t> SkyIndex::uniformised(double cell_deg, int per_cell) const {
  std::vector<std::uint32_t> out;
  std::unordered_map<std::int64_t, int> count;
  for (std::uint32_t i = 0; i < stars_.size(); ++i) {
    const auto cx = static_cast<std::int64_t>(std::floor(stars_[i].plane_xi_deg / cell_deg));
    const auto cy = static_cast<std::int64_t>(std::floor(stars_[i].plane_eta_deg / cell_deg));
    if (count[cx * 1000003 + cy]++ < per_cell) out.push_back(i);
  }
  return out;
}

void SkyIndex::build_quads(const std::vector<std::uint32_t>& uniform, double min_ab_deg,
                           double max_ab_deg) {
  // A tree over the uniformised stars only.
  detail::PointCloud<2> upts;
  for (auto i : uniform) upts.pts.push_back(star_points_.pts[i]);
  detail::KdTree<2> utree(2, upts, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  utree.buildIndex();
  // Plane distances exceed angles by at most 1 / cos^2 of the region radius.
  const double stretch = 1.0 + std::pow(std::tan(std::min(radius_deg_, 60.0) * kDeg), 2);
  std::vector<std::pair<std::uint32_t, double>> near, inside;
  nanoflann::SearchParams unsorted(32, 0.0f, false);
  for (std::uint32_t ui = 0; ui < uniform.size(); ++ui) {
    const Star& a = stars_[uniform[ui]];
    const double r = max_ab_deg * stretch;
    near.clear();
    utree.radiusSearch(upts.pts[ui].data(), r * r, near, unsorted);
    for (const auto& [uj, d2] : near) {
      if (uj <= ui) continue;
      const Star& b = stars_[uniform[uj]];
      const double ab = angle_deg(a.unit, b.unit);
      if (ab < min_ab_deg || ab > max_ab_deg) continue;
      const LocalPlane local(
          normalised({a.unit[0] + b.unit[0], a.unit[1] + b.unit[1], a.unit[2] + b.unit[2]}));
      const QuadPoint pa = local.project(a.unit), pb = local.project(b.unit);
      const double half = 0.5 * std::hypot(pa.x - pb.x, pa.y - pb.y);
      const std::array<double, 2> mid{0.5 * (upts.pts[ui][0] + upts.pts[uj][0]),
                                      0.5 * (upts.pts[ui][1] + upts.pts[uj][1])};
      const double rc = 0.5 * ab * stretch * 1.01;
      inside.clear();
      utree.radiusSearch(mid.data(), rc * rc, inside, unsorted);
      // The brightest four (smallest uniform index = brightest) strictly inside the circle.
      std::array<std::uint32_t, 4> best{};
      std::array<QuadPoint, 4> best_pt{};
      int nb = 0;
      std::sort(inside.begin(), inside.end());
      for (const auto& [uk, dk] : inside) {
        if (uk == ui || uk == uj) continue;
        const QuadPoint pk = local.project(stars_[uniform[uk]].unit);
        if (std::hypot(pk.x, pk.y) >= half * 0.999) continue;
        best[nb] = uk;
        best_pt[nb] = pk;
        if (++nb == 4) break;
      }
      static constexpr std::array<std::array<int, 2>, 6> kPairs{
          {{0, 1}, {0, 2}, {1, 2}, {0, 3}, {1, 3}, {2, 3}}};
      for (int q = 0; q < std::min(options_.quads_per_pair, 6); ++q) {
        const auto [c, d] = kPairs[q];
        if (d >= nb) break;
        const std::array<std::uint32_t, 4> ids{uniform[ui], uniform[uj], uniform[best[c]],
                                               uniform[best[d]]};
        const QuadCode code = quad_code({pa, pb, best_pt[c], best_pt[d]});
        Quad quad;
        for (int k = 0; k < 4; ++k) quad.star[k] = ids[code.order[k]];
        quad.ab_deg = ab;
        quads_.push_back(quad);
        codes_.pts.push_back(code.code);
      }
    }
  }
}

void SkyIndex::build_triangles() const {
  const double min_long = options_.min_quad_deg, max_long = options_.triangle_max_deg;
  if (max_long <= min_long) return;
  // The brightest triangle_stars_per_cell stars of each cell: a sparse region's every star (a
  // frame that needs triangles has few, and often several in one cell), a dense one's bounded.
  const std::vector<std::uint32_t> subset =
      uniformised(options_.cell_deg, options_.triangle_stars_per_cell);
  detail::PointCloud<2> upts;
  for (auto i : subset) upts.pts.push_back(star_points_.pts[i]);
  detail::KdTree<2> utree(2, upts, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  utree.buildIndex();
  const double stretch = 1.0 + std::pow(std::tan(std::min(radius_deg_, 60.0) * kDeg), 2);
  std::vector<std::pair<std::uint32_t, double>> near;
  std::vector<std::uint32_t> later;
  std::vector<double> from_a;
  const double max_chord = 2.0 * std::sin(0.5 * max_long * kDeg) * 1.000001;
  const double max_chord2 = max_chord * max_chord;
  nanoflann::SearchParams unsorted(32, 0.0f, false);
  for (std::uint32_t ui = 0; ui < subset.size(); ++ui) {
    const double r = max_long * stretch;
    near.clear();
    utree.radiusSearch(upts.pts[ui].data(), r * r, near, unsorted);
    later.clear();
    for (const auto& [uj, d2] : near)
      if (uj > ui) later.push_back(uj);
    std::sort(later.begin(), later.end());
    const auto& a = stars_[subset[ui]].unit;
    // The sides from A, once per neighbour; B-C is tested on its chord before its angle.
    from_a.clear();
    for (auto uj : later) from_a.push_back(angle_deg(a, stars_[subset[uj]].unit));
    for (std::size_t j = 0; j < later.size(); ++j) {
      const auto& b = stars_[subset[later[j]]].unit;
      const double ab = from_a[j];
      if (ab > max_long || ab < options_.triangle_min_side_deg) continue;
      for (std::size_t k = j + 1; k < later.size(); ++k) {
        const double ac = from_a[k];
        if (ac > max_long || ac < options_.triangle_min_side_deg) continue;
        const auto& c = stars_[subset[later[k]]].unit;
        const std::array<double, 3> bc_vec{b[0] - c[0], b[1] - c[1], b[2] - c[2]};
        if (dot(bc_vec, bc_vec) > max_chord2) continue;
        // side[v] is the side opposite vertex v.
        const std::array<double, 3> side{angle_deg(b, c), ac, ab};
        const auto [lo, hi] = std::minmax_element(side.begin(), side.end());
        if (*hi > max_long || *hi < min_long || *lo < options_.triangle_min_side_deg) continue;
        std::array<int, 3> v{0, 1, 2};
        std::sort(v.begin(), v.end(), [&](int x, int y) { return side[x] > side[y]; });
        const std::array<std::uint32_t, 3> ids{subset[ui], subset[later[j]], subset[later[k]]};
        triangles_.push_back({{ids[v[0]], ids[v[1]], ids[v[2]]}, side[v[0]]});
        triangle_codes_.pts.push_back({side[v[1]] / side[v[0]], side[v[2]] / side[v[0]]});
      }
    }
  }
  if (triangles_.empty()) return;
  triangle_tree_ = std::make_unique<detail::KdTree<2>>(
      2, triangle_codes_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  triangle_tree_->buildIndex();
}

const std::vector<SkyIndex::Triangle>& SkyIndex::triangles() const {
  std::call_once(triangles_once_, [this] { build_triangles(); });
  return triangles_;
}

void SkyIndex::find_triangles(const std::array<double, 2>& code, double tolerance,
                              std::vector<std::pair<std::uint32_t, double>>& out) const {
  out.clear();
  if (triangles().empty()) return;
  triangle_tree_->radiusSearch(code.data(), tolerance * tolerance, out,
                               nanoflann::SearchParams(32, 0.0f, false));
}

void SkyIndex::find_quads(const std::array<double, 4>& code, double tolerance,
                          std::vector<std::pair<std::uint32_t, double>>& out) const {
  out.clear();
  if (quads_.empty()) return;
  code_tree_->radiusSearch(code.data(), tolerance * tolerance, out,
                           nanoflann::SearchParams(32, 0.0f, true));
}

std::vector<std::uint32_t> SkyIndex::stars_near(double ra_deg, double dec_deg,
                                                double radius_deg) const {
  std::vector<std::uint32_t> out;
  double xi = 0.0, eta = 0.0;
  if (stars_.empty() || !plane_.sky_to_plane(ra_deg, dec_deg, xi, eta)) return out;
  const double theta = std::min(std::hypot(xi, eta) * kDeg + radius_deg * kDeg, 1.4);
  const double r = radius_deg / std::pow(std::cos(theta), 2) * 1.01;
  std::vector<std::pair<std::uint32_t, double>> found;
  const std::array<double, 2> q{xi, eta};
  star_tree_->radiusSearch(q.data(), r * r, found, nanoflann::SearchParams(32, 0.0f, false));
  const auto u = unit_vector(ra_deg, dec_deg);
  const double cos_r = std::cos(radius_deg * kDeg);
  for (const auto& [i, d2] : found)
    if (dot(stars_[i].unit, u) >= cos_r) out.push_back(i);
  std::sort(out.begin(), out.end());  // stars_ is sorted by magnitude
  return out;
}

}  // namespace lvmagp::astrometry
