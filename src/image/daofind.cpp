#include "image/daofind.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <fmt/format.h>
#include <Eigen/Dense>

#include "image/simd.hpp"

namespace lvmagp::image {

namespace {
using core::ErrorCode;
using core::fail;
constexpr double kFwhmToSigma = 0.42466090014400953;  // 1 / (2 sqrt(2 ln 2))
}  // namespace

core::Status DaofindOptions::validate() const {
  auto bad = [](std::string what) { return fail(ErrorCode::kInvalidArgument, std::move(what)); };
  if (!(fwhm_px >= 0.5 && fwhm_px <= 50.0))
    return bad(fmt::format("DaofindOptions.fwhm_px = {} must be in [0.5, 50]", fwhm_px));
  if (!(threshold_sigma > 0.0))
    return bad(fmt::format("DaofindOptions.threshold_sigma = {} must be > 0", threshold_sigma));
  if (!(sigma_radius >= 1.0 && sigma_radius <= 5.0))
    return bad(fmt::format("DaofindOptions.sigma_radius = {} must be in [1, 5]", sigma_radius));
  if (!(sharp_lo < sharp_hi))
    return bad(
        fmt::format("DaofindOptions.sharp_lo = {} must be < sharp_hi = {}", sharp_lo, sharp_hi));
  if (!(round_lo < round_hi))
    return bad(
        fmt::format("DaofindOptions.round_lo = {} must be < round_hi = {}", round_lo, round_hi));
  if (!(peak_max_adu > 0.0))
    return bad(fmt::format("DaofindOptions.peak_max_adu = {} must be > 0", peak_max_adu));
  if (!(hot_pixel_ratio >= 0.0 && hot_pixel_ratio <= 2.0))
    return bad(
        fmt::format("DaofindOptions.hot_pixel_ratio = {} must be in [0, 2]", hot_pixel_ratio));
  if (!(shape_noise_sigma >= 0.0))
    return bad(
        fmt::format("DaofindOptions.shape_noise_sigma = {} must be >= 0", shape_noise_sigma));
  if (max_stars < 0)
    return bad(fmt::format("DaofindOptions.max_stars = {} must be >= 0", max_stars));
  return core::ok();
}

DaofindKernel::DaofindKernel(const DaofindOptions& o) {
  sigma_ = o.fwhm_px * kFwhmToSigma;
  const double radius = o.sigma_radius * sigma_;
  half_ = int(std::max(2.0, radius));  // photutils: nx = 2 * int(max(2, xradius)) + 1
  size_ = 2 * half_ + 1;
  g1_.resize(size_);
  for (int i = -half_; i <= half_; ++i) g1_[i + half_] = std::exp(-0.5 * i * i / (sigma_ * sigma_));
  gauss_.assign(size_ * size_, 0.0);
  kernel_.assign(size_ * size_, 0.0);
  mask_.assign(size_ * size_, 0);
  row_width_.assign(size_, -1);
  double gsum = 0.0, g2sum = 0.0;
  for (int j = -half_; j <= half_; ++j)
    for (int i = -half_; i <= half_; ++i) {
      const int k = (j + half_) * size_ + (i + half_);
      gauss_[k] = g1_[i + half_] * g1_[j + half_];
      // photutils: elliptical radius <= f = sigma_radius^2 / 2
      if ((i * i + j * j) / (2.0 * sigma_ * sigma_) <= 0.5 * o.sigma_radius * o.sigma_radius) {
        mask_[k] = 1;
        ++npix_;
        gsum += gauss_[k];
        g2sum += gauss_[k] * gauss_[k];
        row_width_[j + half_] = std::max(row_width_[j + half_], std::abs(i));
      }
    }
  gbar_ = gsum / npix_;
  denom_ = g2sum - gsum * gsum / npix_;
  relerr_ = 1.0 / std::sqrt(denom_);
  match_.assign(size_ * size_, 0.0);
  match_relerr_ = 1.0 / std::sqrt(g2sum);
  for (int k = 0; k < size_ * size_; ++k) {
    kernel_[k] = mask_[k] ? (gauss_[k] - gbar_) / denom_ : 0.0;
    match_[k] = mask_[k] ? gauss_[k] / g2sum : 0.0;
  }
  lone_ratio_ = std::min(0.2, 0.5 * std::exp(-0.5 / (sigma_ * sigma_)));
  // Noise propagation weights (measure()'s statistics, linear in the data for a fixed signal).
  sharp_w2_ = 1.0 + 1.0 / std::max(1, npix_ - 1);
  const int big = 4 * half_ + 1;
  std::vector<double> r1(std::size_t(big) * big, 0.0);
  for (int j = -half_; j <= half_; ++j)
    for (int i = -half_; i <= half_; ++i) {
      if (!in_footprint(i, j) || (i == 0 && j == 0)) continue;
      const double sgn = ((i > 0 && j >= 0) || (i < 0 && j <= 0)) ? 1.0 : -1.0;
      for (int b = -half_; b <= half_; ++b)
        for (int a = -half_; a <= half_; ++a)
          r1[(j + b + 2 * half_) * big + (i + a + 2 * half_)] += sgn * weight(a, b);
    }
  round1_w2_ = 0.0;
  for (double v : r1) round1_w2_ += v * v;
  // roundness2: the marginal amplitude is sum_k c_k m_k with m_k = sum_l w_l d(k, l) and c the
  // amplitude row of the weighted least-squares solution on {1, kx}.
  Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
  std::vector<double> wt(size_), kx(size_, 0.0), c(size_);
  for (int k = -half_; k <= half_; ++k) wt[k + half_] = half_ + 1 - std::abs(k);
  for (int j = -half_; j <= half_; ++j)
    for (int i = -half_; i <= half_; ++i)
      kx[i + half_] += wt[j + half_] * gauss_[(j + half_) * size_ + (i + half_)];
  for (int k = 0; k < size_; ++k) {
    const Eigen::Vector2d b(1.0, kx[k]);
    ata += wt[k] * b * b.transpose();
  }
  const Eigen::Matrix2d inv = ata.inverse();
  for (int k = 0; k < size_; ++k) c[k] = wt[k] * (inv(1, 0) + inv(1, 1) * kx[k]);
  round2_w2_ = 0.0;
  for (int j = 0; j < size_; ++j)
    for (int i = 0; i < size_; ++i) round2_w2_ += std::pow(c[i] * wt[j] - c[j] * wt[i], 2);
}

namespace {

// Row kernels over n floats, n a multiple of 8, in blocks of 8 floats held in one GNU vector (an
// AVX register in the AVX2 clone, two SSE registers in the baseline one), loaded and stored with
// memcpy (unaligned, no aliasing): the accumulators stay in registers.
using simd::kBlock;
using Block = simd::FloatBlock;
// R(x) = c[0] src(x) + sum_{i=1..taps} c[i] (src(x - i) + src(x + i)) over n floats (n a multiple
// of 8), accumulated in registers block by block: one pass instead of one per weight. TAPS >= 0
// is the compile-time tap count (unrolled: a footprint row's half-width, 0-4 for the usual
// kernels), -1 the run-time taps.
template <int TAPS>
LVMAGP_ROW_KERNEL void row_symmetric(float* __restrict y, const float* __restrict src,
                                     const float* c, int taps, int n) {
  if constexpr (TAPS >= 0) taps = TAPS;
  for (int b = 0; b < n; b += kBlock) {
    Block s, l, r;
    std::memcpy(&s, src + b, sizeof s);
    Block acc = c[0] * s;
    for (int i = 1; i <= taps; ++i) {
      std::memcpy(&l, src + b - i, sizeof l);
      std::memcpy(&r, src + b + i, sizeof r);
      acc += c[i] * (l + r);
    }
    std::memcpy(y + b, &acc, sizeof acc);
  }
}
void row_symmetric(float* y, const float* src, const float* c, int taps, int n) {
  switch (taps) {
    case 0:
      return row_symmetric<0>(y, src, c, taps, n);
    case 1:
      return row_symmetric<1>(y, src, c, taps, n);
    case 2:
      return row_symmetric<2>(y, src, c, taps, n);
    case 3:
      return row_symmetric<3>(y, src, c, taps, n);
    case 4:
      return row_symmetric<4>(y, src, c, taps, n);
    default:
      return row_symmetric<-1>(y, src, c, taps, n);
  }
}
// y(x) = r[0](x) + sum_{a=1..kh} (lo[a](x) + hi[a](x)) over n floats, one pass.
LVMAGP_ROW_KERNEL void row_column_sum(float* __restrict y, const float* const* lo,
                                      const float* const* hi, int kh, int n) {
  for (int b = 0; b < n; b += kBlock) {
    Block acc, l, h;
    std::memcpy(&acc, lo[0] + b, sizeof acc);
    for (int a = 1; a <= kh; ++a) {
      std::memcpy(&l, lo[a] + b, sizeof l);
      std::memcpy(&h, hi[a] + b, sizeof h);
      acc += l + h;
    }
    std::memcpy(y + b, &acc, sizeof acc);
  }
}

// The row scans below look at pixels one by one only inside a group of kGroup floats that has
// one above the threshold: flags[g] = whether any of a[kGroup g .. kGroup g + kGroup - 1]
// exceeds t, for g < ngroups (one horizontal test per group; stars are rare).
constexpr int kGroup = 4 * kBlock;
LVMAGP_ROW_KERNEL void groups_above(const float* __restrict a, float t, int ngroups,
                                    unsigned char* __restrict flags) {
  for (int g = 0; g < ngroups; ++g) {
    simd::MaskBlock any = {};
    for (int k = 0; k < kGroup / kBlock; ++k) {
      Block v;
      std::memcpy(&v, a + g * kGroup + k * kBlock, sizeof v);
      any |= v > t;
    }
    std::uint64_t q[sizeof any / sizeof(std::uint64_t)];
    std::memcpy(q, &any, sizeof q);
    std::uint64_t r = 0;
    for (std::uint64_t u : q) r |= u;
    flags[g] = r != 0;
  }
}

// Weighted linear least squares of m(i) on the basis columns (up to 3), returns coefficients.
template <int N>
Eigen::Matrix<double, N, 1> linear_fit(const double* w, const double* m,
                                       const Eigen::Matrix<double, N, 1>* basis, int n) {
  Eigen::Matrix<double, N, N> a = Eigen::Matrix<double, N, N>::Zero();
  Eigen::Matrix<double, N, 1> b = Eigen::Matrix<double, N, 1>::Zero();
  for (int i = 0; i < n; ++i) {
    a += w[i] * basis[i] * basis[i].transpose();
    b += w[i] * m[i] * basis[i];
  }
  return a.ldlt().solve(b);
}

}  // namespace

bool DaofindKernel::measure(const ImageF& image, const Background& bkg, const Mask* mask, int ix,
                            int iy, Detection& out) const {
  const int h = half_, reach = 2 * h;
  if (ix - reach < 0 || iy - reach < 0 || ix + reach >= image.width() ||
      iy + reach >= image.height())
    return false;
  const double level = bkg.level_at(ix, iy);
  const int big = 2 * reach + 1;
  // Background-subtracted data over twice the kernel box (the convolved cutout needs it).
  double buf[33 * 33];
  std::vector<double> heap;
  double* d = buf;
  if (big * big > int(sizeof(buf) / sizeof(double))) {
    heap.resize(big * big);
    d = heap.data();
  }
  bool masked = false;
  double peak_raw = -std::numeric_limits<double>::infinity();
  for (int j = -reach; j <= reach; ++j)
    for (int i = -reach; i <= reach; ++i) {
      const float v = image.at(ix + i, iy + j);
      const bool bad = !std::isfinite(v) || (mask && mask->at(ix + i, iy + j));
      if (bad && std::abs(i) <= h && std::abs(j) <= h) masked = true;
      d[(j + reach) * big + (i + reach)] = bad ? 0.0 : v - level;
      if (!bad && std::abs(i) <= h && std::abs(j) <= h && in_footprint(i, j))
        peak_raw = std::max(peak_raw, double(v));
    }
  // Cosmetics: a lone hot pixel off the peak (its 4-neighbours all below lone_ratio() of its
  // excess, the excess above 10 rms) takes the mean of its neighbours, so a saturating hot pixel a
  // few px from a star does not dominate the star's convolved cutout (roundness1 read -1.93 for an
  // SNR 53 star 4.5 px from one). The peak pixel itself is left: sharpness rejects hot peaks.
  const double hot_floor = 10.0 * bkg.rms_at(ix, iy);
  for (int j = -reach; j <= reach; ++j)
    for (int i = -reach; i <= reach; ++i) {
      if (i == 0 && j == 0) continue;
      double& v = d[(j + reach) * big + (i + reach)];
      if (!(v > hot_floor)) continue;
      constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
      int n = 0;
      double sum = 0.0;
      bool lone = true;
      for (int k = 0; k < 4 && lone; ++k) {
        const int a = i + kDx[k], b = j + kDy[k];
        if (std::abs(a) > reach || std::abs(b) > reach) continue;  // box edge: 2-3 neighbours
        const double u = d[(b + reach) * big + (a + reach)];
        lone = u < lone_ratio_ * v;
        sum += u;
        ++n;
      }
      if (lone && n >= 2) v = sum / n;
    }
  auto data = [&](int i, int j) { return d[(j + reach) * big + (i + reach)]; };
  auto conv_at = [&](int ci, int cj) {
    double s = 0.0;
    for (int j = -h; j <= h; ++j)
      for (int i = -h; i <= h; ++i) s += weight(i, j) * data(ci + i, cj + j);
    return s;
  };
  const double c0 = conv_at(0, 0);
  if (!(c0 > 0.0)) return false;
  // Sharpness: (peak - mean of the other footprint pixels) / convolved amplitude.
  double foot_sum = 0.0;
  for (int j = -h; j <= h; ++j)
    for (int i = -h; i <= h; ++i)
      if (in_footprint(i, j)) foot_sum += data(i, j);
  const double d0 = data(0, 0);
  const double sharp = (d0 - (foot_sum - d0) / (npix_ - 1)) / c0;
  // roundness1: quadrant asymmetry of the convolved cutout (photutils _DAOStarFinderCatalog).
  double sum2 = 0.0, sum4 = 0.0;
  for (int j = -h; j <= h; ++j)
    for (int i = -h; i <= h; ++i) {
      if (!in_footprint(i, j) || (i == 0 && j == 0)) continue;
      const double c = conv_at(i, j);
      sum4 += std::abs(c);
      // quadrants (+x, +y) and (-x, -y) count positive, the other two negative
      if ((i > 0 && j >= 0) || (i < 0 && j <= 0))
        sum2 += c;
      else
        sum2 -= c;
    }
  const double round1 = sum4 > 0 ? 2.0 * sum2 / sum4 : 0.0;
  // roundness2 and centroid: DAOFIND marginal fits with triangular weights (1 at the box edge).
  // Per-axis scratch (size_ values each), on the stack for the usual kernels.
  constexpr int kStack = 33;
  double stack[4 * kStack];
  Eigen::Vector2d stack_b2[kStack];
  Eigen::Vector3d stack_b3[kStack];
  std::vector<double> heap_d;
  std::vector<Eigen::Vector2d> heap_b2;
  std::vector<Eigen::Vector3d> heap_b3;
  double* scratch = stack;
  Eigen::Vector2d* b2 = stack_b2;
  Eigen::Vector3d* b3 = stack_b3;
  if (size_ > kStack) {
    heap_d.resize(4 * std::size_t(size_));
    heap_b2.resize(size_);
    heap_b3.resize(size_);
    scratch = heap_d.data();
    b2 = heap_b2.data();
    b3 = heap_b3.data();
  }
  double *w = scratch, *mx = scratch + size_, *my = scratch + 2 * size_, *kx = scratch + 3 * size_;
  std::fill(mx, mx + 3 * size_, 0.0);
  for (int k = -h; k <= h; ++k) w[k + h] = h + 1 - std::abs(k);
  for (int j = -h; j <= h; ++j)
    for (int i = -h; i <= h; ++i) {
      mx[i + h] += w[j + h] * data(i, j);
      my[j + h] += w[i + h] * data(i, j);
      kx[i + h] += w[j + h] * gauss_[(j + h) * size_ + (i + h)];
    }
  double amp[2], shift[2];
  const double s2 = sigma_ * sigma_;
  for (int k = -h; k <= h; ++k) {
    const double kv = kx[k + h];  // the kernel is round: same marginal on both axes
    b2[k + h] = {1.0, kv};
    b3[k + h] = {1.0, kv, kv * k / s2};
  }
  for (int axis = 0; axis < 2; ++axis) {
    const double* m = axis == 0 ? mx : my;
    const Eigen::Vector2d a2 = linear_fit<2>(w, m, b2, size_);
    if (!(a2(1) > 0.0)) return false;
    const Eigen::Vector3d a3 = linear_fit<3>(w, m, b3, size_);
    amp[axis] = a2(1);
    double dx = a3(1) > 0.0 ? a3(2) / a3(1) : 0.0;
    if (!(std::abs(dx) <= h)) dx = 0.0;  // DAOFIND: a shift beyond the box is not trusted
    shift[axis] = dx;
  }
  out = Detection{};
  out.peak_ix = ix;
  out.peak_iy = iy;
  out.x_px = to_fits(ix + shift[0]);
  out.y_px = to_fits(iy + shift[1]);
  out.background_adu = level;
  out.peak_adu = peak_raw;
  out.peak_above_bkg_adu = peak_raw - level;
  out.flux_adu = foot_sum;
  const double rms = bkg.rms_at(ix, iy);
  out.snr = rms > 0 ? c0 / (rms * relerr_) : std::numeric_limits<double>::infinity();
  out.sharpness = sharp;
  out.roundness1 = round1;
  out.roundness2 = 2.0 * (amp[0] - amp[1]) / (amp[0] + amp[1]);
  out.npix = npix_;
  out.sharpness_err = rms * std::sqrt(sharp_w2_) / c0;
  out.roundness1_err = sum4 > 0 ? 2.0 * rms * std::sqrt(round1_w2_) / sum4 : 0.0;
  out.roundness2_err = 2.0 * rms * std::sqrt(round2_w2_) / (amp[0] + amp[1]);
  out.flags = masked ? kDetectionMasked : 0u;
  return true;
}

int daofind_reject_reason(const Detection& d, const DaofindOptions& o, const DaofindKernel& k) {
  const double n = o.shape_noise_sigma;
  auto inside = [n](double v, double err, double lo, double hi) {
    return v > lo - n * err && v < hi + n * err;
  };
  if (!inside(d.sharpness, d.sharpness_err, o.sharp_lo, o.sharp_hi)) return 1;
  if (o.hot_pixel_ratio > 0 && d.sharpness >= o.hot_pixel_ratio / k.center_weight()) return 1;
  if (!inside(d.roundness1, d.roundness1_err, o.round_lo, o.round_hi)) return 2;
  if (!inside(d.roundness2, d.roundness2_err, o.round_lo, o.round_hi)) return 2;
  if (d.peak_above_bkg_adu > o.peak_max_adu) return 3;
  return 0;
}

core::Result<DetectionList> DaofindDetector::detect(const ImageF& image, const Background& bkg,
                                                    const Mask* mask) const {
  if (auto s = options_.validate(); !s) return tl::unexpected(s.error());
  const int w = image.width(), h = image.height();
  if (bkg.width() != w || bkg.height() != h)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("daofind: background is {}x{}, frame is {}x{}", bkg.width(),
                            bkg.height(), w, h));
  if (mask && (mask->width() != w || mask->height() != h))
    return fail(ErrorCode::kInvalidArgument, fmt::format("daofind: mask is {}x{}, frame is {}x{}",
                                                         mask->width(), mask->height(), w, h));
  const DaofindKernel kernel(options_);
  const int kh = kernel.half_size(), ks = 2 * kh + 1;
  DetectionList result;
  if (w < 4 * kh + 1 || h < 4 * kh + 1) return result;  // too small for one kernel: no stars

  // One pass over the rows, nothing of frame size allocated: each input row is cleaned
  // (background subtracted, bad pixels zeroed, lone hot pixels replaced), convolved along x into
  // a ring of ks rows per kernel row, summed along y into a ring of ks convolved rows, and the
  // convolved row kh above it (its footprint now complete) is searched for peaks.
  // The kernel is symmetric in i and in j. Per input row, R_a(x) = sum_i K(i, a) src(x + i) for
  // a = 0..kh, each in one pass over the row from the pair sums src(x - i) + src(x + i); the
  // output row is R_0(y) + sum_a [R_a(y - a) + R_a(y + a)], one pass: ~25 operations per pixel
  // for a 5x5 kernel, all in registers, and the
  // weights as DaofindKernel::match_weight (or ::weight with DaofindFilter::kPhotutils).
  const bool matched = options_.filter == DaofindFilter::kMatched;
  const int nrow = kh + 1;
  std::vector<float> coef(std::size_t(nrow) * nrow, 0.0f);
  for (int a = 0; a <= kh; ++a)
    for (int i = 0; i <= kh; ++i)
      if (kernel.in_footprint(i, a))
        coef[a * nrow + i] = float(matched ? kernel.match_weight(i, a) : kernel.weight(i, a));
  // Output columns kh .. w - kh - 1, computed in a padded span of n (a multiple of 8) floats;
  // every buffer below is indexed from column kh and padded so reads stay inside it.
  const int n = ((w - 2 * kh + kBlock - 1) / kBlock) * kBlock;
  const std::size_t stride = std::size_t(n) + kGroup;  // padding: groups_above reads whole groups
  std::vector<float> rbuf(std::size_t(nrow) * ks * stride, 0.0f);
  std::vector<const float*> lo(nrow), hi(nrow);
  std::vector<int> taps(nrow, 0);  // weights beyond the footprint row's half-width are zero
  for (int a = 0; a <= kh; ++a) taps[a] = std::max(0, kernel.row_half_width(a));
  std::vector<float> clean(std::size_t(n) + 2 * kh + kGroup, 0.0f), levels(w);
  std::vector<float> conv(std::size_t(ks) * stride, 0.0f);  // ring of convolved rows
  // conv_row(y)[x] = convolved value at column x of row y (kh <= x < w - kh), while in the ring.
  auto conv_row = [&](int y) { return conv.data() + std::size_t(y % ks) * stride - kh; };
  const float hot_min = float(10.0 * bkg.min_rms_adu()), lone_ratio = float(kernel.lone_ratio());
  const double thr_scale =
      options_.threshold_sigma * (matched ? kernel.match_relerr() : kernel.relerr());
  const float thr_low = float(thr_scale * bkg.min_rms_adu());
  const int edge = 2 * kh;

  // Peaks of convolved row y: local maxima over the footprint above the local threshold, 2 kh
  // from the edges, in raster order.
  const int peak_groups = (w - 2 * edge + kGroup - 1) / kGroup;
  std::vector<unsigned char> flags(std::size_t(std::max(peak_groups, (w + kGroup - 1) / kGroup)));
  auto find_peaks = [&](int y) {
    const float* crow = conv_row(y);
    groups_above(crow + edge, thr_low, peak_groups, flags.data());
    for (int x0 = edge; x0 < w - edge; x0 += kGroup) {
      if (!flags[std::size_t((x0 - edge) / kGroup)]) continue;
      for (int x = x0; x < std::min(x0 + kGroup, w - edge); ++x) {
        const float c = crow[x];
        if (!(c > thr_low)) continue;
        bool is_max = true;
        for (int j = -kh; j <= kh && is_max; ++j) {
          const float* nrow_ = conv_row(y + j);
          for (int i = -kh; i <= kh; ++i) {
            if ((i == 0 && j == 0) || !kernel.in_footprint(i, j)) continue;
            const float nb = nrow_[x + i];
            // ties: the first in raster order wins
            if (nb > c || (nb == c && (j < 0 || (j == 0 && i < 0)))) {
              is_max = false;
              break;
            }
          }
        }
        if (!is_max) continue;
        if (!(c > thr_scale * bkg.rms_at(x, y))) continue;
        Detection det;
        if (!kernel.measure(image, bkg, mask, x, y, det)) continue;
        if (matched && det.snr < options_.local_threshold_sigma) continue;
        switch (daofind_reject_reason(det, options_, kernel)) {
          case 0:
            result.stars.push_back(det);
            break;
          case 1:
            ++result.n_rejected_sharp;
            break;
          case 2:
            ++result.n_rejected_round;
            break;
          default:
            ++result.n_rejected_peak;
            break;
        }
      }
    }
  };

  for (int y = 0; y < h; ++y) {
    const float* row = image.data() + std::size_t(y) * w;
    const std::uint8_t* mrow = mask ? mask->data() + std::size_t(y) * w : nullptr;
    // The frame minus its background (the known-background filter does not sum to zero);
    // masked or non-finite pixels become 0 (they add no signal).
    bkg.level_row(y, levels.data());
    subtract_level_row(row, levels.data(), mrow, clean.data(), w);
    // Lone hot pixels (lone_ratio()) take the mean of their 4-neighbours before the convolution:
    // a saturating one 4.7 px from an SNR 53 star outshone the star's peak in the filtered frame
    // (within its footprint), so the star was no local maximum. The rest of a hot pixel's
    // rejection is the sharpness test.
    if (hot_min > 0.0f)
      groups_above(clean.data(), hot_min, (w + kGroup - 1) / kGroup, flags.data());
    if (hot_min > 0.0f)
      for (int x0 = 0; x0 < w; x0 += kGroup) {
        if (!flags[std::size_t(x0 / kGroup)]) continue;
        for (int x = x0; x < std::min(x0 + kGroup, w); ++x) {
          const float v = clean[x];
          if (!(v > hot_min) || (mrow && mrow[x])) continue;
          float sum = 0.0f;
          int nn = 0;
          bool lone = true;
          auto neighbour = [&](int xx, int yy) {
            if (xx < 0 || yy < 0 || xx >= w || yy >= h) return;
            const float u = image.at(xx, yy) - levels[x];
            if (!std::isfinite(u) || (mask && mask->at(xx, yy))) return;
            lone &= u < lone_ratio * v;
            sum += u;
            ++nn;
          };
          neighbour(x - 1, y);
          neighbour(x + 1, y);
          neighbour(x, y - 1);
          neighbour(x, y + 1);
          if (lone && nn >= 2 && v > 10.0f * float(bkg.rms_at(x, y))) clean[x] = sum / float(nn);
        }
      }
    const float* src = clean.data() + kh;  // src[k] = pixel kh + k; zero padding past w
    const int slot = y % ks;
    for (int a = 0; a <= kh; ++a)
      row_symmetric(&rbuf[(std::size_t(a) * ks + slot) * stride], src, &coef[a * nrow], taps[a], n);
    if (y < 2 * kh) continue;
    const int yc = y - kh;  // output row: rows yc-kh .. yc+kh are in the ring
    float* out = conv.data() + std::size_t(yc % ks) * stride;
    for (int a = 0; a <= kh; ++a) {
      lo[a] = &rbuf[(std::size_t(a) * ks + (yc - a) % ks) * stride];
      hi[a] = &rbuf[(std::size_t(a) * ks + (yc + a) % ks) * stride];
    }
    row_column_sum(out, lo.data(), hi.data(), kh, n);
    // Convolved rows yc - 2 kh .. yc are in the ring: row yc - kh has its whole footprint.
    if (const int yp = yc - kh; yp >= edge && yp < h - edge) find_peaks(yp);
  }
  std::stable_sort(result.stars.begin(), result.stars.end(),
                   [](const Detection& a, const Detection& b) { return a.snr > b.snr; });
  if (options_.max_stars > 0 && int(result.stars.size()) > options_.max_stars)
    result.stars.resize(options_.max_stars);
  return result;
}

}  // namespace lvmagp::image
