// Benchmarks of the astrometry library: one BENCHMARK per function. Never run by CTest.
// Run: build/<dir>/bench/astrometry_bench [--benchmark_repetitions=5
// --benchmark_report_aggregates_only=true]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include <erfa.h>

#include "../tests/astrometry/solver_test_util.hpp"
#include "astrometry/astrometry_net.hpp"
#include "astrometry/catalog.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/catalog_tycho2.hpp"
#include "astrometry/hinted_solver.hpp"
#include "astrometry/pattern_match.hpp"
#include "astrometry/tracking.hpp"

namespace {

using namespace lvmagp::astrometry;

constexpr char kIndex[] = "/usr/share/astrometry/index-tycho2-07.littleendian.fits";

// ICRS direction of Galactic (l, b), in degrees.
ConeQuery galactic_cone(double l_deg, double b_deg, double radius_deg) {
  constexpr double k = std::numbers::pi / 180.0;
  double ra = 0.0;
  double dec = 0.0;
  eraG2icrs(l_deg * k, b_deg * k, &ra, &dec);
  return {ra / k, dec / k, radius_deg, 17.0};
}

// Built once per benchmark process; the catalog is immutable and shared like in the renderer.
const Catalog& combined() {
  static const std::shared_ptr<const Catalog> catalog = [] {
    auto result = simulated_sky(CatalogOptions{});
    return result ? result->catalog : nullptr;
  }();
  return *catalog;
}

void run_cone(benchmark::State& state, const Catalog& catalog, const ConeQuery& query) {
  std::size_t stars = 0;
  for (auto _ : state) {
    auto result = catalog.cone(query);
    if (!result) {
      state.SkipWithError(result.error().brief().c_str());
      return;
    }
    stars = result->size();
    benchmark::DoNotOptimize(result->data());
  }
  state.counters["stars"] = static_cast<double>(stars);
}

// A 0.5 deg cone of the default catalog (Tycho-2 + synthetic to 17) at b = +80 and b = +2.
void BM_CombinedCone_HighLatitude(benchmark::State& state) {
  run_cone(state, combined(), galactic_cone(100, 80, 0.5));
}
BENCHMARK(BM_CombinedCone_HighLatitude)->Unit(benchmark::kMicrosecond);

void BM_CombinedCone_GalacticPlane(benchmark::State& state) {
  run_cone(state, combined(), galactic_cone(100, 2, 0.5));
}
BENCHMARK(BM_CombinedCone_GalacticPlane)->Unit(benchmark::kMicrosecond);

// Tycho-2 alone (all index stars, no faint cut), 0.5 deg.
void BM_Tycho2Cone(benchmark::State& state) {
  static const auto catalog = Tycho2Catalog::open(kIndex);
  if (!catalog) {
    state.SkipWithError(catalog.error().brief().c_str());
    return;
  }
  run_cone(state, **catalog, galactic_cone(100, 30, 0.5));
}
BENCHMARK(BM_Tycho2Cone)->Unit(benchmark::kMicrosecond);

// Opening the index (startree_open maps the file).
void BM_Tycho2Open(benchmark::State& state) {
  for (auto _ : state) {
    auto catalog = Tycho2Catalog::open(kIndex);
    if (!catalog) {
      state.SkipWithError(catalog.error().brief().c_str());
      return;
    }
    benchmark::DoNotOptimize(catalog->get());
  }
}
BENCHMARK(BM_Tycho2Open)->Unit(benchmark::kMillisecond);

// ---- Plate solving (owner: solver). Star lists from the catalog through a true WCS, as in
// tests/astrometry/hinted_solver_test.cpp; extraction is excluded.

// Twenty frames around one target (random PA, parity, hint <= 0.2 deg off), as repeated
// acquisitions see them; the region index is built before timing (warm cache).
struct SolveCase {
  std::vector<ImageStar> stars;
  SolveOptions options;
  Wcs truth;
};
std::vector<SolveCase> solve_cases(double ra, double dec, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<SolveCase> cases;
  for (int i = 0; i < n; ++i) {
    testing::FrameSpec spec;
    spec.ra_deg = ra;
    spec.dec_deg = dec;
    spec.pa_deg = 360 * uni(rng);
    spec.parity = uni(rng) < 0.5 ? 1 : -1;
    spec.seeing_arcsec = 1 + 3 * uni(rng);
    spec.centroid_sigma_px = 0.05 + 0.15 * uni(rng);
    spec.mag_limit = 14 + 2.5 * uni(rng);
    auto frame = testing::make_frame(combined(), spec, seed + i);
    SolveCase c;
    c.stars = frame.stars;
    c.truth = frame.truth;
    c.options.hint = testing::offset_position(ra, dec, 0.2 * uni(rng), 360 * uni(rng));
    cases.push_back(std::move(c));
  }
  return cases;
}

// Solves the cases in turn, the region index warm; counter "failed": the fraction of solves that
// did not solve.
void time_solves(benchmark::State& state, const HintedSolver& solver,
                 const std::vector<SolveCase>& cases) {
  (void)solver.index_for(cases[0].options);
  std::size_t i = 0;
  int failed = 0;
  for (auto _ : state) {
    const auto& c = cases[i++ % cases.size()];
    auto r = solver.solve(c.stars, c.options);
    failed += (!r || !r->solved) ? 1 : 0;
    benchmark::DoNotOptimize(r);
  }
  state.counters["failed"] = benchmark::Counter(failed, benchmark::Counter::kAvgIterations);
}

void run_solves(benchmark::State& state, double ra, double dec) {
  auto solver = HintedSolver::create(std::shared_ptr<const Catalog>(&combined(), [](auto*) {}));
  if (!solver) {
    state.SkipWithError(solver.error().brief().c_str());
    return;
  }
  time_solves(state, **solver, solve_cases(ra, dec, 20, 7));
}

// Median hinted solve with the region index cached (goal < 10 ms), high and low latitude.
void BM_HintedSolve_HighLatitude(benchmark::State& state) {
  run_solves(state, 190.0, 30.0);
}
BENCHMARK(BM_HintedSolve_HighLatitude)->Unit(benchmark::kMillisecond);
void BM_HintedSolve_GalacticPlane(benchmark::State& state) {
  run_solves(state, 280.0, -5.0);
}
BENCHMARK(BM_HintedSolve_GalacticPlane)->Unit(benchmark::kMillisecond);

// The solver holding Tycho-2 alone (the default `--catalog tycho2`) on frames of a sky whose
// faint stars (synthetic, from 11.5) it does not hold: 5-10 catalog stars on the chip at b ~ -5,
// 90 % of the detections absent from the catalog. Region index warm.
void BM_HintedSolve_Tycho2Only(benchmark::State& state) {
  const testing::RealSky sky = testing::real_sky();
  if (!sky.truth) {
    state.SkipWithError("no Tycho-2 index");
    return;
  }
  auto solver = HintedSolver::create(sky.tycho2);
  if (!solver) {
    state.SkipWithError(solver.error().brief().c_str());
    return;
  }
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<SolveCase> cases;
  for (int i = 0; i < 20; ++i) {
    testing::FrameSpec spec;
    spec.ra_deg = 160.0;
    spec.dec_deg = -60.0;
    spec.pa_deg = 360 * uni(rng);
    spec.parity = uni(rng) < 0.5 ? 1 : -1;
    spec.scale_arcsec_per_px = 1.0;
    auto frame = testing::make_frame(*sky.truth, spec, 300 + i);
    SolveCase c;
    c.stars = frame.stars;
    c.options.hint = testing::offset_position(160.0, -60.0, 0.3 * uni(rng), 360 * uni(rng));
    cases.push_back(std::move(c));
  }
  time_solves(state, **solver, cases);
}
BENCHMARK(BM_HintedSolve_Tycho2Only)->Unit(benchmark::kMillisecond);

// Building the region index a 1 deg search needs (the cold part of a first solve).
void BM_SkyIndexBuild(benchmark::State& state) {
  const double dec = static_cast<double>(state.range(0));
  std::size_t quads = 0, stars = 0;
  for (auto _ : state) {
    auto index = SkyIndex::build(
        combined(), {lvmagp::core::Angle::from_deg(100.0), lvmagp::core::Angle::from_deg(dec)},
        1.53, SkyIndexOptions{0.15 * 0.308 * 0.9, 0.9 * 0.308 * 1.1, 0.33 * 0.308});
    if (!index) {
      state.SkipWithError(index.error().brief().c_str());
      return;
    }
    quads = (*index)->quads().size();
    stars = (*index)->stars().size();
  }
  state.counters["quads"] = static_cast<double>(quads);
  state.counters["stars"] = static_cast<double>(stars);
}
BENCHMARK(BM_SkyIndexBuild)->Arg(60)->Arg(-20)->Unit(benchmark::kMillisecond);

// Tracking refit: the previous WCS 3" and 0.02 deg off, reference stars prepared (goal < 1 ms).
void BM_TrackingRefit(benchmark::State& state) {
  const auto cases = solve_cases(190.0, 30.0, 1, 11);
  const auto& truth = cases[0].truth;
  auto t = truth.tan_parameters();
  t.crval_ra_deg += 3.0 / 3600.0;
  const double c = std::cos(0.02 * std::numbers::pi / 180),
               s = std::sin(0.02 * std::numbers::pi / 180);
  t.cd = {c * t.cd[0] - s * t.cd[2], c * t.cd[1] - s * t.cd[3], s * t.cd[0] + c * t.cd[2],
          s * t.cd[1] + c * t.cd[3]};
  auto previous = Wcs::tan(t);
  SolveOptions options;
  auto reference = make_tracking_reference(combined(), *previous, options);
  if (!previous || !reference) {
    state.SkipWithError("set-up failed");
    return;
  }
  int failed = 0;
  for (auto _ : state) {
    auto r = track(*reference, *previous, cases[0].stars, options);
    failed += (!r || !r->solved) ? 1 : 0;
    benchmark::DoNotOptimize(r);
  }
  state.counters["failed"] = failed;
  state.counters["stars"] = static_cast<double>(cases[0].stars.size());
}
BENCHMARK(BM_TrackingRefit)->Unit(benchmark::kMicrosecond);

}  // namespace

// ---- astrometry.net peer (owner: anet). solve-field on the same 20 frames as
// BM_HintedSolve_HighLatitude (solve_cases(190, 30, 20, 7): same star lists, same hints), with a
// 2-deg patch index built from the same catalog before timing (cached in
// $TMPDIR/lvmagp-bench-anet-index, reused across runs). Wall time (the work is in child
// processes, so CPU time of this process means nothing); median_ms is over the frames.
// hinted_median_ms: the built-in solver's median wall time on the same lists in the same run;
// ratio = median_ms / hinted_median_ms.
// Arg 0: lvmagp's defaults (solve-field's Python removelines/uniformize steps off);
// Arg 1: solve-field's stock pre-processing (--uniformize 10, line removal on).
void BM_AstrometryNetSolve_HighLatitude(benchmark::State& state) {
  const char* tmp = std::getenv("TMPDIR");
  AstrometryNetOptions options;
  options.index.cache_dir = std::string(tmp && *tmp ? tmp : "/tmp") + "/lvmagp-bench-anet-index";
  if (state.range(0) == 1) {
    options.remove_lines = true;
    options.uniformize_boxes = 10;
  }
  auto solver = AstrometryNetSolver::create(
      std::shared_ptr<const Catalog>(&combined(), [](auto*) {}), options);
  if (!solver) {
    state.SkipWithError(solver.error().brief().c_str());
    return;
  }
  const auto cases = solve_cases(190.0, 30.0, 20, 7);
  if (auto index = (*solver)->prepare_index(cases[0].options); !index) {
    state.SkipWithError(index.error().brief().c_str());
    return;
  }
  // The built-in solver on the same star lists and hints, in the same run (region index warm,
  // as the patch index is): its median wall time per solve, and solve-field's ratio to it.
  auto hinted = HintedSolver::create(std::shared_ptr<const Catalog>(&combined(), [](auto*) {}));
  std::vector<double> hinted_ms;
  if (hinted) {
    (void)(*hinted)->index_for(cases[0].options);
    for (int rep = 0; rep < 5; ++rep)
      for (const auto& c : cases) {
        const auto t0 = std::chrono::steady_clock::now();
        auto r = (*hinted)->solve(c.stars, c.options);
        hinted_ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
        benchmark::DoNotOptimize(r);
      }
    std::sort(hinted_ms.begin(), hinted_ms.end());
  }
  std::size_t i = 0;
  int failed = 0;
  std::vector<double> ms;
  for (auto _ : state) {
    const auto& c = cases[i++ % cases.size()];
    const auto t0 = std::chrono::steady_clock::now();
    auto r = (*solver)->solve(c.stars, c.options);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    failed += (!r || !r->solved) ? 1 : 0;
    benchmark::DoNotOptimize(r);
  }
  std::sort(ms.begin(), ms.end());
  state.counters["median_ms"] = ms.empty() ? 0.0 : ms[ms.size() / 2];
  state.counters["failed"] = failed;
  if (!hinted_ms.empty() && !ms.empty()) {
    const double h = hinted_ms[hinted_ms.size() / 2];
    state.counters["hinted_median_ms"] = h;
    state.counters["ratio"] = ms[ms.size() / 2] / h;
  }
}
BENCHMARK(BM_AstrometryNetSolve_HighLatitude)
    ->Arg(0)
    ->Arg(1)
    ->Iterations(20)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
