// FITS write/read of one 1600 x 1100 guide-camera frame (uint16: sky ~1000 ADU with noise and a
// few hundred stars), plain and RICE_1, and the lvmcam RAW/PROC layout. The peer is cfitsio
// called directly (create, write, close; open, read, close) on the same frame, so the ratio is
// the cost of the wrapper (header cards, HDU listing, truncation check, temporary file + rename).
#include <benchmark/benchmark.h>
#include <fitsio.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "image/fits.hpp"

namespace {

using namespace lvmagp::image;

constexpr int kWidth = 1600;
constexpr int kHeight = 1100;

const ImageU16& frame() {
  static const ImageU16 image = [] {
    ImageU16 img(kWidth, kHeight);
    std::mt19937 rng(42);
    std::normal_distribution<double> noise(1000.0, 15.0);
    for (auto& p : img.pixels()) p = static_cast<std::uint16_t>(std::lround(noise(rng)));
    std::uniform_real_distribution<double> pos(10, kWidth - 10), flux(500, 30000);
    for (int s = 0; s < 300; ++s) {
      const double cx = pos(rng), cy = std::fmod(pos(rng), kHeight - 20) + 10, f = flux(rng);
      for (int y = int(cy) - 6; y <= int(cy) + 6; ++y) {
        for (int x = int(cx) - 6; x <= int(cx) + 6; ++x) {
          const double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
          const double v = img.at(x, y) + f * std::exp(-r2 / (2 * 1.5 * 1.5));
          img.at(x, y) = static_cast<std::uint16_t>(std::min(v, 65535.0));
        }
      }
    }
    return img;
  }();
  return image;
}

Header camera_header() {
  Header h;
  h.set("CAMNAME", "east");
  h.set("EXPTIME", 5.0);
  h.set("GAIN", 5.0);
  h.set("PIXSCALE", 1.009);
  for (int i = 0; i < 40; ++i) h.set("KEY" + std::to_string(i), i * 1.5);
  return h;
}

std::string scratch(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("lvmagp_image_bench_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

void BM_WriteFits(benchmark::State& state) {
  FitsWriteOptions options;
  options.overwrite = true;
  options.compression = state.range(0) ? FitsCompression::kRice1 : FitsCompression::kNone;
  const std::string path = scratch("write.fits");
  const Header header = camera_header();
  for (auto _ : state) {
    auto st = write_fits(path, frame(), header, options);
    if (!st) state.SkipWithError(st.error().message.c_str());
  }
  state.counters["MB_file"] = std::filesystem::file_size(path) / 1e6;
  std::filesystem::remove(path);
}
BENCHMARK(BM_WriteFits)->Arg(0)->Arg(1)->ArgName("rice")->Unit(benchmark::kMillisecond);

void BM_ReadFits(benchmark::State& state) {
  FitsWriteOptions options;
  options.overwrite = true;
  options.compression = state.range(0) ? FitsCompression::kRice1 : FitsCompression::kNone;
  const std::string path = scratch("read.fits");
  (void)write_fits(path, frame(), camera_header(), options);
  for (auto _ : state) {
    auto image = read_fits_image(path);
    if (!image) state.SkipWithError(image.error().message.c_str());
    benchmark::DoNotOptimize(image);
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReadFits)->Arg(0)->Arg(1)->ArgName("rice")->Unit(benchmark::kMillisecond);

void BM_WriteReadLvmcam(benchmark::State& state) {
  const std::string path = scratch("lvmcam.fits");
  Header proc;
  proc.set("SOLVED", false);
  for (auto _ : state) {
    auto st = write_lvmcam_fits(path, frame(), camera_header(), proc, true);
    auto image = read_fits_image(path, "RAW");
    if (!st || !image) state.SkipWithError("lvmcam write/read failed");
    benchmark::DoNotOptimize(image);
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_WriteReadLvmcam)->Unit(benchmark::kMillisecond);

// Peer: the same frame through bare cfitsio calls, no header cards beyond the structural ones.
void BM_PeerCfitsioWrite(benchmark::State& state) {
  const std::string path = scratch("peer.fits");
  for (auto _ : state) {
    std::filesystem::remove(path);
    fitsfile* f = nullptr;
    int status = 0;
    long naxes[2] = {kWidth, kHeight};
    fits_create_diskfile(&f, path.c_str(), &status);
    if (state.range(0)) fits_set_compression_type(f, RICE_1, &status);
    fits_create_img(f, USHORT_IMG, 2, naxes, &status);
    fits_write_img(f, TUSHORT, 1, frame().size(), const_cast<std::uint16_t*>(frame().data()),
                   &status);
    fits_close_file(f, &status);
    if (status) state.SkipWithError("cfitsio write failed");
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_PeerCfitsioWrite)->Arg(0)->Arg(1)->ArgName("rice")->Unit(benchmark::kMillisecond);

void BM_PeerCfitsioRead(benchmark::State& state) {
  FitsWriteOptions options;
  options.overwrite = true;
  options.compression = state.range(0) ? FitsCompression::kRice1 : FitsCompression::kNone;
  const std::string path = scratch("peer_read.fits");
  (void)write_fits(path, frame(), Header{}, options);
  std::vector<float> pixels(frame().size());
  for (auto _ : state) {
    fitsfile* f = nullptr;
    int status = 0, type = 0, any = 0;
    fits_open_diskfile(&f, path.c_str(), READONLY, &status);
    if (state.range(0)) fits_movabs_hdu(f, 2, &type, &status);
    fits_read_img(f, TFLOAT, 1, pixels.size(), nullptr, pixels.data(), &any, &status);
    fits_close_file(f, &status);
    if (status) state.SkipWithError("cfitsio read failed");
    benchmark::DoNotOptimize(pixels.data());
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_PeerCfitsioRead)->Arg(0)->Arg(1)->ArgName("rice")->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
