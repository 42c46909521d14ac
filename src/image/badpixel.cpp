#include "image/badpixel.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>

namespace lvmagp::image {

namespace {
using core::ErrorCode;
using core::fail;

double median_inplace(std::vector<float>& v) {
  const auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  double m = *mid;
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), mid));
  return m;
}
}  // namespace

core::Status BadPixelOptions::validate() const {
  auto bad = [](std::string what) { return fail(ErrorCode::kInvalidArgument, std::move(what)); };
  if (!(hot_sigma > 0))
    return bad(fmt::format("BadPixelOptions.hot_sigma = {} must be > 0", hot_sigma));
  if (!(cold_sigma >= 0))
    return bad(
        fmt::format("BadPixelOptions.cold_sigma = {} must be >= 0 (0 disables)", cold_sigma));
  if (!(hot_adu >= 0))
    return bad(fmt::format("BadPixelOptions.hot_adu = {} must be >= 0 (0 disables)", hot_adu));
  return core::ok();
}

std::string BadPixelMap::brief() const {
  return fmt::format(
      "bad-pixel mask: {} hot, {} cold, {} non-finite (dark median {:.2f} ADU, sigma {:.2f})",
      n_hot, n_cold, n_nonfinite, median_adu, sigma_adu);
}

core::Result<BadPixelMap> build_bad_pixel_mask(std::span<const ImageF> darks,
                                               const BadPixelOptions& o) {
  if (auto s = o.validate(); !s) return tl::unexpected(s.error());
  if (darks.empty())
    return fail(ErrorCode::kInvalidArgument, "bad-pixel mask: no dark frame given");
  const int w = darks[0].width(), h = darks[0].height();
  if (darks[0].empty()) return fail(ErrorCode::kInvalidArgument, "bad-pixel mask: dark 0 is empty");
  for (std::size_t k = 1; k < darks.size(); ++k)
    if (darks[k].width() != w || darks[k].height() != h)
      return fail(ErrorCode::kInvalidArgument,
                  fmt::format("bad-pixel mask: dark {} is {}x{}, dark 0 is {}x{}", k,
                              darks[k].width(), darks[k].height(), w, h));
  BadPixelMap out;
  out.mask = Mask(w, h, 0);
  ImageF combined(w, h);
  std::vector<float> stack(darks.size());
  for (std::size_t p = 0; p < combined.size(); ++p) {
    bool finite = true;
    for (std::size_t k = 0; k < darks.size(); ++k) {
      stack[k] = darks[k].data()[p];
      finite &= std::isfinite(stack[k]);
    }
    if (!finite) {
      out.mask.data()[p] = 1;
      ++out.n_nonfinite;
      combined.data()[p] = std::nanf("");
      continue;
    }
    combined.data()[p] = float(median_inplace(stack));
  }
  std::vector<float> vals;
  vals.reserve(combined.size());
  for (float v : combined.pixels())
    if (std::isfinite(v)) vals.push_back(v);
  if (vals.empty())
    return fail(ErrorCode::kInvalidArgument, "bad-pixel mask: no finite dark pixel");
  out.median_adu = median_inplace(vals);
  for (float& v : vals) v = std::abs(v - float(out.median_adu));
  out.sigma_adu = 1.4826 * median_inplace(vals);
  const double hot_lim = std::min(
      out.median_adu + o.hot_sigma * out.sigma_adu,
      o.hot_adu > 0 ? out.median_adu + o.hot_adu : std::numeric_limits<double>::infinity());
  const double cold_lim = o.cold_sigma > 0 ? out.median_adu - o.cold_sigma * out.sigma_adu
                                           : -std::numeric_limits<double>::infinity();
  for (std::size_t p = 0; p < combined.size(); ++p) {
    const float v = combined.data()[p];
    if (!std::isfinite(v)) continue;
    if (v > hot_lim) {
      out.mask.data()[p] = 1;
      ++out.n_hot;
    } else if (v < cold_lim) {
      out.mask.data()[p] = 1;
      ++out.n_cold;
    }
  }
  return out;
}

}  // namespace lvmagp::image
