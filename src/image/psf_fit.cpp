#include "image/psf_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>
#include <Eigen/Dense>

namespace lvmagp::image {

namespace {

using core::ErrorCode;
using core::fail;
constexpr double kFwhmPerSigma = 2.3548200450309493;  // 2 sqrt(2 ln 2)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kGl = 0.28867513459481287;  // 1 / (2 sqrt 3): 2-point Gauss-Legendre in a pixel
constexpr double kBoxVar = 1.0 / 12.0;       // variance of a unit pixel box

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;
template <int N>
using Mat = Eigen::Matrix<double, N, N>;

// Parameters: x0, y0 (cutout-local, 0-based), A, B, then P = [[a, b], [b, c]], Moffat: beta.
// Each model gives eval() at one pixel and grid(): the model and its gradient at every pixel of
// a width x height box, as f(k, model, gradient) with k = j * width + i.
struct GaussianModel {
  static constexpr int N = 7;
  static constexpr bool kTrialGradient = true;
  static double eval(const Vec<N>& p, double x, double y, Vec<N>* g) {
    const double dx = x - p[0], dy = y - p[1];
    const double q = p[4] * dx * dx + 2 * p[5] * dx * dy + p[6] * dy * dy;
    const double e = std::exp(-0.5 * q), ae = p[2] * e;
    if (g) gradient(p, dx, dy, e, *g);
    return p[3] + ae;
  }
  static void gradient(const Vec<N>& p, double dx, double dy, double e, Vec<N>& g) {
    const double ae = p[2] * e;
    g << ae * (p[4] * dx + p[5] * dy), ae * (p[5] * dx + p[6] * dy), e, 1.0, -0.5 * ae * dx * dx,
        -ae * dx * dy, -0.5 * ae * dy * dy;
  }
  // exp(-q/2) along a row is a product recurrence (q is quadratic in dx: consecutive ratios
  // shrink by exp(-a)), three exp per row instead of one per pixel; it runs outward from the
  // pixel nearest the row's maximum, so an underflow only reaches values that are smaller still.
  // Relative error ~1e-15 (a product of at most width factors).
  template <bool kGrad, class F>
  static void grid(const Vec<N>& p, int width, int height, F&& f) {
    const double a = p[4], b = p[5], c = p[6];
    const double decay = std::exp(-a);
    Vec<N> g;
    double stack[64];
    std::vector<double> heap(width > 64 ? width : 0);
    double* e = width > 64 ? heap.data() : stack;
    for (int j = 0; j < height; ++j) {
      const double dy = j - p[1];
      const double peak = a > 0 ? p[0] - b * dy / a : p[0];
      const int ic =
          std::clamp(int(std::lround(std::clamp(peak, -1.0, double(width)))), 0, width - 1);
      auto q = [&](double dx) { return a * dx * dx + 2 * b * dx * dy + c * dy * dy; };
      const double dxc = ic - p[0];
      e[ic] = std::exp(-0.5 * q(dxc));
      double r = std::exp(-0.5 * (a * (2 * dxc + 1) + 2 * b * dy));  // e[i + 1] / e[i] at ic
      for (int i = ic + 1; i < width; ++i, r *= decay) e[i] = e[i - 1] * r;
      r = std::exp(-0.5 * (a * (1 - 2 * dxc) - 2 * b * dy));  // e[i - 1] / e[i] at ic
      for (int i = ic - 1; i >= 0; --i, r *= decay) e[i] = e[i + 1] * r;
      for (int i = 0; i < width; ++i) {
        if constexpr (kGrad) gradient(p, i - p[0], dy, e[i], g);
        f(j * width + i, p[3] + p[2] * e[i], g);
      }
    }
  }
};

// Moffat as (1 + eta q')^(-1/eta), eta = 1/beta, q' = dx^T P' dx: P' = beta P stays finite as
// beta -> infinity (the Gaussian exp(-q') is the eta -> 0 limit), so a Gaussian-like star fits in
// a few iterations instead of crawling along the (beta, P) valley.
struct MoffatModel {
  static constexpr int N = 8;
  static constexpr bool kTrialGradient = true;
  static double eval(const Vec<N>& p, double x, double y, Vec<N>* g) {
    double m = 0.0;
    if (g) g->setZero();
    const double eta = p[7], inv_eta = 1.0 / eta;
    for (int sj = 0; sj < 2; ++sj)
      for (int si = 0; si < 2; ++si) {
        const double dx = x + (si ? kGl : -kGl) - p[0], dy = y + (sj ? kGl : -kGl) - p[1];
        const double q = p[4] * dx * dx + 2 * p[5] * dx * dy + p[6] * dy * dy;
        const double u = 1.0 + eta * q;
        const double lu = std::log(u);
        const double f = std::exp(-lu * inv_eta);  // u^(-1/eta)
        m += f;
        if (g) {
          const double h = p[2] * f / u;  // -d(A f)/dq'
          (*g)[0] += 2 * h * (p[4] * dx + p[5] * dy);
          (*g)[1] += 2 * h * (p[5] * dx + p[6] * dy);
          (*g)[2] += f;
          (*g)[4] -= h * dx * dx;
          (*g)[5] -= 2 * h * dx * dy;
          (*g)[6] -= h * dy * dy;
          (*g)[7] += p[2] * f * (lu * inv_eta * inv_eta - q * inv_eta / u);
        }
      }
    if (g) {
      *g *= 0.25;
      (*g)[3] = 1.0;
    }
    return p[3] + p[2] * 0.25 * m;
  }
  template <bool kGrad, class F>
  static void grid(const Vec<N>& p, int width, int height, F&& f) {
    Vec<N> g;
    for (int j = 0; j < height; ++j)
      for (int i = 0; i < width; ++i) {
        const double m = eval(p, i, j, kGrad ? &g : nullptr);
        f(j * width + i, m, g);
      }
  }
};

// Moffat alpha for a FWHM at this beta.
double moffat_alpha(double fwhm, double beta) {
  return fwhm / (2.0 * std::sqrt(std::pow(2.0, 1.0 / beta) - 1.0));
}

struct Shape {
  double major = 0, minor = 0, angle_deg = 0, flux = 0;
  bool at_bound = false;
};

// Principal FWHMs, angle and flux of a parameter vector (Gaussian: from Sigma = P^-1 - I/12).
template <class M>
Shape shape_of(const Vec<M::N>& p) {
  Eigen::Matrix2d pm;
  pm << p[4], p[5], p[5], p[6];
  const double det = pm.determinant();
  Eigen::Matrix2d s = pm.inverse();
  Shape out;
  if constexpr (M::N == 7) {
    s -= kBoxVar * Eigen::Matrix2d::Identity();
    out.flux = 2 * std::numbers::pi * p[2] / std::sqrt(det);
  } else {
    // P = eta P': alpha^2 = eigenvalues of P'^-1 / eta; flux = pi A / ((beta - 1) sqrt(det P)).
    s /= p[7];
    out.flux = std::numbers::pi * p[2] / ((1.0 - p[7]) * std::sqrt(det));
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(s);
  const double l0 = std::max(es.eigenvalues()[0], 0.0), l1 = std::max(es.eigenvalues()[1], 0.0);
  const double scale = M::N == 7 ? kFwhmPerSigma : 2.0 * std::sqrt(std::pow(2.0, p[7]) - 1.0);
  out.major = scale * std::sqrt(l1);
  out.minor = scale * std::sqrt(l0);
  const Eigen::Vector2d v = es.eigenvectors().col(1);
  double ang = std::atan2(v[1], v[0]) * 180.0 / std::numbers::pi;
  if (ang <= -90.0) ang += 180.0;
  if (ang > 90.0) ang -= 180.0;
  out.angle_deg = ang;
  return out;
}

// Keeps p inside the bounds: centre in the box, A > 0, beta and principal widths in range.
template <class M>
bool project(Vec<M::N>& p, const Cutout& c, const PsfFitOptions& o, bool* at_bound) {
  if (!p.allFinite()) return false;
  p[0] = std::clamp(p[0], -0.5, c.width - 0.5);
  p[1] = std::clamp(p[1], -0.5, c.height - 0.5);
  p[2] = std::max(p[2], 1e-12);
  double beta = 0.0;
  if constexpr (M::N == 8) {
    const double eta_lo = 1.0 / o.max_beta, eta_hi = 1.0 / o.min_beta;
    if (p[7] <= eta_lo || p[7] >= eta_hi) *at_bound = true;
    p[7] = std::clamp(p[7], eta_lo, eta_hi);
    beta = 1.0 / p[7];
  }
  Eigen::Matrix2d pm;
  pm << p[4], p[5], p[5], p[6];
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(pm);
  // Bounds on the eigenvalues of P^-1 (Gaussian: sigma^2 + 1/12; Moffat: alpha^2).
  double lo, hi;
  if constexpr (M::N == 7) {
    lo = std::pow(o.min_fwhm_px / kFwhmPerSigma, 2) + kBoxVar;
    hi = std::pow(o.max_fwhm_px / kFwhmPerSigma, 2) + kBoxVar;
  } else {
    // eigenvalues of P'^-1 = alpha^2 / beta
    lo = std::pow(moffat_alpha(o.min_fwhm_px, beta), 2) / beta;
    hi = std::pow(moffat_alpha(o.max_fwhm_px, beta), 2) / beta;
  }
  Eigen::Vector2d ev = es.eigenvalues();  // of P
  bool clipped = false;
  for (int k = 0; k < 2; ++k) {
    double inv = ev[k] > 0 ? 1.0 / ev[k] : hi;
    if (inv < lo * 1.0001 || inv > hi * 0.9999) clipped = true;
    inv = std::clamp(inv, lo, hi);
    ev[k] = 1.0 / inv;
  }
  if (clipped) {
    *at_bound = true;
    const Eigen::Matrix2d q = es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
    p[4] = q(0, 0);
    p[5] = 0.5 * (q(0, 1) + q(1, 0));
    p[6] = q(1, 1);
  }
  return p.allFinite();
}

template <class M>
struct Lm {
  const Cutout& c;
  // sqrt of the weight per cutout pixel, 0 for an excluded (masked) one: the normal equations
  // sum over the whole box, excluded pixels adding nothing.
  std::vector<double> sqrt_w;
  // Scratch: the weighted Jacobian, one row per parameter (contiguous: J^T J is N(N+1)/2
  // vectorised dot products), and the weighted residuals.
  mutable Eigen::Matrix<double, M::N, Eigen::Dynamic, Eigen::RowMajor> jac;
  mutable Eigen::VectorXd res;

  Lm(const Cutout& cutout, const std::vector<double>& w)
      : c(cutout),
        sqrt_w(w.size()),
        jac(M::N, Eigen::Index(w.size())),
        res(Eigen::Index(w.size())) {
    for (std::size_t k = 0; k < w.size(); ++k) sqrt_w[k] = w[k] > 0.0 ? std::sqrt(w[k]) : 0.0;
  }

  // chi2 and optionally the normal equations at p.
  double accumulate(const Vec<M::N>& p, Mat<M::N>* jtj, Vec<M::N>* jtr) const {
    if (!jtj) {
      double chi2 = 0.0;
      M::template grid<false>(p, c.width, c.height, [&](int k, double m, const Vec<M::N>&) {
        const double r = sqrt_w[k] * (c.data[k] - m);
        chi2 += r * r;
      });
      return chi2;
    }
    M::template grid<true>(p, c.width, c.height, [&](int k, double m, const Vec<M::N>& g) {
      const double s = sqrt_w[k];
      res[k] = s * (c.data[k] - m);
      jac.col(k) = s * g;
    });
    for (int a = 0; a < M::N; ++a) {
      for (int b = 0; b <= a; ++b) (*jtj)(a, b) = (*jtj)(b, a) = jac.row(a).dot(jac.row(b));
      (*jtr)[a] = jac.row(a).dot(res);
    }
    return res.squaredNorm();
  }

  // One pass of bounded Levenberg-Marquardt from p; returns iterations (< 0: failure).
  int run(Vec<M::N>& p, const PsfFitOptions& o, double* chi2_out, bool* converged,
          bool* at_bound) const {
    Mat<M::N> jtj;
    Vec<M::N> jtr;
    double chi2 = accumulate(p, &jtj, &jtr);
    if (!std::isfinite(chi2)) return -1;
    double lambda = 1e-3;
    *converged = false;
    int it = 0;
    for (; it < o.max_iterations; ++it) {
      bool improved = false;
      while (lambda < 1e12) {
        Mat<M::N> a = jtj;
        Vec<M::N> rhs = jtr;
        for (int k = 0; k < M::N; ++k) a(k, k) += lambda * std::max(jtj(k, k), 1e-12);
        if constexpr (M::N == 8) {
          // Active set: beta on a bound with the gradient pushing outward stays fixed.
          const bool out_hi = p[7] >= 1.0 / o.min_beta && jtr[7] > 0,
                     out_lo = p[7] <= 1.0 / o.max_beta && jtr[7] < 0;
          if (out_hi || out_lo) {
            a.row(7).setZero();
            a.col(7).setZero();
            a(7, 7) = 1.0;
            rhs[7] = 0.0;
          }
        }
        const Vec<M::N> step = a.ldlt().solve(rhs);
        Vec<M::N> pn = p + step;
        bool bound = false;
        if (!step.allFinite() || !project<M>(pn, c, o, &bound)) {
          lambda *= 10;
          continue;
        }
        // With M::kTrialGradient the trial point's normal equations come with its chi2 (most
        // steps are accepted, and the model's exp/log dominate either evaluation).
        Mat<M::N> jtjn;
        Vec<M::N> jtrn;
        const double chi2n =
            M::kTrialGradient ? accumulate(pn, &jtjn, &jtrn) : accumulate(pn, nullptr, nullptr);
        if (std::isfinite(chi2n) && chi2n <= chi2) {
          const double change = chi2 - chi2n;
          p = pn;
          *at_bound = bound;
          lambda = std::max(lambda * 0.1, 1e-9);
          if constexpr (M::kTrialGradient) {
            jtj = jtjn;
            jtr = jtrn;
            chi2 = chi2n;
          } else {
            chi2 = accumulate(p, &jtj, &jtr);
          }
          improved = true;
          // Converged: chi2 no longer moves, or the step is negligible against the parameters.
          const double rel_step =
              (step.cwiseAbs().array() / (p.cwiseAbs().array() + 1e-3)).maxCoeff();
          if (change <= o.tolerance * std::max(chi2, 1e-300) || rel_step < 1e-7) *converged = true;
          break;
        }
        lambda *= 10;
      }
      if (!improved) *converged = true;  // no downhill step left: at the minimum
      if (*converged) break;
    }
    *chi2_out = chi2;
    return it + 1;
  }
};

template <class M>
PsfFit fit_model(const Cutout& c, const PsfStart& start, const PsfFitOptions& o) {
  PsfFit out;
  out.model = M::N == 7 ? PsfModel::kGaussian : PsfModel::kMoffat;
  const double gain = o.gain_e_per_adu;
  const double var_floor = std::pow(o.read_noise_e / gain, 2);
  const double var_bkg = std::max(c.rms_adu * c.rms_adu, var_floor);
  int n = 0;
  for (unsigned char g : c.good) n += g ? 1 : 0;
  out.n_pixels = n;
  if (n < M::N + 3) {
    out.message = fmt::format("{} usable pixels, need {}", n, M::N + 3);
    return out;
  }
  // Start values.
  Vec<M::N> p;
  p.setZero();
  p[0] = from_fits(start.x_px) - c.x0;
  p[1] = from_fits(start.y_px) - c.y0;
  const double b0 = c.background_adu;
  double peak = -std::numeric_limits<double>::infinity();
  const int ci = std::clamp(int(std::lround(p[0])), 0, c.width - 1);
  const int cj = std::clamp(int(std::lround(p[1])), 0, c.height - 1);
  for (int j = std::max(0, cj - 1); j <= std::min(c.height - 1, cj + 1); ++j)
    for (int i = std::max(0, ci - 1); i <= std::min(c.width - 1, ci + 1); ++i)
      if (c.good[j * c.width + i]) peak = std::max(peak, c.data[j * c.width + i]);
  const bool given_amp = std::isfinite(start.amplitude_adu) && start.amplitude_adu > 0;
  p[2] = given_amp ? start.amplitude_adu : std::max(peak - b0, std::sqrt(var_bkg));
  if (std::isfinite(start.background_adu))
    p[3] = start.background_adu;
  else
    p[3] = b0;
  const double fwhm0 = std::clamp(start.fwhm_px, o.min_fwhm_px * 1.01, o.max_fwhm_px * 0.99);
  if constexpr (M::N == 7) {
    const double s2 = std::pow(fwhm0 / kFwhmPerSigma, 2) + kBoxVar;
    p[4] = p[6] = 1.0 / s2;
  } else {
    const double beta0 = std::clamp(start.beta, o.min_beta * 1.01, o.max_beta * 0.99);
    p[7] = 1.0 / beta0;
    p[4] = p[6] = beta0 / std::pow(moffat_alpha(fwhm0, beta0), 2);
    if (!given_amp) p[2] *= 1.1;  // the 2x2 average of a Moffat peak is below its centre value
  }
  // Pass 1: variance from the data; pass 2: from the pass-1 model.
  std::vector<double> w(c.data.size(), 0.0);
  for (std::size_t k = 0; k < w.size(); ++k)
    if (c.good[k]) w[k] = 1.0 / (var_bkg + std::max(c.data[k] - b0, 0.0) / gain);
  bool converged = false, at_bound = false;
  double chi2 = 0.0;
  int iters = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const Lm<M> lm{c, w};
    const int it = lm.run(p, o, &chi2, &converged, &at_bound);
    if (it < 0) {
      out.message = "non-finite model at the start";
      return out;
    }
    iters += it;
    if (pass == 0)
      for (int j = 0; j < c.height; ++j)
        for (int i = 0; i < c.width; ++i) {
          const int k = j * c.width + i;
          if (!c.good[k]) continue;
          const double m = M::eval(p, i, j, nullptr);
          w[k] = 1.0 / (var_bkg + std::max(m - p[3], 0.0) / gain);
        }
  }
  // Covariance at the solution.
  const Lm<M> lm{c, w};
  Mat<M::N> jtj;
  Vec<M::N> jtr;
  chi2 = lm.accumulate(p, &jtj, &jtr);
  Eigen::FullPivLU<Mat<M::N>> lu(jtj);
  Mat<M::N> cov;
  cov.setConstant(kNaN);
  if (lu.isInvertible()) cov = lu.inverse();
  const Shape sh = shape_of<M>(p);
  // Derived-quantity errors by numerical propagation through shape_of.
  auto derived = [&](const Vec<M::N>& q) {
    const Shape s = shape_of<M>(q);
    return Eigen::Vector2d(std::sqrt(s.major * s.minor), s.flux);
  };
  Eigen::Matrix<double, 2, M::N> jd;
  for (int k = 0; k < M::N; ++k) {
    Vec<M::N> q1 = p, q2 = p;
    const double h = 1e-6 * std::max(std::abs(p[k]), 1e-3);
    q1[k] += h;
    q2[k] -= h;
    jd.col(k) = (derived(q1) - derived(q2)) / (2 * h);
  }
  const Eigen::Matrix2d dcov = jd * cov * jd.transpose();
  out.x_px = to_fits(c.x0 + p[0]);
  out.y_px = to_fits(c.y0 + p[1]);
  out.x_err_px = std::sqrt(cov(0, 0));
  out.y_err_px = std::sqrt(cov(1, 1));
  out.amplitude_adu = p[2];
  out.amplitude_err_adu = std::sqrt(cov(2, 2));
  out.background_adu = p[3];
  out.background_err_adu = std::sqrt(cov(3, 3));
  out.fwhm_major_px = sh.major;
  out.fwhm_minor_px = sh.minor;
  out.fwhm_px = std::sqrt(sh.major * sh.minor);
  out.fwhm_err_px = std::sqrt(dcov(0, 0));
  out.angle_deg = sh.angle_deg;
  out.flux_adu = sh.flux;
  out.flux_err_adu = std::sqrt(dcov(1, 1));
  if constexpr (M::N == 8) {
    out.beta = 1.0 / p[7];
    out.beta_err = std::sqrt(cov(7, 7)) / (p[7] * p[7]);
  }
  out.chi2 = chi2;
  out.iterations = iters;
  // Diverged: the centre moved beyond the inner half of the box or more than 2 FWHM.
  const double moved = std::hypot(out.x_px - start.x_px, out.y_px - start.y_px);
  const bool inner = p[0] > 0.25 * c.width - 0.5 && p[0] < 0.75 * c.width - 0.5 &&
                     p[1] > 0.25 * c.height - 0.5 && p[1] < 0.75 * c.height - 0.5;
  if (!std::isfinite(chi2) || !p.allFinite()) {
    out.status = FitStatus::kFailed;
    out.message = "non-finite solution";
  } else if (!inner || moved > std::max(2.0, 2.0 * fwhm0)) {
    out.status = FitStatus::kDiverged;
    out.message = fmt::format("centre moved {:.2f} px from the start", moved);
  } else if (p[2] <= 1e-9) {
    out.status = FitStatus::kAtBound;
    out.message = "amplitude at zero: no star";
  } else if (at_bound) {
    out.status = FitStatus::kAtBound;
    out.message = "FWHM or beta on its bound";
  } else if (!converged) {
    out.status = FitStatus::kMaxIterations;
    out.message = fmt::format("no convergence in {} iterations", o.max_iterations);
  } else {
    out.status = FitStatus::kConverged;
  }
  return out;
}

}  // namespace

std::string_view to_string(PsfModel model) {
  return model == PsfModel::kMoffat ? "moffat" : "gaussian";
}

std::string_view to_string(FitStatus s) {
  switch (s) {
    case FitStatus::kConverged:
      return "converged";
    case FitStatus::kMaxIterations:
      return "max_iterations";
    case FitStatus::kAtBound:
      return "at_bound";
    case FitStatus::kDiverged:
      return "diverged";
    default:
      return "failed";
  }
}

core::Status PsfFitOptions::validate() const {
  auto bad = [](std::string what) { return fail(ErrorCode::kInvalidArgument, std::move(what)); };
  if (!(gain_e_per_adu > 0))
    return bad(fmt::format("PsfFitOptions.gain_e_per_adu = {} must be > 0", gain_e_per_adu));
  if (!(read_noise_e > 0))
    return bad(fmt::format("PsfFitOptions.read_noise_e = {} must be > 0", read_noise_e));
  if (max_iterations < 1)
    return bad(fmt::format("PsfFitOptions.max_iterations = {} must be >= 1", max_iterations));
  if (!(tolerance > 0))
    return bad(fmt::format("PsfFitOptions.tolerance = {} must be > 0", tolerance));
  if (!(min_fwhm_px > 0 && min_fwhm_px < max_fwhm_px))
    return bad(fmt::format("PsfFitOptions.min_fwhm_px = {} must be in (0, max_fwhm_px = {})",
                           min_fwhm_px, max_fwhm_px));
  if (!(min_beta > 1.0 && min_beta < max_beta))
    return bad(fmt::format("PsfFitOptions.min_beta = {} must be in (1, max_beta = {})", min_beta,
                           max_beta));
  return core::ok();
}

double PsfFit::reduced_chi2() const {
  const int dof = n_pixels - (model == PsfModel::kGaussian ? 7 : 8);
  return dof > 0 ? chi2 / dof : kNaN;
}

std::string PsfFit::brief() const {
  return fmt::format("{} {}{}{}: x {:.3f} y {:.3f} fwhm {:.3f} px flux {:.1f} chi2/dof {:.2f}",
                     to_string(model), to_string(status), message.empty() ? "" : " - ", message,
                     x_px, y_px, fwhm_px, flux_adu, reduced_chi2());
}

Cutout make_cutout(const ImageF& image, const Background& bkg, const Mask* mask, int ix, int iy,
                   int half) {
  Cutout c;
  const int x0 = std::max(0, ix - half), y0 = std::max(0, iy - half);
  const int x1 = std::min(image.width() - 1, ix + half),
            y1 = std::min(image.height() - 1, iy + half);
  if (x1 < x0 || y1 < y0) return c;
  c.x0 = x0;
  c.y0 = y0;
  c.width = x1 - x0 + 1;
  c.height = y1 - y0 + 1;
  c.data.resize(std::size_t(c.width) * c.height);
  c.good.resize(c.data.size());
  for (int j = 0; j < c.height; ++j)
    for (int i = 0; i < c.width; ++i) {
      const float v = image.at(x0 + i, y0 + j);
      const bool ok = std::isfinite(v) && !(mask && mask->at(x0 + i, y0 + j));
      c.data[j * c.width + i] = ok ? v : 0.0;
      c.good[j * c.width + i] = ok ? 1 : 0;
    }
  c.background_adu = bkg.level_at(ix, iy);
  c.rms_adu = bkg.rms_at(ix, iy);
  return c;
}

PsfFit fit_psf(const Cutout& cutout, PsfModel model, const PsfStart& start,
               const PsfFitOptions& options) {
  if (auto s = options.validate(); !s) {
    PsfFit bad;
    bad.model = model;
    bad.message = s.error().message;
    return bad;
  }
  if (cutout.width <= 0 || cutout.height <= 0 ||
      cutout.data.size() != std::size_t(cutout.width) * cutout.height ||
      cutout.good.size() != cutout.data.size()) {
    PsfFit bad;
    bad.model = model;
    bad.message = "empty or inconsistent cutout";
    return bad;
  }
  return model == PsfModel::kMoffat ? fit_model<MoffatModel>(cutout, start, options)
                                    : fit_model<GaussianModel>(cutout, start, options);
}

}  // namespace lvmagp::image
