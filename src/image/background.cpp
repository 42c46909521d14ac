#include "image/background.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "image/simd.hpp"
extern "C" {
#include <sep.h>
}

namespace lvmagp::image {

namespace {

using core::ErrorCode;
using core::fail;

// idx[k] = the histogram bucket of x[k] (order_statistics), in blocks of 8 lanes.
LVMAGP_ROW_KERNEL void bucket_indices(const float* __restrict x, float lo, float scale, float top,
                                      std::int32_t* __restrict idx, std::size_t n) {
  auto one = [&](float v) {
    float t = (v - lo) * scale;
    t = t > -1.0f ? t : -1.0f;
    t = t < top ? t : top;
    return std::int32_t(t + 1.0f);
  };
  const std::size_t nb = n / 8 * 8;
  for (std::size_t b = 0; b < nb; b += 8)
    for (std::size_t k = 0; k < 8; ++k) idx[b + k] = one(x[b + k]);
  for (std::size_t k = nb; k < n; ++k) idx[k] = one(x[k]);
}

// The order statistics of ranks r0 <= r1 (0-based) of v, exactly nth_element's values, in O(n)
// for a mesh's samples: a histogram over the central range of a 33-value subsample finds the bins
// holding r0 and r1 (the bin index is monotone in the value, so ranks between bins are exact) and
// only those bins' values are ordered. Returns false (the caller uses nth_element) when v is small
// or a rank lies outside the range. Dark-subtracted frames are not integers, so the histogram path
// of histogram_median_mad does not apply to them; this one does.
bool order_statistics(const std::vector<float>& v, std::size_t r0, std::size_t r1, float* o0,
                      float* o1) {
  const std::size_t n = v.size();
  constexpr int kBins = 256;
  if (n < 128 || r1 >= n) return false;
  float sub[33];
  for (int i = 0; i < 33; ++i) sub[i] = v[std::size_t(i) * (n - 1) / 32];
  std::sort(sub, sub + 33);
  const float lo = sub[4], hi = sub[28];
  if (!(hi > lo) || !std::isfinite(hi - lo)) return false;
  const float scale = float(kBins) / (hi - lo);
  // Bucket 0: below lo; 1..kBins: the range; kBins + 1: at or above hi (and the rare value just
  // below hi that rounds up; a NaN goes to 0), computed for all samples first (a vectorised
  // loop), then counted.
  std::vector<std::int32_t> idx(n);
  bucket_indices(v.data(), lo, scale, float(kBins), idx.data(), n);
  // Two interleaved histograms: consecutive samples often share a bucket, and one counter would
  // serialise on its own store.
  int counts[kBins + 2] = {}, odd[kBins + 2] = {};
  std::size_t i = 0;
  for (; i + 1 < n; i += 2) {
    ++counts[idx[i]];
    ++odd[idx[i + 1]];
  }
  if (i < n) ++counts[idx[i]];
  for (int b = 0; b < kBins + 2; ++b) counts[b] += odd[b];
  // Buckets b0 <= b1 holding ranks r0 and r1; base = rank of the first value in b0.
  std::size_t cum = 0, base = 0, inside = 0;
  int b0 = -1, b1 = -1;
  for (int b = 0; b < kBins + 2 && b1 < 0; ++b) {
    if (b0 < 0 && cum + counts[b] > r0) {
      b0 = b;
      base = cum;
    }
    if (b0 >= 0) inside += std::size_t(counts[b]);
    if (cum + counts[b] > r1) b1 = b;
    cum += counts[b];
  }
  float pick[513];  // one spare: the branch-free fill writes one past the last pick
  if (b0 <= 0 || b1 < 0 || b1 > kBins || inside >= sizeof pick / sizeof pick[0]) return false;
  std::size_t m = 0;
  for (std::size_t k = 0; k < n; ++k) {
    pick[m] = v[k];
    m += idx[k] >= b0 && idx[k] <= b1;
  }
  std::sort(pick, pick + m);
  *o0 = pick[r0 - base];
  *o1 = pick[r1 - base];
  return true;
}

double median_of(std::vector<float>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t k = v.size() / 2;
  if (float lo = 0, hi = 0; order_statistics(v, v.size() % 2 == 0 ? k - 1 : k, k, &lo, &hi))
    return v.size() % 2 == 0 ? 0.5 * (double(hi) + double(lo)) : double(hi);
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(k);
  std::nth_element(v.begin(), mid, v.end());
  double m = *mid;
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), mid));
  return m;
}

// Median of integer-valued samples (a Mono16 frame), interpolated inside the unit bin of the
// middle value as SExtractor's histogram median is: the bin [m - 0.5, m + 0.5) holds its n_eq
// samples uniformly. The plain median of such data is an integer, up to 0.5 ADU off, and the mode
// 2.5 median - 1.5 mean then up to 1.25 ADU: measured 0.3 sigma low on rendered LVM frames
// (rms 2.4 ADU), which raised a known-background filter's noise by 1.0-1.3 of its sigma and gave
// 11-22 noise peaks per frame at 5 sigma. Samples that are not all integers: the plain median.
double quantized_median(std::vector<float>& v) {
  const double med = median_of(v);
  if (!(std::isfinite(med) && std::floor(med) == med)) return med;
  std::size_t below = 0, equal = 0;
  for (float x : v) {
    if (x != std::floor(x)) return med;  // not integer data
    below += x < med;
    equal += x == med;
  }
  if (equal == 0) return med;  // even count between two integers
  return med - 0.5 + (0.5 * double(v.size()) - double(below)) / double(equal);
}

constexpr int kHistWidth = 1024;  // integer values around the rough median (histogram_median)

// The exact quantized_median and MAD of integer-valued samples from a histogram of kHistWidth
// values around a rough median (33 spread samples), the same numbers as the nth_element path in
// O(n): median, below/equal counts and the deviations |x - med| (float arithmetic, as
// mesh_estimate's scratch) walked outward from the median. Returns false (caller falls back)
// when a sample is not an integer or an order statistic lies outside the window.
bool histogram_median_mad(const std::vector<float>& v, std::vector<int>& counts, double* med_out,
                          double* mad_out) {
  const std::size_t n = v.size();
  if (n < 64) return false;
  float sub[33];
  for (int i = 0; i < 33; ++i) sub[i] = v[std::size_t(i) * (n - 1) / 32];
  std::nth_element(sub, sub + 16, sub + 33);
  if (!(std::abs(sub[16]) < 1e7f)) return false;
  const int base = int(sub[16]) - kHistWidth / 2;
  counts.assign(kHistWidth, 0);
  std::size_t under = 0, over = 0;
  for (float x : v) {
    if (x != std::floor(x)) return false;
    const float k = x - float(base);
    if (k < 0.0f)
      ++under;
    else if (k >= float(kHistWidth))
      ++over;
    else
      ++counts[int(k)];
  }
  const std::size_t khi = n / 2, klo = n % 2 == 0 ? n / 2 - 1 : n / 2;
  if (under > klo || n - over <= khi) return false;
  // Median: values at ranks klo, khi.
  std::size_t cum = under;
  int vlo = -1, vhi = -1;
  for (int k = 0; k < kHistWidth; ++k) {
    if (vlo < 0 && cum + counts[k] > klo) vlo = k;
    if (cum + counts[k] > khi) {
      vhi = k;
      break;
    }
    cum += counts[k];
  }
  if (vlo < 0 || vhi < 0) return false;
  double med = 0.5 * (double(vlo + base) + double(vhi + base));
  if (vlo == vhi) {
    // quantized_median: the unit bin of the middle value holds its samples uniformly.
    std::size_t below = under;
    for (int k = 0; k < vhi; ++k) below += counts[k];
    med = med - 0.5 + (0.5 * double(n) - double(below)) / double(counts[vhi]);
  }
  // MAD: deviations d(x) = |float(x) - float(med)|, ascending on each side of the median.
  const float fm = float(med);
  auto dev = [&](int k) { return std::abs(float(k + base) - fm); };
  int l = int(std::floor(double(fm) - base)), r = l + 1;  // left: values <= fm, right: > fm
  if (float(l + base) > fm) --l, --r;
  if (l >= kHistWidth) return false;
  std::size_t taken = 0;
  float dlo = 0.0f, dhi = 0.0f;
  bool have_lo = false;
  int cl = l >= 0 ? counts[l] : 0, cr = r < kHistWidth && r >= 0 ? counts[r] : 0;
  while (true) {
    // skip empty bins
    while (l >= 0 && cl == 0) cl = --l >= 0 ? counts[l] : 0;
    while (r < kHistWidth && cr == 0) cr = ++r < kHistWidth ? counts[r] : 0;
    if (l < 0 || r >= kHistWidth) return false;  // the next deviation may lie outside the window
    const bool left = dev(l) <= dev(r);
    const float d = left ? dev(l) : dev(r);
    const std::size_t c = std::size_t(left ? cl : cr);
    if (!have_lo && taken + c > klo) {
      dlo = d;
      have_lo = true;
    }
    if (taken + c > khi) {
      dhi = d;
      break;
    }
    taken += c;
    (left ? cl : cr) = 0;
  }
  *med_out = med;
  *mad_out = n % 2 == 0 ? 0.5 * (double(dhi) + double(dlo)) : double(dhi);
  return true;
}

// SExtractor's estimator on one mesh's samples: median and MAD sigma, a clipped mean and RMS,
// mode = 2.5 median - 1.5 mean unless the mesh is crowded (mean far from median), then median.
void mesh_estimate(std::vector<float>& samples, std::vector<float>& scratch,
                   std::vector<int>& counts, double clip_sigma, float& level, float& rms) {
  double med = 0.0, mad = 0.0;
  if (!histogram_median_mad(samples, counts, &med, &mad)) {
    med = quantized_median(samples);
    scratch.resize(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i) scratch[i] = std::abs(samples[i] - float(med));
    mad = median_of(scratch);
  }
  const double sigma_mad = 1.4826 * mad;
  const double lim = clip_sigma * sigma_mad;
  double s = 0.0, s2 = 0.0;
  std::size_t n = 0;
  for (float x : samples) {
    const double d = x - med;
    if (std::abs(d) <= lim) {
      s += d;
      s2 += d * d;
      ++n;
    }
  }
  const double mean_d = n ? s / n : 0.0;
  const double var = n > 1 ? std::max(0.0, (s2 - n * mean_d * mean_d) / (n - 1)) : 0.0;
  rms = float(std::sqrt(var));
  const double sd = std::sqrt(var);
  // SExtractor: a mean more than 0.3 sigma above the median means crowding; keep the median.
  level = (sd > 0 && std::abs(mean_d) >= 0.3 * sd) ? float(med) : float(med - 1.5 * mean_d);
}

// o = ga a + fb b over n floats, in blocks of 8 and a tail.
LVMAGP_ROW_KERNEL void blend_rows(float* __restrict o, const float* __restrict a,
                                  const float* __restrict b, float ga, float fb, int n) {
  using simd::FloatBlock;
  constexpr int kBlock = simd::kBlock;
  const int nb = n / kBlock * kBlock;
  for (int x0 = 0; x0 < nb; x0 += kBlock) {
    FloatBlock va, vb;
    std::memcpy(&va, a + x0, sizeof va);
    std::memcpy(&vb, b + x0, sizeof vb);
    const FloatBlock r = va * ga + vb * fb;
    std::memcpy(o + x0, &r, sizeof r);
  }
  for (int x = nb; x < n; ++x) o[x] = a[x] * ga + b[x] * fb;
}

// Median filter of the mesh grid (NaN = missing mesh), then fill missing meshes with the median.
void filter_grid(std::vector<float>& grid, int nx, int ny, int size) {
  std::vector<float> good;
  for (float v : grid)
    if (std::isfinite(v)) good.push_back(v);
  const float fill = good.empty() ? 0.0f : float(median_of(good));
  for (float& v : grid)
    if (!std::isfinite(v)) v = fill;
  if (size <= 1) return;
  const int h = size / 2;
  std::vector<float> out(grid.size()), win;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      win.clear();
      // The window shrinks symmetrically at the grid edges: a truncated one-sided window would
      // bias the median of a sky gradient by half a mesh step.
      const int hx = std::min({h, i, nx - 1 - i}), hy = std::min({h, j, ny - 1 - j});
      for (int dj = -hy; dj <= hy; ++dj)
        for (int di = -hx; di <= hx; ++di) {
          const int a = i + di, b = j + dj;
          if (a >= 0 && b >= 0 && a < nx && b < ny) win.push_back(grid[b * nx + a]);
        }
      out[j * nx + i] = float(median_of(win));
    }
  }
  grid.swap(out);
}

core::Result<Background> mesh_background(const ImageF& image, const BackgroundOptions& o,
                                         const Mask* mask) {
  const int w = image.width(), h = image.height(), m = o.mesh_px, st = o.sample_stride;
  const int nx = (w + m - 1) / m, ny = (h + m - 1) / m;
  std::vector<float> level(nx * ny), rms(nx * ny), samples, scratch;
  std::vector<int> counts;
  samples.reserve((m / st + 1) * (m / st + 1));
  std::size_t used = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      samples.clear();
      const int x0 = i * m, y0 = j * m, x1 = std::min(w, x0 + m), y1 = std::min(h, y0 + m);
      for (int y = y0; y < y1; y += st) {
        const float* row = image.data() + static_cast<std::size_t>(y) * w;
        const std::uint8_t* mrow = mask ? mask->data() + static_cast<std::size_t>(y) * w : nullptr;
        for (int x = x0; x < x1; x += st)
          if (std::isfinite(row[x]) && !(mrow && mrow[x])) samples.push_back(row[x]);
      }
      const std::size_t possible = std::size_t((x1 - x0 + st - 1) / st) * ((y1 - y0 + st - 1) / st);
      if (samples.size() * 2 < possible || samples.empty()) {
        level[j * nx + i] = rms[j * nx + i] = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      used += samples.size();
      mesh_estimate(samples, scratch, counts, o.clip_sigma, level[j * nx + i], rms[j * nx + i]);
    }
  }
  if (used == 0)
    return fail(ErrorCode::kInvalidArgument, "background: the frame has no finite unmasked pixel");
  filter_grid(level, nx, ny, o.filter_meshes);
  filter_grid(rms, nx, ny, o.filter_meshes);
  return Background(w, h, m, nx, ny, std::move(level), std::move(rms));
}

core::Result<Background> sep_background_of(const ImageF& image, const BackgroundOptions& o,
                                           const Mask* mask) {
  bool any_finite = false;
  for (float v : image.pixels())
    if (std::isfinite(v)) {
      any_finite = true;
      break;
    }
  if (!any_finite)
    return fail(ErrorCode::kInvalidArgument, "background: the frame has no finite pixel");
  sep_image im{};
  im.data = image.data();
  im.dtype = SEP_TFLOAT;
  im.mask = mask ? mask->data() : nullptr;
  im.mdtype = SEP_TBYTE;
  im.w = image.width();
  im.h = image.height();
  im.noise_type = SEP_NOISE_NONE;
  im.maskthresh = 0.0;
  sep_bkg* bkg = nullptr;
  const int status =
      sep_background(&im, o.mesh_px, o.mesh_px, o.filter_meshes, o.filter_meshes, 0.0, &bkg);
  if (status != 0) {
    char msg[128];
    sep_get_errmsg(status, msg);
    if (bkg) sep_bkg_free(bkg);
    return fail(ErrorCode::kInternal, fmt::format("background: sep_background failed: {}", msg));
  }
  std::vector<float> level(bkg->back, bkg->back + bkg->n), rms(bkg->sigma, bkg->sigma + bkg->n);
  const int nx = bkg->nx, ny = bkg->ny;
  sep_bkg_free(bkg);
  for (std::size_t k = 0; k < level.size(); ++k)
    if (!std::isfinite(level[k]) || !std::isfinite(rms[k]))
      return fail(ErrorCode::kInvalidArgument, "background: sep_background gave a non-finite mesh");
  return Background(image.width(), image.height(), o.mesh_px, nx, ny, std::move(level),
                    std::move(rms));
}

}  // namespace

core::Status BackgroundOptions::validate() const {
  if (mesh_px < 2)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("BackgroundOptions.mesh_px = {} must be >= 2", mesh_px));
  if (filter_meshes < 1 || filter_meshes % 2 == 0)
    return fail(
        ErrorCode::kInvalidArgument,
        fmt::format("BackgroundOptions.filter_meshes = {} must be odd and >= 1", filter_meshes));
  if (sample_stride < 1 || sample_stride > mesh_px / 2)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("BackgroundOptions.sample_stride = {} must be in [1, mesh_px/2]",
                            sample_stride));
  if (!(clip_sigma >= 1.0))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("BackgroundOptions.clip_sigma = {} must be >= 1", clip_sigma));
  return core::ok();
}

Background::Background(int width, int height, int mesh_px, int nx, int ny, std::vector<float> level,
                       std::vector<float> rms)
    : width_(width),
      height_(height),
      mesh_px_(mesh_px),
      nx_(nx),
      ny_(ny),
      level_(std::move(level)),
      rms_(std::move(rms)) {
  std::vector<float> tmp = level_;
  global_level_ = median_of(tmp);
  tmp = rms_;
  global_rms_ = median_of(tmp);
  min_rms_ = rms_.empty() ? 0.0 : *std::min_element(rms_.begin(), rms_.end());
  fill_xrows();
}

Background Background::constant(int width, int height, double level_adu, double rms_adu) {
  const int m = std::max({width, height, 1});
  return Background(width, height, m, 1, 1, {float(level_adu)}, {float(rms_adu)});
}

double Background::interpolate(const std::vector<float>& g, double ix, double iy) const {
  if (g.empty()) return 0.0;
  // Mesh centres sit at (i + 0.5) * mesh_px - 0.5 (0-based), as in SEP.
  const double u = std::clamp((ix + 0.5) / mesh_px_ - 0.5, 0.0, double(nx_ - 1));
  const double v = std::clamp((iy + 0.5) / mesh_px_ - 0.5, 0.0, double(ny_ - 1));
  const int i0 = std::min(int(u), nx_ - 1), j0 = std::min(int(v), ny_ - 1);
  const int i1 = std::min(i0 + 1, nx_ - 1), j1 = std::min(j0 + 1, ny_ - 1);
  const double fu = u - i0, fv = v - j0;
  const double a = g[j0 * nx_ + i0] * (1 - fu) + g[j0 * nx_ + i1] * fu;
  const double b = g[j1 * nx_ + i0] * (1 - fu) + g[j1 * nx_ + i1] * fu;
  return a * (1 - fv) + b * fv;
}

void Background::level_span(int iy, int x0, int n, double* out) const {
  if (level_.empty()) {
    std::fill(out, out + n, 0.0);
    return;
  }
  // interpolate()'s arithmetic, the row's v terms hoisted.
  const double v = std::clamp((iy + 0.5) / mesh_px_ - 0.5, 0.0, double(ny_ - 1));
  const int j0 = std::min(int(v), ny_ - 1), j1 = std::min(j0 + 1, ny_ - 1);
  const double fv = v - j0;
  const float* g0 = level_.data() + std::size_t(j0) * nx_;
  const float* g1 = level_.data() + std::size_t(j1) * nx_;
  for (int k = 0; k < n; ++k) {
    const double u = std::clamp((x0 + k + 0.5) / mesh_px_ - 0.5, 0.0, double(nx_ - 1));
    const int i0 = std::min(int(u), nx_ - 1), i1 = std::min(i0 + 1, nx_ - 1);
    const double fu = u - i0;
    const double a = g0[i0] * (1 - fu) + g0[i1] * fu;
    const double b = g1[i0] * (1 - fu) + g1[i1] * fu;
    out[k] = a * (1 - fv) + b * fv;
  }
}

void Background::level_row(int iy, float* out) const {
  if (nx_ == 1) {
    std::fill(out, out + width_, float(level_at(0, iy)));
    return;
  }
  if (xrows_.empty()) {  // an inconsistent grid (tests): the general interpolation
    for (int x = 0; x < width_; ++x) out[x] = float(level_at(x, iy));
    return;
  }
  // Bilinear is separable: the row is the blend of the two mesh rows' x-interpolated levels
  // (xrows_), a vectorisable loop with no per-pixel division.
  const double v = std::clamp((iy + 0.5) / mesh_px_ - 0.5, 0.0, double(ny_ - 1));
  const int j0 = std::min(int(v), ny_ - 1), j1 = std::min(j0 + 1, ny_ - 1);
  const float fv = float(v - j0), gv = 1.0f - fv;
  const float* a = xrows_.data() + std::size_t(j0) * width_;
  const float* b = xrows_.data() + std::size_t(j1) * width_;
  blend_rows(out, a, b, gv, fv, width_);
}

void Background::fill_xrows() {
  if (nx_ <= 1 || level_.size() != std::size_t(nx_) * ny_) return;
  xrows_.assign(std::size_t(ny_) * width_, 0.0f);
  // Piecewise linear along x between mesh centres ((i + 0.5) m - 0.5), constant outside the
  // outer centres, for each mesh row.
  const double m = mesh_px_;
  for (int j = 0; j < ny_; ++j) {
    const float* g = level_.data() + std::size_t(j) * nx_;
    float* out = xrows_.data() + std::size_t(j) * width_;
    int ix = 0;
    for (; ix < width_ && ix <= 0.5 * m - 0.5; ++ix) out[ix] = g[0];
    for (int i = 0; i + 1 < nx_ && ix < width_; ++i) {
      const double a = g[i], b = g[i + 1], c0 = (i + 0.5) * m - 0.5, c1 = c0 + m;
      const double slope = (b - a) / m;
      for (; ix < width_ && ix <= c1; ++ix) out[ix] = float(a + slope * (ix - c0));
    }
    for (; ix < width_; ++ix) out[ix] = g[nx_ - 1];
  }
}

ImageF Background::level_map() const {
  ImageF out(width_, height_);
  for (int y = 0; y < height_; ++y) level_row(y, out.row(y).data());
  return out;
}

ImageF Background::rms_map() const {
  ImageF out(width_, height_);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) out.at(x, y) = float(rms_at(x, y));
  return out;
}

std::string Background::brief() const {
  return fmt::format("background {:.2f} ADU, rms {:.2f} ADU ({}x{} meshes of {} px)", global_level_,
                     global_rms_, nx_, ny_, mesh_px_);
}

core::Result<Background> estimate_background(const ImageF& image, const BackgroundOptions& options,
                                             const Mask* mask) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  if (image.empty()) return fail(ErrorCode::kInvalidArgument, "background: the frame is empty");
  if (mask && (mask->width() != image.width() || mask->height() != image.height()))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("background: mask is {}x{}, frame is {}x{}", mask->width(),
                            mask->height(), image.width(), image.height()));
  if (options.method == BackgroundMethod::kSep) return sep_background_of(image, options, mask);
  return mesh_background(image, options, mask);
}

namespace {
// x - x is 0 for a finite x, NaN for Inf or NaN.
inline bool finite_px(float x) {
  return x - x == 0.0f;
}
}  // namespace

LVMAGP_ROW_KERNEL int subtract_level_row(const float* __restrict in, const float* __restrict level,
                                         const std::uint8_t* __restrict mask, float* __restrict out,
                                         int n) {
  using simd::ByteBlock;
  using simd::FloatBlock;
  using simd::MaskBlock;
  constexpr int kBlock = simd::kBlock;
  const int nb = n / kBlock * kBlock;
  // Lanes: c = in - level; finite where c - c == 0 (all ones), then masked lanes cleared; the
  // output keeps c's bits where the lane is good, else 0.0f.
  MaskBlock bad = {};
  for (int b = 0; b < nb; b += kBlock) {
    FloatBlock vi, vl;
    std::memcpy(&vi, in + b, sizeof vi);
    std::memcpy(&vl, level + b, sizeof vl);
    const FloatBlock c = vi - vl;
    const MaskBlock finite = (c - c) == 0.0f;
    bad -= ~finite;  // + 1 per non-finite lane (~finite is -1 there)
    MaskBlock good = finite;
    if (mask) {
      ByteBlock m;
      std::memcpy(&m, mask + b, sizeof m);
      good &= __builtin_convertvector(m, MaskBlock) == 0;
    }
    const MaskBlock r = (MaskBlock)c & good;  // a bit cast (GNU vectors)
    std::memcpy(out + b, &r, sizeof r);
  }
  int total = 0;
  for (int v = 0; v < kBlock; ++v) total += bad[v];
  for (int x = nb; x < n; ++x) {
    const float c = in[x] - level[x];
    total += !finite_px(c);
    out[x] = finite_px(c) && !(mask && mask[x]) ? c : 0.0f;
  }
  return total;
}

ImageF to_float(const ImageU16& image) {
  ImageF out(image.width(), image.height());
  const std::uint16_t* __restrict in = image.data();
  float* __restrict o = out.data();
  const std::size_t n = image.size(), nb = n / 16 * 16;  // blocks of 16: vectorised at -O2
  for (std::size_t b = 0; b < nb; b += 16)
    for (std::size_t v = 0; v < 16; ++v) o[b + v] = float(in[b + v]);
  for (std::size_t i = nb; i < n; ++i) o[i] = float(in[i]);
  return out;
}

namespace {
LVMAGP_ROW_KERNEL void minus_scaled(const std::uint16_t* __restrict in,
                                    const float* __restrict dark, double k, float* __restrict o,
                                    std::size_t n) {
  const std::size_t nb = n / 8 * 8;  // blocks of 8: vectorised
  for (std::size_t b = 0; b < nb; b += 8)
    for (std::size_t v = 0; v < 8; ++v) o[b + v] = float(in[b + v]) - float(k * dark[b + v]);
  for (std::size_t i = nb; i < n; ++i) o[i] = float(in[i]) - float(k * dark[i]);
}
}  // namespace

ImageF to_float(const ImageU16& image, const ImageF& dark, double dark_scale) {
  if (dark.width() != image.width() || dark.height() != image.height()) return ImageF{};
  ImageF out(image.width(), image.height());
  minus_scaled(image.data(), dark.data(), dark_scale, out.data(), image.size());
  return out;
}

}  // namespace lvmagp::image
