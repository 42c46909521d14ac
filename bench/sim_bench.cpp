// Benchmarks of the sky renderer: a full 1600x1100 LVM guide frame with ~100 stars, noisy and
// noiseless, and the per-frame PSF table. Run with --benchmark_repetitions=N
// --benchmark_report_aggregates_only=true for medians (bench/run.sh does).
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "core/observed.hpp"
#include "sim/observatory.hpp"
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

// The same frame from the lco world's camera as built: warm columns, the flat field and
// vignetting (the per-pixel noise pass), cosmic rays, a satellite trail in every frame and ten
// nebula clouds over the chip. Its ratio to BM_RenderFrameNoisy is the cost of those effects.
void BM_RenderFrameNoisyLcoEffects(benchmark::State& state) {
  CameraModel camera;
  camera.warm_column_count = 4;
  camera.prnu_rms = 0.01;
  camera.vignetting_at_far_corner = 0.1;
  camera.optical_axis_px = std::array<double, 2>{-900.0, 550.0};
  auto renderer = Renderer::create(camera);
  const BenchCatalog catalog(150.0, -30.0, 100);
  const Pointing pointing{
      {core::Angle::from_deg(150.0), core::Angle::from_deg(-30.0)}, core::Angle::from_deg(12.0), 1};
  RenderOptions options;
  options.cosmic_ray_rate_per_cm2_s = 0.04;
  options.satellite_trails_per_hour = 3600.0 / options.exposure_s;
  for (int k = 0; k < 10; ++k)
    options.nebula.push_back(
        {150.0 + 0.03 * (k - 5), -30.0 + 0.02 * (k % 4), 60.0 + 20.0 * k, 20.0});
  Rng rng(1);
  for (auto _ : state) {
    auto frame = renderer->render(catalog, pointing, options, std::nullopt, rng);
    if (!frame) {
      state.SkipWithError(frame.error().brief().c_str());
      break;
    }
    benchmark::DoNotOptimize(frame->image.data());
  }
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
BENCHMARK(BM_RenderFrameNoisyLcoEffects)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFrameNoiseless)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFrameNoisyDefocus2DT)->Unit(benchmark::kMillisecond);
// Defocus disc diameters in px: focused, 1 DT (4.9 px at 500 um/DT, f/11.43), 4 DT (19.4 px).
BENCHMARK(BM_PsfBuild)->Arg(0)->Arg(5)->Arg(19)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lvmagp::sim

// ---------------------------------------------------------------------------------------------
// The simulated observatory (owner: observatory): 4 mounts tracking, 3 K-mirrors derotating,
// 7 cameras exposing 3 s frames back to back, every instrument's status read once per virtual
// second (lvmpwi's 1 s broadcast). Each benchmark reports cpu_s_per_virtual_s: CPU seconds per
// simulated second (Google Benchmark's rate over CPU time, inverted).
namespace lvmagp::sim {
namespace {

struct BenchObservatory {
  core::VirtualClock clock;
  std::unique_ptr<SimulatedObservatory> obs;
  BenchObservatory() : clock(*(*core::Time::from_iso("2026-12-13T04:00:00Z")).to_time_point()) {
    auto catalog = astrometry::simulated_sky({});
    SimulatedObservatoryOptions o;
    auto created = SimulatedObservatory::create(core::default_observatory_config(), o, clock,
                                                catalog ? catalog->catalog : nullptr);
    if (!created) return;
    obs = std::move(*created);
    // Four fields 20 deg apart in azimuth, 55 deg up; K-mirrors derotating.
    double az = 60.0;
    for (const std::string& name : obs->telescope_names()) {
      TelescopeSim& t = **obs->telescope(name);
      auto when = core::Time::from_time_point(clock.now());
      auto target = core::observed_to_icrs(
          core::AzAlt{core::Angle::from_deg(az), core::Angle::from_deg(55.0)}, *when, core::lco(),
          core::ObservingConditions::for_site(core::lco()));
      az += 20.0;
      if (target) (void)t.mount->goto_ra_dec_j2000(*target);
    }
    clock.advance_by(std::chrono::seconds(60));
    for (const std::string& name : obs->telescope_names()) {
      TelescopeSim& t = **obs->telescope(name);
      const core::SkyPosition target = *t.mount->status().target_j2000;
      if (t.kmirror) (void)t.kmirror->slew_start(target.ra.hours(), target.dec.deg(), 0.0);
    }
    clock.advance_by(std::chrono::seconds(120));
  }

  // One virtual second: status of every device; a new 3 s exposure on every idle camera
  // (rendering the finished one if `render`).
  int tick(bool render) {
    int frames = 0;
    clock.advance_by(std::chrono::seconds(1));
    for (const std::string& name : obs->telescope_names()) {
      TelescopeSim& t = **obs->telescope(name);
      benchmark::DoNotOptimize(t.mount->status());
      benchmark::DoNotOptimize(t.focuser->status());
      if (t.kmirror) benchmark::DoNotOptimize(t.kmirror->status());
      if (t.fiber_selector) benchmark::DoNotOptimize(t.fiber_selector->status());
      for (auto& [cam, camera] : t.cameras) {
        const CameraState st = camera->status().state;
        if (st == CameraState::kIntegrating || st == CameraState::kReading) continue;
        if (st == CameraState::kDone && render) {
          auto frame = camera->read_frame();
          if (frame) {
            benchmark::DoNotOptimize(frame->image.data());
            ++frames;
          }
        }
        (void)camera->expose(2.5);  // + 0.5 s read-out: one frame every 3 s
      }
    }
    return frames;
  }
};

void BM_ObservatoryVirtualHourNoRender(benchmark::State& state) {
  BenchObservatory b;
  if (!b.obs) {
    state.SkipWithError("observatory not created");
    return;
  }
  for (auto _ : state) {
    for (int s = 0; s < 3600; ++s) b.tick(false);
  }
  state.counters["cpu_s_per_virtual_s"] = benchmark::Counter(
      3600.0, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_ObservatoryVirtualMinuteWithFrames(benchmark::State& state) {
  BenchObservatory b;
  if (!b.obs) {
    state.SkipWithError("observatory not created");
    return;
  }
  int frames = 0;
  for (auto _ : state) {
    for (int s = 0; s < 60; ++s) frames += b.tick(true);
  }
  state.counters["cpu_s_per_virtual_s"] = benchmark::Counter(
      60.0, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["frames_per_iteration"] =
      static_cast<double>(frames) / static_cast<double>(state.iterations());
}

BENCHMARK(BM_ObservatoryVirtualHourNoRender)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_ObservatoryVirtualMinuteWithFrames)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace
}  // namespace lvmagp::sim

BENCHMARK_MAIN();
