// Test-only synthetic frames from an analytic truth, independent of the code under test:
// pixel-integrated Gaussians (exact, via erf), pixel-integrated Moffats (fine supersampling), and
// seeded Poisson + read noise. Positions here are 0-based array coordinates (pixel centre = i).
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "image/image.hpp"

namespace lvmagp::image::test {

constexpr double kSigmaPerFwhm = 0.42466090014400953;

// Adds flux_adu of a round Gaussian (sigma px) centred at 0-based (x0, y0), integrated exactly
// over each pixel, within radius 8 sigma + 3.
inline void add_gaussian(ImageD& im, double flux_adu, double x0, double y0, double sigma) {
  const int r = int(8 * sigma) + 3;
  const double k = 1.0 / (std::sqrt(2.0) * sigma);
  auto edge = [&](double a, double c) {
    return 0.5 * (std::erf((a + 0.5 - c) * k) - std::erf((a - 0.5 - c) * k));
  };
  for (int j = int(y0) - r; j <= int(y0) + r; ++j) {
    if (j < 0 || j >= im.height()) continue;
    const double ey = edge(j, y0);
    for (int i = int(x0) - r; i <= int(x0) + r; ++i)
      if (i >= 0 && i < im.width()) im.at(i, j) += flux_adu * ey * edge(i, x0);
  }
}

// Adds flux_adu of an elliptical Gaussian (sigma_major/minor, major axis at angle_deg from +x
// towards +y), integrated by 8x8 Gauss-Legendre-free midpoint supersampling (64 points/pixel).
inline void add_elliptical_gaussian(ImageD& im, double flux_adu, double x0, double y0,
                                    double sig_major, double sig_minor, double angle_deg) {
  const int r = int(8 * sig_major) + 3, ss = 8;
  const double t = angle_deg * std::numbers::pi / 180, ct = std::cos(t), st = std::sin(t);
  const double norm = flux_adu / (2 * std::numbers::pi * sig_major * sig_minor) / (ss * ss);
  for (int j = int(y0) - r; j <= int(y0) + r; ++j)
    for (int i = int(x0) - r; i <= int(x0) + r; ++i) {
      if (i < 0 || j < 0 || i >= im.width() || j >= im.height()) continue;
      double s = 0;
      for (int b = 0; b < ss; ++b)
        for (int a = 0; a < ss; ++a) {
          const double dx = i - 0.5 + (a + 0.5) / ss - x0, dy = j - 0.5 + (b + 0.5) / ss - y0;
          const double u = ct * dx + st * dy, v = -st * dx + ct * dy;
          s += std::exp(-0.5 * (u * u / (sig_major * sig_major) + v * v / (sig_minor * sig_minor)));
        }
      im.at(i, j) += norm * s;
    }
}

// Adds flux_adu of a round Moffat (fwhm px, beta), supersampled ss x ss per pixel within radius
// r_px, normalized by the analytic total flux (pi alpha^2 A / (beta - 1)).
inline void add_moffat(ImageD& im, double flux_adu, double x0, double y0, double fwhm, double beta,
                       int ss = 12, double r_px = 0) {
  const double alpha = fwhm / (2 * std::sqrt(std::pow(2.0, 1.0 / beta) - 1));
  const double amp = flux_adu * (beta - 1) / (std::numbers::pi * alpha * alpha);
  const int r = r_px > 0 ? int(r_px) : int(10 * fwhm) + 3;
  for (int j = int(y0) - r; j <= int(y0) + r; ++j)
    for (int i = int(x0) - r; i <= int(x0) + r; ++i) {
      if (i < 0 || j < 0 || i >= im.width() || j >= im.height()) continue;
      double s = 0;
      for (int b = 0; b < ss; ++b)
        for (int a = 0; a < ss; ++a) {
          const double dx = i - 0.5 + (a + 0.5) / ss - x0, dy = j - 0.5 + (b + 0.5) / ss - y0;
          s += std::pow(1 + (dx * dx + dy * dy) / (alpha * alpha), -beta);
        }
      im.at(i, j) += amp * s / (ss * ss);
    }
}

// Poisson (electrons = ADU * gain) plus Gaussian read noise, back to ADU, as float.
inline ImageF add_noise(const ImageD& mean_adu, double gain, double read_noise_e,
                        std::mt19937_64& rng) {
  ImageF out(mean_adu.width(), mean_adu.height());
  std::normal_distribution<double> rn(0.0, read_noise_e);
  for (int j = 0; j < mean_adu.height(); ++j)
    for (int i = 0; i < mean_adu.width(); ++i) {
      const double e = std::max(0.0, mean_adu.at(i, j) * gain);
      std::poisson_distribution<long> pd(e);
      out.at(i, j) = float((double(e > 0 ? pd(rng) : 0) + rn(rng)) / gain);
    }
  return out;
}

inline ImageF to_float_image(const ImageD& im) {
  ImageF out(im.width(), im.height());
  for (std::size_t k = 0; k < im.size(); ++k) out.data()[k] = float(im.data()[k]);
  return out;
}

// Cramer-Rao bound of a round pixel-integrated Gaussian star with free (x, y, flux, sky, sigma):
// Fisher F_kl = sum_i dmu_i/dk dmu_i/dl / var_i, var_i = mu_i/gain + (rn/gain)^2 (ADU^2), mu in
// ADU; derivatives by central differences. Returns sqrt(diag(F^-1)) as (x, y, flux, sky, sigma).
inline Eigen::Matrix<double, 5, 1> gaussian_crb(double flux, double x0, double y0, double sigma,
                                                double sky, double gain, double rn_e, int half) {
  const int n = 2 * half + 1;
  const int cx = int(std::lround(x0)), cy = int(std::lround(y0));
  auto model = [&](const Eigen::Matrix<double, 5, 1>& p, int i, int j) {
    const double k = 1.0 / (std::sqrt(2.0) * p[4]);
    auto e = [&](double a, double c) {
      return 0.5 * (std::erf((a + 0.5 - c) * k) - std::erf((a - 0.5 - c) * k));
    };
    return p[3] + p[2] * e(i, p[0]) * e(j, p[1]);
  };
  Eigen::Matrix<double, 5, 1> p;
  p << x0, y0, flux, sky, sigma;
  Eigen::Matrix<double, 5, 5> f = Eigen::Matrix<double, 5, 5>::Zero();
  for (int j = cy - half; j < cy - half + n; ++j)
    for (int i = cx - half; i < cx - half + n; ++i) {
      Eigen::Matrix<double, 5, 1> g;
      for (int k = 0; k < 5; ++k) {
        auto a = p, b = p;
        const double h = 1e-5 * std::max(1.0, std::abs(p[k]));
        a[k] += h;
        b[k] -= h;
        g[k] = (model(a, i, j) - model(b, i, j)) / (2 * h);
      }
      const double var = model(p, i, j) / gain + std::pow(rn_e / gain, 2);
      f += g * g.transpose() / var;
    }
  return f.inverse().diagonal().cwiseSqrt();
}

}  // namespace lvmagp::image::test

namespace lvmagp::image::test {

struct TruthStar {
  double x0, y0;  // 0-based
  double flux_adu;
  double snr;  // flux / its Cramer-Rao error (round Gaussian of the field's FWHM)
};

// A field of n stars of FWHM fwhm_px (Gaussian) at least min_sep px apart and margin px from
// the edges, SNR log-uniform in [snr_lo, snr_hi]; returns the noiseless mean image.
inline ImageD make_field(int w, int h, int n, double fwhm_px, double sky, double gain, double rn,
                         double snr_lo, double snr_hi, double min_sep, double margin,
                         std::mt19937_64& rng, std::vector<TruthStar>& truth) {
  ImageD im(w, h, sky);
  const double sigma = fwhm_px * kSigmaPerFwhm;
  // flux per unit SNR is nearly linear only at low SNR: tabulate flux(SNR) by bisection.
  // SNR(flux) is monotonic: tabulate it on a log grid once and interpolate log flux.
  std::vector<double> lf, ls;
  for (double l = std::log(10.0); l < std::log(1e9); l += 0.1) {
    const auto c =
        gaussian_crb(std::exp(l), 0, 0, sigma, sky, gain, rn, int(std::ceil(2 * fwhm_px)) + 1);
    lf.push_back(l);
    ls.push_back(std::log(std::exp(l) / c[2]));
  }
  auto flux_for = [&](double snr) {
    const double t = std::log(snr);
    for (std::size_t k = 1; k < ls.size(); ++k)
      if (ls[k] >= t)
        return std::exp(lf[k - 1] + (lf[k] - lf[k - 1]) * (t - ls[k - 1]) / (ls[k] - ls[k - 1]));
    return std::exp(lf.back());
  };
  std::uniform_real_distribution<double> ux(margin, w - 1 - margin), uy(margin, h - 1 - margin);
  std::uniform_real_distribution<double> ul(std::log(snr_lo), std::log(snr_hi));
  int tries = 0;
  while (int(truth.size()) < n && tries++ < 100000) {
    const double x = ux(rng), y = uy(rng);
    bool ok = true;
    for (const auto& t : truth) ok &= std::hypot(t.x0 - x, t.y0 - y) >= min_sep;
    if (!ok) continue;
    const double snr = std::exp(ul(rng));
    const double f = flux_for(snr);
    truth.push_back({x, y, f, snr});
    add_gaussian(im, f, x, y, sigma);
  }
  return im;
}

}  // namespace lvmagp::image::test
