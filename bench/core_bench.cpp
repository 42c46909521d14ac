// core benchmarks: the per-instant context (eraApco13) against per-star work (eraAtciq +
// eraAtioq), and the peer: calling eraAtco13 once per star, which redoes the context each time.
// A guide frame with N stars costs one context + N quick transforms.
#include <benchmark/benchmark.h>
#include <erfa.h>

#include "core/observed.hpp"
#include "core/sexagesimal.hpp"
#include "core/time.hpp"

namespace {

using namespace lvmagp::core;

Time when() {
  return *Time::from_iso("2026-12-13T04:00:00Z");
}

IcrsStar star(int k) {
  IcrsStar s;
  s.ra = Angle::from_deg(30.0 + 0.01 * k);
  s.dec = Angle::from_deg(-40.0 + 0.01 * k);
  return s;
}

void BM_ContextMake(benchmark::State& state) {
  const Time t = when();
  const Site site = lco();
  for (auto _ : state) benchmark::DoNotOptimize(ObservationContext::make(t, site));
}
BENCHMARK(BM_ContextMake);

void BM_IcrsToObservedPerStar(benchmark::State& state) {
  const auto context = *ObservationContext::make(when(), lco());
  int k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(context.icrs_to_observed(star(k++ % 100)));
}
BENCHMARK(BM_IcrsToObservedPerStar);

void BM_ObservedToIcrsRefined(benchmark::State& state) {
  const auto context = *ObservationContext::make(when(), lco());
  const auto p = *context.icrs_to_observed(star(0));
  for (auto _ : state) benchmark::DoNotOptimize(context.observed_to_icrs(AzAlt{p.az, p.alt}));
}
BENCHMARK(BM_ObservedToIcrsRefined);

void BM_ObservedToIcrsErfa(benchmark::State& state) {
  const auto context = *ObservationContext::make(when(), lco());
  const auto p = *context.icrs_to_observed(star(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(context.observed_to_icrs(AzAlt{p.az, p.alt}, InverseMethod::kErfa));
}
BENCHMARK(BM_ObservedToIcrsErfa);

// 100 stars of one guide frame: one context, 100 quick transforms.
void BM_Frame100Stars(benchmark::State& state) {
  const Time t = when();
  const Site site = lco();
  for (auto _ : state) {
    const auto context = *ObservationContext::make(t, site);
    for (int k = 0; k < 100; ++k) benchmark::DoNotOptimize(context.icrs_to_observed(star(k)));
  }
}
BENCHMARK(BM_Frame100Stars);

// Peer: the same 100 stars through eraAtco13, which rebuilds the context for every star.
void BM_Frame100StarsPeerAtco13(benchmark::State& state) {
  const Time t = when();
  const Site site = lco();
  const ObservingConditions c;
  for (auto _ : state) {
    for (int k = 0; k < 100; ++k) {
      const IcrsStar s = star(k);
      double aob, zob, hob, dob, rob, eo;
      benchmark::DoNotOptimize(eraAtco13(
          s.ra.rad(), s.dec.rad(), 0, 0, 0, 0, t.jd1(), t.jd2(), c.dut1_s, site.longitude.rad(),
          site.latitude.rad(), site.height_m, 0, 0, c.pressure_hpa, c.temperature_degc,
          c.relative_humidity, c.wavelength_um, &aob, &zob, &hob, &dob, &rob, &eo));
    }
  }
}
BENCHMARK(BM_Frame100StarsPeerAtco13);

void BM_TimeFromIso(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(Time::from_iso("2026-12-13T03:04:05.25Z"));
}
BENCHMARK(BM_TimeFromIso);

void BM_ParseDegrees(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(parse_degrees("-05:23:28.12"));
}
BENCHMARK(BM_ParseDegrees);

}  // namespace

BENCHMARK_MAIN();
