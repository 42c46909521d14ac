#include "web/frame_png.hpp"

#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <fmt/format.h>

namespace lvmagp::web {

namespace {

using core::ErrorCode;

// Means of f x f blocks (a partial block at the right or bottom edge is left out); a pixel that is
// not finite counts as 0.
image::ImageF block_average(const image::ImageF& in, int f) {
  const int w = std::max(in.width() / f, 1);
  const int h = std::max(in.height() / f, 1);
  image::ImageF out(w, h);
  std::vector<float> sums(static_cast<std::size_t>(w));
  for (int y = 0; y < h; ++y) {
    std::fill(sums.begin(), sums.end(), 0.0f);
    for (int sy = y * f; sy < std::min((y + 1) * f, in.height()); ++sy) {
      const float* row = in.data() + static_cast<std::size_t>(sy) * in.width();
      for (int x = 0; x < w; ++x)
        for (int dx = 0; dx < f && x * f + dx < in.width(); ++dx) {
          const float v = row[x * f + dx];
          sums[x] += std::isfinite(v) ? v : 0.0f;
        }
    }
    for (int x = 0; x < w; ++x) out.at(x, y) = sums[x] / static_cast<float>(f * f);
  }
  return out;
}

// At most ~20000 of the image's finite pixels, evenly spaced, sorted: its quantiles.
std::vector<float> sorted_sample(const image::ImageF& img) {
  const std::size_t n = static_cast<std::size_t>(img.width()) * img.height();
  const std::size_t step = std::max<std::size_t>(1, n / 20000);
  std::vector<float> sample;
  sample.reserve(n / step + 1);
  for (std::size_t i = 0; i < n; i += step)
    if (std::isfinite(img.data()[i])) sample.push_back(img.data()[i]);
  std::sort(sample.begin(), sample.end());
  return sample;
}

// The q-quantile of a sorted sample (0 for an empty one).
double quantile(const std::vector<float>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  return sorted[static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1))];
}

void append_bytes(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  out->append(reinterpret_cast<const char*>(data), length);
}

core::Result<std::string> encode_grey8(const std::vector<std::uint8_t>& pixels, int w, int h) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (png == nullptr) return core::fail(ErrorCode::kInternal, "libpng: cannot create a writer");
  png_infop info = png_create_info_struct(png);
  std::string out;
  std::vector<png_const_bytep> rows(static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y) rows[y] = pixels.data() + static_cast<std::size_t>(y) * w;
  // libpng reports errors by longjmp: nothing with a destructor is created after this point.
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return core::fail(ErrorCode::kInternal, "libpng: cannot create the image header");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return core::fail(ErrorCode::kInternal, "libpng failed to encode the frame");
  }
  png_set_write_fn(png, &out, append_bytes, nullptr);
  png_set_IHDR(png, info, static_cast<png_uint_32>(w), static_cast<png_uint_32>(h), 8,
               PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  // Speed over size: a frame is served once and read on a local network.
  png_set_compression_level(png, 1);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_write_info(png, info);
  png_write_rows(png, const_cast<png_bytepp>(rows.data()), static_cast<png_uint_32>(h));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

}  // namespace

core::Result<FramePng> render_frame_png(const image::ImageF& frame, int max_width) {
  if (frame.width() < 1 || frame.height() < 1)
    return core::fail(ErrorCode::kInvalidArgument, "render_frame_png: the frame is empty");
  if (max_width < 1)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("render_frame_png: max_width = {} must be >= 1", max_width));
  const int f = (frame.width() + max_width - 1) / max_width;
  image::ImageF binned;
  if (f > 1) binned = block_average(frame, f);
  const image::ImageF& small = f > 1 ? binned : frame;
  // The sky and its noise (from the quartiles: sigma = IQR / 1.349 for Gaussian noise): black
  // 2 sigma below the sky, white at the brightest 0.1 % or 50 sigma above it, whichever is higher.
  const std::vector<float> sample = sorted_sample(small);
  const double sky = quantile(sample, 0.5);
  const double sigma = std::max((quantile(sample, 0.75) - quantile(sample, 0.25)) / 1.349, 1e-6);
  const double lo = sky - 2.0 * sigma;
  const double hi = std::max(quantile(sample, 0.999), sky + 50.0 * sigma);
  // asinh: linear near the sky, logarithmic in the stars; beta sets where it turns.
  // Through a table of 4096 steps of u = (v - lo) / (hi - lo): finer than the 256 grey levels.
  constexpr double kBeta = 8.0;
  constexpr int kSteps = 4096;
  std::array<std::uint8_t, kSteps + 1> table{};
  for (int k = 0; k <= kSteps; ++k)
    table[k] = static_cast<std::uint8_t>(
        std::lround(255.0 * std::asinh(kBeta * k / kSteps) / std::asinh(kBeta)));
  const float scale = static_cast<float>(kSteps / (hi - lo));
  const float offset = static_cast<float>(lo);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(small.width()) * small.height());
  for (std::size_t i = 0; i < px.size(); ++i) {
    float k = std::clamp((small.data()[i] - offset) * scale, 0.0f, float{kSteps});
    if (!(k >= 0.0f)) k = 0.0f;  // NaN: std::clamp passes it through
    px[i] = table[static_cast<int>(k)];
  }
  auto png = encode_grey8(px, small.width(), small.height());
  if (!png) return tl::unexpected(png.error());
  return FramePng{std::move(*png), small.width(), small.height(), f};
}

}  // namespace lvmagp::web
