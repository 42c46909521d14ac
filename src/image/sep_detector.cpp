#include "image/sep_detector.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
extern "C" {
#include <sep.h>
}

namespace lvmagp::image {

namespace {
using core::ErrorCode;
using core::fail;

// True when pixel (ix, iy) stands alone: every good in-frame 4-neighbour is, above the local
// background, below 0.2 of the pixel's own excess (a hot pixel, not a star of FWHM >= 1.5 px).
bool lone_pixel(const ImageF& image, const Background& bkg, const Mask* mask, int ix, int iy) {
  const double level = bkg.level_at(ix, iy);
  const double peak = image.at(ix, iy) - level;
  if (!(peak > 0)) return false;
  constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
  int n = 0;
  for (int k = 0; k < 4; ++k) {
    const int x = ix + kDx[k], y = iy + kDy[k];
    if (x < 0 || y < 0 || x >= image.width() || y >= image.height()) continue;
    if (mask && mask->at(x, y)) continue;
    const double v = image.at(x, y) - level;
    if (!std::isfinite(v)) continue;
    if (v >= 0.2 * peak) return false;
    ++n;
  }
  return n > 0;
}

// Owns a sep_catalog (freed on every path).
struct CatalogDeleter {
  void operator()(sep_catalog* c) const { sep_catalog_free(c); }
};
}  // namespace

core::Status SepOptions::validate() const {
  auto bad = [](std::string what) { return fail(ErrorCode::kInvalidArgument, std::move(what)); };
  if (!(threshold_sigma > 0.0))
    return bad(fmt::format("SepOptions.threshold_sigma = {} must be > 0", threshold_sigma));
  if (min_area < 1) return bad(fmt::format("SepOptions.min_area = {} must be >= 1", min_area));
  if (deblend_nthresh < 1)
    return bad(fmt::format("SepOptions.deblend_nthresh = {} must be >= 1", deblend_nthresh));
  if (!(deblend_cont >= 0.0 && deblend_cont <= 1.0))
    return bad(fmt::format("SepOptions.deblend_cont = {} must be in [0, 1]", deblend_cont));
  if (!(clean_param > 0.0))
    return bad(fmt::format("SepOptions.clean_param = {} must be > 0", clean_param));
  if (auto s = shape.validate(); !s) return bad("SepOptions.shape: " + s.error().message);
  return core::ok();
}

core::Result<DetectionList> SepDetector::detect(const ImageF& image, const Background& bkg,
                                                const Mask* mask) const {
  if (auto s = options_.validate(); !s) return tl::unexpected(s.error());
  const int w = image.width(), h = image.height();
  if (bkg.width() != w || bkg.height() != h)
    return fail(ErrorCode::kInvalidArgument, fmt::format("sep: background is {}x{}, frame is {}x{}",
                                                         bkg.width(), bkg.height(), w, h));
  if (mask && (mask->width() != w || mask->height() != h))
    return fail(ErrorCode::kInvalidArgument, fmt::format("sep: mask is {}x{}, frame is {}x{}",
                                                         mask->width(), mask->height(), w, h));
  DetectionList result;
  const double rms = bkg.global_rms_adu();
  if (image.empty() || !(rms > 0.0)) return result;  // a flat frame has no stars
  // Background-subtracted copy (vectorised rows); non-finite pixels become 0 and masked: the
  // caller's mask is passed as is unless the frame has non-finite pixels.
  ImageF sub(w, h);
  std::vector<float> levels(w);
  int nonfinite = 0;
  for (int y = 0; y < h; ++y) {
    bkg.level_row(y, levels.data());
    nonfinite += subtract_level_row(image.row(y).data(), levels.data(),
                                    mask ? mask->row(y).data() : nullptr, sub.row(y).data(), w);
  }
  Mask bad;
  const std::uint8_t* sep_mask = mask ? mask->data() : nullptr;
  if (nonfinite > 0) {
    bad = Mask(w, h, 0);
    const auto in = image.pixels();
    auto b = bad.pixels();
    for (std::size_t k = 0; k < in.size(); ++k)
      b[k] = !std::isfinite(in[k]) || (mask && mask->pixels()[k]) ? 1 : 0;
    sep_mask = bad.data();
  }
  sep_image im{};
  im.data = sub.data();
  im.dtype = SEP_TFLOAT;
  im.mask = sep_mask;
  im.mdtype = SEP_TBYTE;
  im.w = w;
  im.h = h;
  im.noiseval = rms;
  im.noise_type = SEP_NOISE_STDDEV;
  im.gain = 0.0;
  im.maskthresh = 0.0;
  static constexpr float kConv[9] = {1, 2, 1, 2, 4, 2, 1, 2, 1};
  sep_catalog* raw = nullptr;
  // SEP normalizes the kernel by sum |k| (all positive here): white noise of rms through it has
  // rms * sqrt(sum k^2) / sum k.
  double filter_gain = 1.0;
  if (options_.filter && !options_.sextractor_threshold) {
    double sum = 0.0, sum2 = 0.0;
    for (float k : kConv) {
      sum += k;
      sum2 += double(k) * k;
    }
    filter_gain = std::sqrt(sum2) / sum;
  }
  const int status = sep_extract(&im, float(options_.threshold_sigma * filter_gain), SEP_THRESH_REL,
                                 options_.min_area, options_.filter ? kConv : nullptr, 3, 3,
                                 SEP_FILTER_CONV, options_.deblend_nthresh, options_.deblend_cont,
                                 options_.clean ? 1 : 0, options_.clean_param, &raw);
  std::unique_ptr<sep_catalog, CatalogDeleter> cat(raw);
  if (status != 0) {
    char msg[128] = {0};
    char detail[512] = {0};
    sep_get_errmsg(status, msg);
    sep_get_errdetail(detail);
    return fail(ErrorCode::kInternal, fmt::format("sep: sep_extract failed: {} {}", msg, detail));
  }
  const DaofindKernel kernel(options_.shape);
  for (int k = 0; k < cat->nobj; ++k) {
    Detection d;
    const int px = cat->xpeak[k], py = cat->ypeak[k];
    const bool have_stats = kernel.measure(image, bkg, mask, px, py, d);
    if (have_stats && options_.reject_hot_pixels) {
      const int why = daofind_reject_reason(d, options_.shape, kernel);
      if (why == 1) {
        ++result.n_rejected_sharp;
        continue;
      }
      if (why == 3) {
        ++result.n_rejected_peak;
        continue;
      }
    }
    if (!have_stats && options_.reject_hot_pixels && lone_pixel(image, bkg, mask, px, py)) {
      // Too near the edge for DAOFIND's statistics: a peak whose in-frame 4-neighbours all stay
      // below a fifth of it is a hot pixel (a Gaussian star's neighbours 1 px out sit at
      // exp(-1 / (2 sigma^2)) of its peak: 0.29 at FWHM 1.5 px, 0.84 at 4 px; below 0.2 only
      // for FWHM < 1.3 px, under LVM's sampling).
      ++result.n_rejected_sharp;
      continue;
    }
    if (!have_stats) {
      d = Detection{};
      d.peak_ix = px;
      d.peak_iy = py;
      d.background_adu = bkg.level_at(px, py);
      d.snr = cat->peak[k] / rms;
      d.sharpness = std::numeric_limits<double>::quiet_NaN();
      d.flags |= kDetectionTruncated;
    }
    // SEP positions are 0-based: FITS = SEP + 1.
    d.x_px = to_fits(cat->x[k]);
    d.y_px = to_fits(cat->y[k]);
    d.peak_above_bkg_adu = cat->peak[k];
    d.peak_adu = cat->peak[k] + d.background_adu;
    d.flux_adu = cat->flux[k];
    d.npix = cat->tnpix[k];
    if (cat->flag[k] & SEP_OBJ_MERGED) d.flags |= kDetectionDeblended;
    if (cat->flag[k] & SEP_OBJ_TRUNC) d.flags |= kDetectionTruncated;
    result.stars.push_back(d);
  }
  std::stable_sort(result.stars.begin(), result.stars.end(),
                   [](const Detection& a, const Detection& b) { return a.snr > b.snr; });
  return result;
}

}  // namespace lvmagp::image
