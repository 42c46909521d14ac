#include "sim/psf.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

namespace lvmagp::sim {

namespace {

constexpr double kPi = std::numbers::pi;
// Light left outside the table: the Moffat enclosed-energy deficit at radius_px().
constexpr double kTableLightLoss = 1e-4;
// A star's stamp reaches out to where its seeing profile falls below this, e-/px, and at least
// to where the seeing holds all but kStampMinLightLoss of its light (so that truncating a faint
// star's stamp, which is asymmetric about the star, biases its centroid by < 1e-3 px).
constexpr double kStampFloorE = 1e-3;
constexpr double kStampMinLightLoss = 1e-3;
// Largest table half-width, px (a ~30 DT defocus at f/11.4); beyond it build() fails.
constexpr int kMaxRadiusPx = 300;

// The seeing: a Moffat profile normalised to unit integral over the plane.
struct Moffat {
  double alpha = 1.0;
  double beta = 3.0;
  double norm = 0.0;  // (beta - 1) / (pi alpha^2)

  Moffat(double fwhm, double b)
      : alpha(fwhm / (2.0 * std::sqrt(std::pow(2.0, 1.0 / b) - 1.0))),
        beta(b),
        norm((b - 1.0) / (kPi * alpha * alpha)) {}

  double operator()(double r) const {
    const double q = 1.0 + (r * r) / (alpha * alpha);
    if (beta == 3.0) return norm / (q * q * q);
    return norm * std::pow(q, -beta);
  }
  // Fraction of the light within radius r.
  double enclosed(double r) const {
    return 1.0 - std::pow(1.0 + (r * r) / (alpha * alpha), 1.0 - beta);
  }
  // Radius holding all but `loss` of the light.
  double radius_for_loss(double loss) const {
    return alpha * std::sqrt(std::pow(loss, 1.0 / (1.0 - beta)) - 1.0);
  }
};

// Integral of the seeing profile centred at distance r from the centre of a uniform disc of
// radius c, over that disc (unnormalised disc: the result is a fraction of the star's light).
// Integrated over circles of radius s around the point: each contributes M(s) s theta(s) ds, where
// theta is the angle of that circle inside the disc, 2 acos((r^2 + s^2 - c^2) / (2 r s)).
double seeing_over_disc(const Moffat& m, double r, double c) {
  if (c <= 0.0) return 0.0;
  if (r < 1e-9) return m.enclosed(c);
  const double inner = r < c ? m.enclosed(c - r) : 0.0;  // circles wholly inside: theta = 2 pi
  const double s0 = std::fabs(r - c);
  // Beyond 25 alpha the seeing profile is < 4e-9 of its peak: circles further out add nothing.
  const double s1 = std::min(r + c, 25.0 * m.alpha);
  if (s1 <= s0) return inner;
  // s = s0 + (s1 - s0)(1 - cos t) / 2 clusters points at both ends, where theta has a square-root
  // edge and, at s0, the seeing core usually sits.
  const int n = std::clamp(static_cast<int>(std::ceil(16.0 * (s1 - s0) / m.alpha)), 64, 512);
  const double half = 0.5 * (s1 - s0);
  double sum = 0.0;
  for (int k = 1; k < n; ++k) {
    const double t = kPi * k / n;
    const double s = s0 + half * (1.0 - std::cos(t));
    const double arg = std::clamp((r * r + s * s - c * c) / (2.0 * r * s), -1.0, 1.0);
    sum += m(s) * s * 2.0 * std::acos(arg) * half * std::sin(t);
  }
  return inner + sum * kPi / n;
}

}  // namespace

core::Status validate(const PsfOptions& o) {
  auto bad = [](const char* field, double value, const char* rule) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("psf {} = {} is invalid: {}", field, value, rule));
  };
  if (!(std::isfinite(o.fwhm_px) && o.fwhm_px > 0.0))
    return bad("fwhm_px", o.fwhm_px, "must be > 0");
  if (!(std::isfinite(o.moffat_beta) && o.moffat_beta > 1.0 && o.moffat_beta <= 20.0))
    return bad("moffat_beta", o.moffat_beta, "must be in (1, 20]");
  if (!(std::isfinite(o.defocus_diameter_px) && o.defocus_diameter_px >= 0.0))
    return bad("defocus_diameter_px", o.defocus_diameter_px, "must be >= 0");
  if (!(o.obstruction >= 0.0 && o.obstruction < 1.0))
    return bad("obstruction", o.obstruction, "must be in [0, 1)");
  return core::ok();
}

core::Result<PixelPsf> PixelPsf::build(const PsfOptions& options) {
  if (auto status = validate(options); !status) return tl::unexpected(status.error());
  const Moffat seeing(options.fwhm_px, options.moffat_beta);
  const double a = 0.5 * options.defocus_diameter_px;  // outer radius of the pupil image
  const double b = a * options.obstruction;            // inner radius (the hole)
  const double seeing_radius = seeing.radius_for_loss(kTableLightLoss);
  const double radius = std::ceil(seeing_radius + a) + 2.0;
  if (!(radius <= kMaxRadiusPx)) {
    return core::fail(core::ErrorCode::kOutOfRange,
                      fmt::format("psf of FWHM {:.3g} px, beta {:.3g} and defocus disc {:.3g} px "
                                  "needs a {:.0f} px stamp radius, more than the {} px supported",
                                  options.fwhm_px, options.moffat_beta, options.defocus_diameter_px,
                                  radius, kMaxRadiusPx));
  }

  PixelPsf psf;
  psf.options_ = options;
  psf.alpha_px_ = seeing.alpha;
  psf.min_stamp_seeing_radius_px_ = seeing.radius_for_loss(kStampMinLightLoss);
  psf.radius_px_ = static_cast<int>(radius);
  // About 16 grid points per FWHM, even, 4..32 per pixel.
  psf.oversampling_ = std::clamp(2 * static_cast<int>(std::ceil(8.0 / options.fwhm_px)), 4, 32);
  const int S = psf.oversampling_;
  const int R = psf.radius_px_;
  const double h = 1.0 / S;

  // 1. The continuous profile K(r) = seeing (x) uniform annulus, tabulated radially.
  psf.radial_step_px_ = 0.5 * h;
  const double r_max = (R + 1.0) * std::numbers::sqrt2 + 1.0;
  const int n_radial = static_cast<int>(std::ceil(r_max / psf.radial_step_px_)) + 2;
  psf.radial_.resize(static_cast<std::size_t>(n_radial));
  const bool defocused = a > 0.02;  // below ~1/50 px the disc changes nothing measurable
  const double annulus_area = kPi * (a * a - b * b);
  for (int j = 0; j < n_radial; ++j) {
    const double r = j * psf.radial_step_px_;
    double k = 0.0;
    if (!defocused) {
      k = seeing(r);
    } else {
      k = (seeing_over_disc(seeing, r, a) - seeing_over_disc(seeing, r, b)) / annulus_area;
    }
    psf.radial_[static_cast<std::size_t>(j)] = k;
  }

  // 2. K on the square grid of step h over [-(R + 1/2), R + 1/2].
  const int n_k = 2 * R * S + S + 1;
  const int c_k = (n_k - 1) / 2;
  std::vector<double> k_grid(static_cast<std::size_t>(n_k) * n_k);
  for (int iy = 0; iy < n_k; ++iy) {
    const double y = (iy - c_k) * h;
    for (int ix = 0; ix < n_k; ++ix) {
      const double x = (ix - c_k) * h;
      k_grid[static_cast<std::size_t>(iy) * n_k + ix] = psf.profile(std::sqrt(x * x + y * y));
    }
  }

  // 3. Integrate over the 1x1 px box around each point, separably, by Simpson's rule over the S
  // intervals of a pixel (S is even): P(u, v) = integral of K over [u -+ 1/2] x [v -+ 1/2].
  std::vector<double> simpson(static_cast<std::size_t>(S) + 1);
  for (int j = 0; j <= S; ++j)
    simpson[j] = h / 3.0 * (j == 0 || j == S ? 1.0 : (j % 2 ? 4.0 : 2.0));
  const int n_p = 2 * R * S + 1;
  psf.size_ = n_p;
  std::vector<double> along_x(static_cast<std::size_t>(n_k) * n_p);
  for (int iy = 0; iy < n_k; ++iy) {
    const double* row = &k_grid[static_cast<std::size_t>(iy) * n_k];
    for (int ix = 0; ix < n_p; ++ix) {
      double sum = 0.0;
      for (int j = 0; j <= S; ++j) sum += simpson[j] * row[ix + j];
      along_x[static_cast<std::size_t>(iy) * n_p + ix] = sum;
    }
  }
  psf.table_.assign(static_cast<std::size_t>(n_p) * n_p, 0.0f);
  for (int iy = 0; iy < n_p; ++iy) {
    float* out = &psf.table_[static_cast<std::size_t>(iy) * n_p];
    for (int j = 0; j <= S; ++j) {
      const double w = simpson[j];
      const double* in = &along_x[static_cast<std::size_t>(iy + j) * n_p];
      for (int ix = 0; ix < n_p; ++ix) out[ix] += static_cast<float>(w * in[ix]);
    }
  }

  // 4. Normalise so that the pixels of a star centred on a pixel hold exactly its light: the
  // < 1e-4 beyond the table (and the quadrature error) is folded back in.
  double lattice_sum = 0.0;
  for (int iy = 0; iy < n_p; iy += S)
    for (int ix = 0; ix < n_p; ix += S)
      lattice_sum += psf.table_[static_cast<std::size_t>(iy) * n_p + ix];
  const float scale = static_cast<float>(1.0 / lattice_sum);
  for (float& v : psf.table_) v *= scale;
  return psf;
}

double PixelPsf::profile(double r_px) const {
  const double t = r_px / radial_step_px_;
  const auto j = static_cast<std::size_t>(t);
  if (j + 1 >= radial_.size()) return 0.0;
  const double f = t - static_cast<double>(j);
  return (1.0 - f) * radial_[j] + f * radial_[j + 1];
}

double PixelPsf::pixel_fraction(double du, double dv) const {
  const int S = oversampling_;
  const double tx = du * S + radius_px_ * S;
  const double ty = dv * S + radius_px_ * S;
  if (!(tx >= 0.0 && ty >= 0.0 && tx < size_ - 1 && ty < size_ - 1)) return 0.0;
  const auto ix = static_cast<std::size_t>(tx);
  const auto iy = static_cast<std::size_t>(ty);
  const double fx = tx - static_cast<double>(ix);
  const double fy = ty - static_cast<double>(iy);
  const std::size_t n = static_cast<std::size_t>(size_);
  const float* r0 = &table_[iy * n];
  const float* r1 = r0 + n;
  return (1.0 - fy) * ((1.0 - fx) * r0[ix] + fx * r0[ix + 1]) +
         fy * ((1.0 - fx) * r1[ix] + fx * r1[ix + 1]);
}

int PixelPsf::stamp_radius_px(double flux_e) const {
  const double beta = options_.moffat_beta;
  const double peak = flux_e * (beta - 1.0) / (std::numbers::pi * alpha_px_ * alpha_px_);
  double r = 0.0;
  if (peak > kStampFloorE) {
    const double q = std::pow(peak / kStampFloorE, 1.0 / beta);
    r = alpha_px_ * std::sqrt(std::max(q - 1.0, 0.0));
  }
  r = std::max(r, min_stamp_seeing_radius_px_) + 0.5 * options_.defocus_diameter_px + 1.0;
  return std::clamp(static_cast<int>(std::ceil(r)), 1, radius_px_ - 1);
}

PixelPsf::Stamp PixelPsf::stamp(double x, double y, double flux_e) const {
  Stamp st;
  // Non-finite or absurd positions (|x| > 1e8 px) and no light: an empty stamp.
  if (!(flux_e > 0.0) || !(std::fabs(x) < 1e8) || !(std::fabs(y) < 1e8)) return st;
  const int rs = stamp_radius_px(flux_e);
  const int cx = static_cast<int>(std::floor(x + 0.5)), cy = static_cast<int>(std::floor(y + 0.5));
  st.x0 = cx - rs;
  st.y0 = cy - rs;
  st.size = 2 * rs + 1;
  st.values.resize(static_cast<std::size_t>(st.size) * st.size);
  const int S = oversampling_;
  const int RS = radius_px_ * S;
  // Table coordinates of the stamp's first pixel; every later pixel is S grid steps further, so
  // the interpolation weights fx, fy are the same for the whole stamp.
  const double tx0 = (st.x0 - x) * S + RS;
  const double ty0 = (st.y0 - y) * S + RS;
  const int ix0 = static_cast<int>(std::floor(tx0));
  const int iy0 = static_cast<int>(std::floor(ty0));
  const float fx = static_cast<float>(tx0 - ix0), fy = static_cast<float>(ty0 - iy0);
  const float flux = static_cast<float>(flux_e);
  const float w00 = flux * (1 - fx) * (1 - fy), w10 = flux * fx * (1 - fy);
  const float w01 = flux * (1 - fx) * fy, w11 = flux * fx * fy;
  const std::size_t n = static_cast<std::size_t>(size_);
  for (int j = 0; j < st.size; ++j) {
    const float* r0 = &table_[static_cast<std::size_t>(iy0 + j * S) * n + ix0];
    const float* r1 = r0 + n;
    float* out = &st.values[static_cast<std::size_t>(j) * st.size];
    for (int i = 0; i < st.size; ++i) {
      const std::size_t t = static_cast<std::size_t>(i * S);
      out[i] = w00 * r0[t] + w10 * r0[t + 1] + w01 * r1[t] + w11 * r1[t + 1];
    }
  }
  return st;
}

void PixelPsf::add_star(image::ImageF& image, double x, double y, double flux_e) const {
  const Stamp st = stamp(x, y, flux_e);
  const int px_lo = std::max(st.x0, 0), px_hi = std::min(st.x0 + st.size, image.width());
  const int py_lo = std::max(st.y0, 0), py_hi = std::min(st.y0 + st.size, image.height());
  for (int py = py_lo; py < py_hi; ++py) {
    const float* in = &st.values[static_cast<std::size_t>(py - st.y0) * st.size];
    float* out = image.row(py).data();
    for (int px = px_lo; px < px_hi; ++px) out[px] += in[px - st.x0];
  }
}

}  // namespace lvmagp::sim
