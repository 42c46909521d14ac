// Benchmarks of the astrometry library: one BENCHMARK per function. Never run by CTest.
// Run: build/<dir>/bench/astrometry_bench [--benchmark_repetitions=5
// --benchmark_report_aggregates_only=true]
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <numbers>

#include <erfa.h>

#include "astrometry/catalog.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "astrometry/catalog_tycho2.hpp"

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
    auto result = default_catalog(CatalogOptions{});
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

}  // namespace

BENCHMARK_MAIN();
