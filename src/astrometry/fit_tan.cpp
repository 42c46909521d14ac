#include "astrometry/fit_tan.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include <fmt/format.h>
#include <Eigen/Dense>

namespace lvmagp::astrometry {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
// Pixel offsets are divided by this before they enter the design matrix (conditioning).
constexpr double kNorm = 1000.0;

// Exponents (p, q) of the fitted terms u^p v^q: constant, linear, then orders 2..order.
std::vector<std::pair<int, int>> terms_for(int sip_order) {
  std::vector<std::pair<int, int>> t{{0, 0}, {1, 0}, {0, 1}};
  for (int n = 2; n <= sip_order; ++n)
    for (int p = n; p >= 0; --p) t.emplace_back(p, n - p);
  return t;
}

double wrap_360(double ra) {
  ra = std::fmod(ra, 360.0);
  return ra < 0 ? ra + 360.0 : ra;
}

struct LinearFit {
  std::vector<std::pair<int, int>> terms;
  Eigen::VectorXd cx, cy;  // coefficients of xi, eta in normalised (u, v)
};

double eval(const LinearFit& f, const Eigen::VectorXd& c, double un, double vn) {
  double s = 0.0;
  for (std::size_t k = 0; k < f.terms.size(); ++k)
    s += c[static_cast<Eigen::Index>(k)] * std::pow(un, f.terms[k].first) *
         std::pow(vn, f.terms[k].second);
  return s;
}

}  // namespace

TangentPlane::TangentPlane(double ra0_deg, double dec0_deg)
    : ra0_deg_(ra0_deg),
      dec0_deg_(dec0_deg),
      sin_dec0_(std::sin(dec0_deg * kDeg)),
      cos_dec0_(std::cos(dec0_deg * kDeg)) {}

bool TangentPlane::sky_to_plane(double ra_deg, double dec_deg, double& xi_deg,
                                double& eta_deg) const {
  const double dra = (ra_deg - ra0_deg_) * kDeg;
  const double sd = std::sin(dec_deg * kDeg), cd = std::cos(dec_deg * kDeg);
  const double sa = std::sin(dra), ca = std::cos(dra);
  const double den = sd * sin_dec0_ + cd * cos_dec0_ * ca;
  if (den <= 1e-12) return false;
  xi_deg = cd * sa / den / kDeg;
  eta_deg = (sd * cos_dec0_ - cd * sin_dec0_ * ca) / den / kDeg;
  return true;
}

void TangentPlane::plane_to_sky(double xi_deg, double eta_deg, double& ra_deg,
                                double& dec_deg) const {
  const double xi = xi_deg * kDeg, eta = eta_deg * kDeg;
  const double den = cos_dec0_ - eta * sin_dec0_;
  ra_deg = wrap_360(ra0_deg_ + std::atan2(xi, den) / kDeg);
  dec_deg = std::atan2(sin_dec0_ + eta * cos_dec0_, std::hypot(xi, den)) / kDeg;
}

void TanModel::pixel_to_sky(double x, double y, double& ra_deg, double& dec_deg) const {
  const double u = x - crpix_x, v = y - crpix_y;
  plane.plane_to_sky(cd[0] * u + cd[1] * v + offset_xi_deg, cd[2] * u + cd[3] * v + offset_eta_deg,
                     ra_deg, dec_deg);
}

bool TanModel::sky_to_pixel(double ra_deg, double dec_deg, double& x, double& y) const {
  double xi = 0.0, eta = 0.0;
  if (!plane.sky_to_plane(ra_deg, dec_deg, xi, eta)) return false;
  xi -= offset_xi_deg;
  eta -= offset_eta_deg;
  const double det = cd[0] * cd[3] - cd[1] * cd[2];
  x = crpix_x + (cd[3] * xi - cd[1] * eta) / det;
  y = crpix_y + (-cd[2] * xi + cd[0] * eta) / det;
  return true;
}

TanParameters TanModel::tan_parameters() const {
  TanParameters t;
  t.crval_ra_deg = plane.ra0_deg();
  t.crval_dec_deg = plane.dec0_deg();
  t.crpix_x = crpix_x;
  t.crpix_y = crpix_y;
  t.cd = cd;
  return t;
}

core::Result<Wcs> TanFit::wcs() const {
  return Wcs::tan(model.tan_parameters(), sip);
}

int min_points_for_sip_order(int sip_order) {
  return static_cast<int>(terms_for(sip_order < 2 ? 1 : sip_order).size());
}

core::Result<TanFit> fit_tan(std::span<const FitPoint> points, const TanFitOptions& options) {
  using core::ErrorCode;
  if (options.sip_order != 0 && options.sip_order != 2 && options.sip_order != 3)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("sip_order {} must be 0, 2 or 3", options.sip_order));
  const int order = options.sip_order < 2 ? 1 : options.sip_order;
  const int need = min_points_for_sip_order(options.sip_order);
  const int n = static_cast<int>(points.size());
  if (n < need)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("{} points are too few for a TAN fit of SIP order {} (need {})",
                                  n, options.sip_order, need));

  LinearFit fit;
  fit.terms = terms_for(order);
  const int nt = static_cast<int>(fit.terms.size());
  TangentPlane plane = options.crval_guess ? TangentPlane(options.crval_guess->ra.deg(),
                                                          options.crval_guess->dec.deg())
                                           : TangentPlane(points[0].ra_deg, points[0].dec_deg);
  std::vector<bool> inlier(static_cast<std::size_t>(n), true);
  std::vector<double> xi(static_cast<std::size_t>(n)), eta(static_cast<std::size_t>(n));
  std::vector<double> resid(static_cast<std::size_t>(n), 0.0);

  auto project_all = [&]() -> bool {
    for (int i = 0; i < n; ++i)
      if (!plane.sky_to_plane(points[i].ra_deg, points[i].dec_deg, xi[i], eta[i])) return false;
    return true;
  };
  // One weighted linear least-squares solve over the current inliers.
  auto solve_once = [&]() -> bool {
    int m = 0;
    for (int i = 0; i < n; ++i) m += inlier[i] ? 1 : 0;
    if (m < need) return false;
    Eigen::MatrixXd a(m, nt);
    Eigen::VectorXd bx(m), by(m);
    int r = 0;
    for (int i = 0; i < n; ++i) {
      if (!inlier[i]) continue;
      const double un = (points[i].x_px - options.crpix_x) / kNorm;
      const double vn = (points[i].y_px - options.crpix_y) / kNorm;
      for (int k = 0; k < nt; ++k)
        a(r, k) = std::pow(un, fit.terms[k].first) * std::pow(vn, fit.terms[k].second);
      bx[r] = xi[i];
      by[r] = eta[i];
      ++r;
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
    if (qr.rank() < nt) return false;
    fit.cx = qr.solve(bx);
    fit.cy = qr.solve(by);
    return fit.cx.allFinite() && fit.cy.allFinite();
  };
  // Fit, move the tangent point to the fitted CRVAL, reproject and refit (converges in 2-3).
  auto fit_with_crval = [&]() -> bool {
    for (int iter = 0; iter < 4; ++iter) {
      if (!project_all() || !solve_once()) return false;
      if (std::hypot(fit.cx[0], fit.cy[0]) < 1e-10) break;
      double ra = 0.0, dec = 0.0;
      plane.plane_to_sky(fit.cx[0], fit.cy[0], ra, dec);
      plane = TangentPlane(ra, dec);
    }
    return true;
  };
  auto residuals = [&]() {
    for (int i = 0; i < n; ++i) {
      const double un = (points[i].x_px - options.crpix_x) / kNorm;
      const double vn = (points[i].y_px - options.crpix_y) / kNorm;
      resid[i] = std::hypot(eval(fit, fit.cx, un, vn) - xi[i], eval(fit, fit.cy, un, vn) - eta[i]) *
                 3600.0;
    }
  };

  if (!fit_with_crval())
    return core::fail(
        ErrorCode::kNotConverged,
        fmt::format("TAN fit of {} points is degenerate (collinear or coincident)", n));
  residuals();
  for (int round = 0; options.clip_sigma > 0 && round < options.max_clip_rounds; ++round) {
    std::vector<double> r;
    for (int i = 0; i < n; ++i)
      if (inlier[i]) r.push_back(resid[i]);
    std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
    // Median of a 2-D Gaussian's radial distance is 1.1774 sigma (Rayleigh).
    const double sigma = r[r.size() / 2] / 1.1774;
    const double cut = std::max(options.clip_sigma * sigma, options.min_clip_arcsec);
    std::vector<bool> next(static_cast<std::size_t>(n));
    int kept = 0;
    for (int i = 0; i < n; ++i) {
      next[i] = resid[i] <= cut;
      kept += next[i] ? 1 : 0;
    }
    if (next == inlier || kept < need) break;
    inlier = next;
    if (!fit_with_crval())
      return core::fail(ErrorCode::kNotConverged, "TAN fit became degenerate after clipping");
    residuals();
  }

  TanFit out;
  out.model.plane = plane;
  out.model.crpix_x = options.crpix_x;
  out.model.crpix_y = options.crpix_y;
  out.model.cd = {fit.cx[1] / kNorm, fit.cx[2] / kNorm, fit.cy[1] / kNorm, fit.cy[2] / kNorm};
  out.residual_arcsec = resid;
  out.inlier = inlier;
  double ss = 0.0;
  for (int i = 0; i < n; ++i)
    if (inlier[i]) {
      ++out.n_inliers;
      ss += resid[i] * resid[i];
    }
  out.rms_arcsec = std::sqrt(ss / std::max(1, out.n_inliers));

  if (options.sip_order >= 2) {
    // xi = CD (u + f, v + g): the higher-order terms are CD times the SIP polynomials.
    const Eigen::Matrix2d cd{{out.model.cd[0], out.model.cd[1]},
                             {out.model.cd[2], out.model.cd[3]}};
    const Eigen::Matrix2d cdi = cd.inverse();
    Sip sip;
    sip.order = options.sip_order;
    const auto sz = static_cast<std::size_t>(sip.order + 1);
    sip.a.assign(sz, std::vector<double>(sz, 0.0));
    sip.b = sip.a;
    for (int k = 3; k < nt; ++k) {
      const auto [p, q] = fit.terms[k];
      const double scale = std::pow(kNorm, p + q);
      const Eigen::Vector2d c = cdi * Eigen::Vector2d(fit.cx[k], fit.cy[k]) / scale;
      sip.a[p][q] = c[0];
      sip.b[p][q] = c[1];
    }
    // Inverse AP/BP on a grid over the frame: u = U + AP(U, V) with (U, V) the distorted pixel.
    const auto inv_terms = [&] {
      std::vector<std::pair<int, int>> t;
      for (int d = 1; d <= sip.order; ++d)
        for (int p = d; p >= 0; --p) t.emplace_back(p, d - p);
      return t;
    }();
    constexpr int kGrid = 16;
    Eigen::MatrixXd a(kGrid * kGrid, static_cast<Eigen::Index>(inv_terms.size()));
    Eigen::VectorXd bu(kGrid * kGrid), bv(kGrid * kGrid);
    for (int gy = 0; gy < kGrid; ++gy)
      for (int gx = 0; gx < kGrid; ++gx) {
        const int r = gy * kGrid + gx;
        const double u = (0.5 + gx * (options.width_px - 1.0) / (kGrid - 1)) - options.crpix_x;
        const double v = (0.5 + gy * (options.height_px - 1.0) / (kGrid - 1)) - options.crpix_y;
        double f = 0.0, g = 0.0;
        for (int p = 0; p <= sip.order; ++p)
          for (int q = 0; p + q <= sip.order; ++q) {
            f += sip.a[p][q] * std::pow(u, p) * std::pow(v, q);
            g += sip.b[p][q] * std::pow(u, p) * std::pow(v, q);
          }
        const double U = (u + f) / kNorm, V = (v + g) / kNorm;
        for (std::size_t k = 0; k < inv_terms.size(); ++k)
          a(r, static_cast<Eigen::Index>(k)) =
              std::pow(U, inv_terms[k].first) * std::pow(V, inv_terms[k].second);
        bu[r] = -f / kNorm;
        bv[r] = -g / kNorm;
      }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
    const Eigen::VectorXd cu = qr.solve(bu), cv = qr.solve(bv);
    sip.inverse_order = sip.order;
    sip.ap.assign(sz, std::vector<double>(sz, 0.0));
    sip.bp = sip.ap;
    for (std::size_t k = 0; k < inv_terms.size(); ++k) {
      const auto [p, q] = inv_terms[k];
      const double scale = std::pow(kNorm, p + q - 1);
      sip.ap[p][q] = cu[static_cast<Eigen::Index>(k)] / scale;
      sip.bp[p][q] = cv[static_cast<Eigen::Index>(k)] / scale;
    }
    out.sip = std::move(sip);
  }
  return out;
}

}  // namespace lvmagp::astrometry
