// Benchmarks of the sky renderer: a full 1600x1100 LVM guide frame with ~100 stars, noisy and
// noiseless, and the per-frame PSF table. Run with --benchmark_repetitions=N
// --benchmark_report_aggregates_only=true for medians (bench/run.sh does).
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "sim/renderer.hpp"

namespace lvmagp::sim {
namespace {

// ~100 stars spread over the chip with a field-like magnitude distribution (N ~ 10^(0.35 m)
// between 9 and 17), deterministic.
class BenchCatalog final : public astrometry::Catalog {
 public:
  BenchCatalog(double ra, double dec, int n) {
    Rng rng(2024);
    for (int i = 0; i < n; ++i) {
      // Inside a 0.25 x 0.17 deg box around the centre (the chip is 0.448 x 0.308 deg).
      const double dx = (rng.uniform() - 0.5) * 0.44, dy = (rng.uniform() - 0.5) * 0.30;
      const double u = rng.uniform();
      const double mag =
          17.0 + std::log10(u * (1 - std::pow(10, -0.35 * 8)) + std::pow(10, -0.35 * 8)) / 0.35;
      stars_.push_back({static_cast<std::uint64_t>(i + 1),
                        ra + dx / std::cos(dec * std::numbers::pi / 180.0), dec + dy, 0, 0, mag});
    }
  }
  core::Result<std::vector<astrometry::CatalogStar>> cone(
      const astrometry::ConeQuery&) const override {
    return stars_;
  }
  std::string name() const override { return "bench"; }

 private:
  std::vector<astrometry::CatalogStar> stars_;
};

void render_frame(benchmark::State& state, bool noiseless, double focus_dt) {
  auto renderer = Renderer::create(CameraModel{});
  const BenchCatalog catalog(150.0, -30.0, 100);
  const Pointing pointing{
      {core::Angle::from_deg(150.0), core::Angle::from_deg(-30.0)}, core::Angle::from_deg(12.0), 1};
  RenderOptions options;
  options.noiseless = noiseless;
  options.focus_offset_dt = focus_dt;
  Rng rng(1);
  int on_chip = 0;
  for (auto _ : state) {
    auto frame = renderer->render(catalog, pointing, options, std::nullopt, rng);
    if (!frame) {
      state.SkipWithError(frame.error().brief().c_str());
      break;
    }
    on_chip = static_cast<int>(frame->truth.size());
    benchmark::DoNotOptimize(frame->image.data());
    benchmark::DoNotOptimize(frame->expected_adu.data());
  }
  state.counters["stars_on_chip"] = on_chip;
}

void BM_RenderFrameNoisy(benchmark::State& state) {
  render_frame(state, false, 0.0);
}
void BM_RenderFrameNoiseless(benchmark::State& state) {
  render_frame(state, true, 0.0);
}
void BM_RenderFrameNoisyDefocus2DT(benchmark::State& state) {
  render_frame(state, false, 2.0);
}

void BM_PsfBuild(benchmark::State& state) {
  PsfOptions options;
  options.fwhm_px = 2.0 / 1.009;
  options.defocus_diameter_px = static_cast<double>(state.range(0));
  for (auto _ : state) {
    auto psf = PixelPsf::build(options);
    benchmark::DoNotOptimize(psf);
  }
}

BENCHMARK(BM_RenderFrameNoisy)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFrameNoiseless)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFrameNoisyDefocus2DT)->Unit(benchmark::kMillisecond);
// Defocus disc diameters in px: focused, 1 DT (4.9 px at 500 um/DT, f/11.43), 4 DT (19.4 px).
BENCHMARK(BM_PsfBuild)->Arg(0)->Arg(5)->Arg(19)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lvmagp::sim

BENCHMARK_MAIN();
