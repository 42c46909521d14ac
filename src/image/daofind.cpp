#include "image/daofind.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <Eigen/Dense>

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
  for (int k = 0; k < size_ * size_; ++k)
    kernel_[k] = mask_[k] ? (gauss_[k] - gbar_) / denom_ : 0.0;
}

namespace {

// Weighted linear least squares of m(i) on the basis columns (up to 3), returns coefficients.
template <int N>
Eigen::Matrix<double, N, 1> linear_fit(const std::vector<double>& w, const std::vector<double>& m,
                                       const std::vector<Eigen::Matrix<double, N, 1>>& basis) {
  Eigen::Matrix<double, N, N> a = Eigen::Matrix<double, N, N>::Zero();
  Eigen::Matrix<double, N, 1> b = Eigen::Matrix<double, N, 1>::Zero();
  for (std::size_t i = 0; i < m.size(); ++i) {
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
  std::vector<double> w(size_), mx(size_, 0.0), my(size_, 0.0), kx(size_, 0.0);
  for (int k = -h; k <= h; ++k) w[k + h] = h + 1 - std::abs(k);
  for (int j = -h; j <= h; ++j)
    for (int i = -h; i <= h; ++i) {
      mx[i + h] += w[j + h] * data(i, j);
      my[j + h] += w[i + h] * data(i, j);
      kx[i + h] += w[j + h] * gauss_[(j + h) * size_ + (i + h)];
    }
  double amp[2], shift[2];
  const double s2 = sigma_ * sigma_;
  for (int axis = 0; axis < 2; ++axis) {
    const std::vector<double>& m = axis == 0 ? mx : my;
    std::vector<Eigen::Vector2d> b2(size_);
    std::vector<Eigen::Vector3d> b3(size_);
    for (int k = -h; k <= h; ++k) {
      const double kv = kx[k + h];  // the kernel is round: same marginal on both axes
      b2[k + h] = {1.0, kv};
      b3[k + h] = {1.0, kv, kv * k / s2};
    }
    const Eigen::Vector2d a2 = linear_fit<2>(w, m, b2);
    if (!(a2(1) > 0.0)) return false;
    const Eigen::Vector3d a3 = linear_fit<3>(w, m, b3);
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
  out.flags = masked ? kDetectionMasked : 0u;
  return true;
}

int daofind_reject_reason(const Detection& d, const DaofindOptions& o, const DaofindKernel& k) {
  if (!(d.sharpness > o.sharp_lo && d.sharpness < o.sharp_hi)) return 1;
  if (o.hot_pixel_ratio > 0 && d.sharpness >= o.hot_pixel_ratio / k.center_weight()) return 1;
  if (!(d.roundness1 > o.round_lo && d.roundness1 < o.round_hi)) return 2;
  if (!(d.roundness2 > o.round_lo && d.roundness2 < o.round_hi)) return 2;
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

  // Distinct footprint row half-widths: one horizontal pass per width.
  std::vector<int> widths;
  std::vector<int> width_index(ks, -1);
  for (int j = -kh; j <= kh; ++j) {
    const int rw = kernel.row_half_width(j);
    if (rw < 0) continue;
    auto it = std::find(widths.begin(), widths.end(), rw);
    if (it == widths.end()) {
      widths.push_back(rw);
      it = widths.end() - 1;
    }
    width_index[j + kh] = int(it - widths.begin());
  }
  // Kernel = (g - gbar) / denom on the footprint, g = g1(i) g1(j): out = sum_j [g1(j) H_w(j) -
  // gbar S_w(j)] / denom, with H_w the g1-weighted and S_w the plain row sums of half-width w.
  const double inv_denom = kernel.relerr() * kernel.relerr();
  double gsum = 0.0;
  int npix = 0;
  for (int j = -kh; j <= kh; ++j)
    for (int i = -kh; i <= kh; ++i)
      if (kernel.in_footprint(i, j)) {
        gsum += kernel.gauss_1d(i) * kernel.gauss_1d(j);
        ++npix;
      }
  const float gbar = float(gsum / npix);
  const std::size_t nw = widths.size();
  std::vector<float> hbuf(nw * ks * w, 0.0f), sbuf(nw * ks * w, 0.0f), clean(w), levels(w);
  std::vector<float> g1(ks);
  for (int i = -kh; i <= kh; ++i) g1[i + kh] = float(kernel.gauss_1d(i));
  ImageF conv(w, h, 0.0f);
  std::vector<float> acc(w);
  for (int y = 0; y < h; ++y) {
    // Clean row: masked or non-finite pixels take the local background (they add no signal).
    const float* row = image.data() + std::size_t(y) * w;
    const std::uint8_t* mrow = mask ? mask->data() + std::size_t(y) * w : nullptr;
    bool need_levels = false;
    for (int x = 0; x < w; ++x) need_levels |= !std::isfinite(row[x]) || (mrow && mrow[x]);
    if (need_levels) bkg.level_row(y, levels.data());
    for (int x = 0; x < w; ++x)
      clean[x] = (!std::isfinite(row[x]) || (mrow && mrow[x])) ? levels[x] : row[x];
    const int slot = y % ks;
    for (std::size_t q = 0; q < nw; ++q) {
      float* hr = &hbuf[(q * ks + slot) * w];
      float* sr = &sbuf[(q * ks + slot) * w];
      const int rw = widths[q];
      std::fill(hr, hr + w, 0.0f);
      std::fill(sr, sr + w, 0.0f);
      for (int i = -rw; i <= rw; ++i) {
        const float gi = g1[i + kh];
        const float* src = clean.data() + i;
        for (int x = kh; x < w - kh; ++x) {
          hr[x] += gi * src[x];
          sr[x] += src[x];
        }
      }
    }
    if (y < 2 * kh) continue;
    const int yc = y - kh;  // output row: rows yc-kh .. yc+kh are in the ring
    std::fill(acc.begin(), acc.end(), 0.0f);
    for (int j = -kh; j <= kh; ++j) {
      const int q = width_index[j + kh];
      if (q < 0) continue;
      const int s = (yc + j) % ks;
      const float* hr = &hbuf[(q * ks + s) * w];
      const float* sr = &sbuf[(q * ks + s) * w];
      const float gj = g1[j + kh];
      for (int x = kh; x < w - kh; ++x) acc[x] += gj * hr[x] - gbar * sr[x];
    }
    float* out = conv.row(yc).data();
    const float f = float(inv_denom);
    for (int x = kh; x < w - kh; ++x) out[x] = acc[x] * f;
  }

  // Peaks: local maxima over the footprint above the local threshold, 2 kh from the edges.
  const double thr_scale = options_.threshold_sigma * kernel.relerr();
  const float thr_low = float(thr_scale * bkg.min_rms_adu());
  const int edge = 2 * kh;
  for (int y = edge; y < h - edge; ++y) {
    const float* crow = conv.row(y).data();
    for (int x = edge; x < w - edge; ++x) {
      const float c = crow[x];
      if (!(c > thr_low)) continue;
      bool is_max = true;
      for (int j = -kh; j <= kh && is_max; ++j)
        for (int i = -kh; i <= kh; ++i) {
          if ((i == 0 && j == 0) || !kernel.in_footprint(i, j)) continue;
          const float n = conv.at(x + i, y + j);
          // ties: the first in raster order wins
          if (n > c || (n == c && (j < 0 || (j == 0 && i < 0)))) {
            is_max = false;
            break;
          }
        }
      if (!is_max) continue;
      if (!(c > thr_scale * bkg.rms_at(x, y))) continue;
      Detection det;
      if (!kernel.measure(image, bkg, mask, x, y, det)) continue;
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
  std::stable_sort(result.stars.begin(), result.stars.end(),
                   [](const Detection& a, const Detection& b) { return a.snr > b.snr; });
  if (options_.max_stars > 0 && int(result.stars.size()) > options_.max_stars)
    result.stars.resize(options_.max_stars);
  return result;
}

}  // namespace lvmagp::image
