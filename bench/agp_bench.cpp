// agp benchmarks: the per-frame guide computation of full mode on both cameras of sci (detect,
// match to the catalog through the previous WCS, one full-frame guide fit), goal < 20 ms; and
// one acquisition's solve of both frames (hinted solve per camera + full-frame TAN fit).
// Frames come from the simulated observatory on a virtual clock (rendering is not timed).
#include <benchmark/benchmark.h>

#include <asio/co_spawn.hpp>
#include <cstdio>
#include <exception>

#include "agp/autofocus.hpp"
#include "agp/unit_impl.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "core/observed.hpp"
#include "devices/sim_drivers.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {

using namespace lvmagp;

struct Setup {
  core::VirtualClock clock{core::Time::from_iso("2026-12-13T04:00:00Z")->to_time_point().value()};
  actor::Executor ex{clock};
  std::shared_ptr<const astrometry::Catalog> catalog;
  std::unique_ptr<sim::SimulatedObservatory> obs;
  std::unique_ptr<agp::TelescopeUnit> unit;
  std::vector<devices::Frame> frames;
  std::array<double, 2> ref{2501.0, 1001.0};
  agp::FieldSolution field;
  std::optional<astrometry::Wcs> reference_wcs;
  std::vector<astrometry::TrackingReference> refs;
  std::vector<astrometry::Wcs> wcs;
  bool ok = false;

  template <class T>
  T run(asio::awaitable<T> op) {
    std::optional<T> out;
    asio::co_spawn(ex.io(), std::move(op), [&](std::exception_ptr, T v) { out = std::move(v); });
    for (int i = 0; i < 2000 && !out; ++i)
      ex.run_virtual(clock, clock.now() + std::chrono::seconds(1));
    return std::move(*out);
  }

  Setup() {
    catalog = *astrometry::SyntheticCatalog::create({});
    obs = std::move(
        *sim::SimulatedObservatory::create(core::default_observatory_config(), {}, clock, catalog));
    auto d = devices::make_sim_devices(*obs, ex, "sci");
    auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog);
    unit =
        std::move(*agp::TelescopeUnit::create(std::move(*d), obs->config(), ex, *solver, catalog));
    const core::Site site = core::lco();
    auto target =
        core::observed_to_icrs(core::AzAlt{core::Angle::from_deg(200), core::Angle::from_deg(60)},
                               *core::Time::from_time_point(clock.now() + std::chrono::seconds(30)),
                               site, core::ObservingConditions::for_site(site));
    agp::AcquireRequest req;
    req.target = *target;
    auto acq = run(unit->acquire(req));
    if (!acq) {
      std::fprintf(stderr, "acquisition failed: %s\n", acq.error().brief().c_str());
      return;
    }
    // Focus first (the focuser starts at home, ~1.6 DT from the best focus: 6" stars).
    auto focus = run(agp::autofocus(*unit, agp::AutofocusRequest{}));
    if (!focus) {
      std::fprintf(stderr, "autofocus failed: %s\n", focus.error().brief().c_str());
      return;
    }
    auto fr = run(unit->expose_all({5.0, devices::ImageType::kObject}));
    for (auto& f : fr)
      if (f) frames.push_back(std::move(*f));
    field = unit->solve_field(frames, ref);
    if (!field.solved || frames.size() != 2) {
      std::fprintf(stderr, "setup: %zu frames, field solved %d: %s\n", frames.size(),
                   static_cast<int>(field.solved), field.reason.c_str());
      return;
    }
    reference_wcs =
        *astrometry::Wcs::from_pointing(*target, ref[0], ref[1], field.scale_arcsec_per_px,
                                        core::Angle::from_deg(0.0), field.parity);
    // Each camera's WCS from its own solve (what the guide loop keeps between frames).
    auto& impl = impl_of();
    for (auto& f : frames) {
      auto cm = impl.solve_camera(f, unit->calibrated(f), unit->mask(f.camera));
      if (!cm.solution.solved) {
        std::fprintf(stderr, "setup: camera %s not solved: %s\n", f.camera.c_str(),
                     cm.solution.reason.c_str());
        return;
      }
      wcs.push_back(*cm.wcs);
      refs.push_back(*astrometry::make_tracking_reference(
          *catalog, *cm.wcs, impl.solve_options(impl.placements[cm.index])));
    }
    ok = true;
  }
  agp::UnitImpl& impl_of() { return unit->impl(); }
};

Setup& setup() {
  static Setup s;
  return s;
}

// Per guide frame, full mode, both cameras: detect + catalog match through the previous WCS
// (per camera) + one full-frame guide fit. Goal < 20 ms.
void BM_FullModeGuideFrame(benchmark::State& state) {
  Setup& s = setup();
  if (!s.ok) {
    state.SkipWithError("setup failed (acquisition or solve)");
    return;
  }
  auto& impl = s.impl_of();
  for (auto _ : state) {
    std::vector<agp::UnitImpl::CameraMatches> cams;
    for (std::size_t i = 0; i < s.frames.size(); ++i)
      cams.push_back(
          agp::track_camera(*s.unit, impl, s.frames[i], static_cast<int>(i), s.wcs[i], &s.refs[i]));
    auto sol = agp::fit_guide(impl, cams, *s.reference_wcs, s.ref);
    if (!sol) state.SkipWithError(sol.error().message.c_str());
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK(BM_FullModeGuideFrame)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

// One acquisition solve of both frames (hinted solve per camera, one full-frame TAN fit).
void BM_AcquisitionSolveField(benchmark::State& state) {
  Setup& s = setup();
  if (!s.ok) {
    state.SkipWithError("setup failed (acquisition or solve)");
    return;
  }
  for (auto _ : state) {
    auto f = s.unit->solve_field(s.frames, s.ref);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_AcquisitionSolveField)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

}  // namespace

BENCHMARK_MAIN();
