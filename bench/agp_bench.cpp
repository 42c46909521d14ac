// agp benchmarks: the per-frame guide computation of full mode on both cameras of sci (detect,
// match to the catalog through the previous WCS, one full-frame guide fit), goal < 20 ms; and
// one acquisition's solve of both frames (hinted solve per camera + full-frame TAN fit).
// Frames come from the simulated observatory on a virtual clock (rendering is not timed).
// BM_AcquisitionSurvey (one iteration, ~2-4 min) is issue 7's acquisition survey: 100 random
// targets from blind pointing, the true error over the last exposure, the share of solving.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <asio/co_spawn.hpp>
#include <chrono>
#include <cstdio>
#include <exception>
#include <random>

#include <erfa.h>

#include <numbers>

#include "agp/autofocus.hpp"
#include "agp/guide.hpp"
#include "agp/telescope_unit.hpp"
#include "astrometry/catalog_synthetic.hpp"
#include "core/observed.hpp"
#include "sim/truth.hpp"
#include "sim_devices/sim_drivers.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {

using namespace lvmagp;

// Runs op on the executor, advancing the virtual clock, for at most an hour of clock time.
template <class T>
std::optional<T> run_virtual(actor::Executor& ex, core::VirtualClock& clock,
                             asio::awaitable<T> op) {
  std::optional<T> out;
  asio::co_spawn(ex.io(), std::move(op), [&](std::exception_ptr, T v) { out = std::move(v); });
  for (int i = 0; i < 3600 && !out; ++i)
    ex.run_virtual(clock, clock.now() + std::chrono::seconds(1));
  return out;
}

// Where the benchmarked telescope points: a sparse field (az 200, alt 60 deg: Galactic b ~ -30) or
// a crowded one in the Galactic plane ((l, b) = (240, 1) deg, at alt ~57 deg at the setup's time).
enum class FieldKind { kSparse, kGalacticPlane };

core::SkyPosition field_target(FieldKind field, core::TimePoint now) {
  if (field == FieldKind::kGalacticPlane) {
    constexpr double k = std::numbers::pi / 180.0;
    double ra = 0.0, dec = 0.0;
    eraG2icrs(240.0 * k, 1.0 * k, &ra, &dec);
    return {core::Angle::from_rad(ra), core::Angle::from_rad(dec)};
  }
  const core::Site site = core::lco();
  return *core::observed_to_icrs(core::AzAlt{core::Angle::from_deg(200), core::Angle::from_deg(60)},
                                 *core::Time::from_time_point(now + std::chrono::seconds(30)), site,
                                 core::ObservingConditions::for_site(site));
}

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
    return std::move(*run_virtual(ex, clock, std::move(op)));
  }

  explicit Setup(FieldKind kind) {
    catalog = *astrometry::SyntheticCatalog::create({});
    obs = std::move(
        *sim::SimulatedObservatory::create(core::default_observatory_config(), {}, clock, catalog));
    auto d = sim_devices::make_sim_devices(*obs, ex, "sci");
    auto solver = astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog);
    unit =
        std::move(*agp::TelescopeUnit::create(std::move(*d), obs->config(), ex, *solver, catalog));
    const core::SkyPosition target = field_target(kind, clock.now());
    agp::AcquireRequest req;
    req.target = target;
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
        *astrometry::Wcs::from_pointing(target, ref[0], ref[1], field.scale_arcsec_per_px,
                                        core::Angle::from_deg(0.0), field.parity);
    // Each camera's WCS from its own solve (what the guide loop keeps between frames).
    for (auto& f : frames) {
      auto cm = unit->solve_camera(f);
      if (!cm.solution.solved) {
        std::fprintf(stderr, "setup: camera %s not solved: %s\n", f.camera.c_str(),
                     cm.solution.reason.c_str());
        return;
      }
      wcs.push_back(*cm.wcs);
      refs.push_back(*unit->tracking_reference(cm));
    }
    ok = true;
  }
};

Setup& setup(FieldKind field = FieldKind::kSparse) {
  if (field == FieldKind::kGalacticPlane) {
    static Setup crowded(FieldKind::kGalacticPlane);
    return crowded;
  }
  static Setup sparse(FieldKind::kSparse);
  return sparse;
}

// Per guide frame, full mode, both cameras: detect + catalog match through the previous WCS
// (per camera) + one full-frame guide fit. Goal < 20 ms, on a sparse field (argument 0) and in
// the Galactic plane (1).
void BM_FullModeGuideFrame(benchmark::State& state) {
  Setup& s = setup(state.range(0) == 1 ? FieldKind::kGalacticPlane : FieldKind::kSparse);
  if (!s.ok) {
    state.SkipWithError("setup failed (acquisition or solve)");
    return;
  }
  double detected = 0, matched = 0;
  for (auto _ : state) {
    std::vector<agp::CameraMatches> cams;
    for (std::size_t i = 0; i < s.frames.size(); ++i)
      cams.push_back(s.unit->track_camera(s.frames[i], static_cast<int>(i), s.wcs[i], &s.refs[i]));
    auto sol = agp::fit_guide(s.unit->placements(), cams, *s.reference_wcs, s.ref);
    if (!sol) state.SkipWithError(sol.error().message.c_str());
    benchmark::DoNotOptimize(sol);
    detected = matched = 0;
    for (const auto& c : cams) {
      detected += c.solution.n_stars;
      matched += static_cast<double>(c.matches.size());
    }
  }
  state.counters["detected"] = detected;  // both cameras, the last frame
  state.counters["matched"] = matched;
}
BENCHMARK(BM_FullModeGuideFrame)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime();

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

// A solver that adds up the wall time of its solves (the virtual clock does not move during them).
class TimedSolver final : public astrometry::Solver {
 public:
  explicit TimedSolver(std::shared_ptr<const astrometry::Solver> inner)
      : inner_(std::move(inner)) {}
  core::Result<astrometry::SolveResult> solve(
      std::span<const astrometry::ImageStar> stars, const astrometry::SolveOptions& options,
      const astrometry::ElapsedSeconds& elapsed) const override {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = inner_->solve(stars, options, elapsed);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }
  astrometry::SolverBackend backend() const override { return inner_->backend(); }
  mutable double seconds = 0.0;

 private:
  std::shared_ptr<const astrometry::Solver> inner_;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double i = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(i);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (i - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// Issue 7: "acquisition from blind-pointing errors up to 10': final error < 0.2" in at most 2
// corrections for >= 99 % of 100 random targets; the time is slew + settle + exposures, solving
// < 1 % of it". sci, LVM defaults (seeing 1.5", the mount's errors on), autofocus first; targets
// at random azimuth and altitude 30-80 deg; the error is the truth averaged over the last
// exposure (sim::TruthRecorder). Counters: fraction under 0.2" / 0.5" / 1", median, p90 and p99
// of the true error ("), median corrections and clock seconds, and solve wall time over the
// acquisitions' clock time (%); the median error of the last solve against the same truth.
// The second argument 0 switches the mount's wind jitter off (its drift and periodic error stay):
// what is left is the correction's own error.
void BM_AcquisitionSurvey(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const bool wind = state.range(1) != 0;
  for (auto _ : state) {
    core::VirtualClock clock{core::Time::from_iso("2026-12-13T03:00:00Z")->to_time_point().value()};
    actor::Executor ex{clock};
    auto run = [&](auto op) { return run_virtual(ex, clock, std::move(op)); };
    std::shared_ptr<const astrometry::Catalog> catalog = *astrometry::SyntheticCatalog::create({});
    sim::SimulatedObservatoryOptions options;
    if (!wind) options.mount.wind_jitter_rms_arcsec = 0.0;
    auto obs = sim::SimulatedObservatory::create(core::default_observatory_config(), options, clock,
                                                 catalog);
    auto d = sim_devices::make_sim_devices(**obs, ex, "sci");
    auto timed = std::make_shared<TimedSolver>(
        *astrometry::make_solver(astrometry::SolverBackend::kBuiltin, catalog));
    auto unit = agp::TelescopeUnit::create(std::move(*d), (*obs)->config(), ex, timed, catalog);
    if (!unit) {
      state.SkipWithError(unit.error().brief().c_str());
      return;
    }
    sim::TruthRecorder truth(clock, **obs, "sci");
    const core::Site site = core::lco();
    std::mt19937 rng(2026);
    std::uniform_real_distribution<double> az(0, 360), alt(30, 80);
    auto icrs = [&](double a, double h) {
      return *core::observed_to_icrs(
          core::AzAlt{core::Angle::from_deg(a), core::Angle::from_deg(h)},
          *core::Time::from_time_point(clock.now() + std::chrono::seconds(30)), site,
          core::ObservingConditions::for_site(site));
    };
    // Focus first at 60 deg (at the focuser's home the stars are ~6").
    agp::AcquireRequest first;
    first.target = icrs(200, 60);
    if (auto a = run((*unit)->acquire(first)); !a || !*a) {
      state.SkipWithError("first acquisition failed");
      return;
    }
    if (auto f = run(agp::autofocus(**unit, agp::AutofocusRequest{})); !f || !*f) {
      state.SkipWithError("autofocus failed");
      return;
    }
    timed->seconds = 0.0;
    std::vector<double> errors, solve_errors, corrections, clock_s;
    int failed = 0;
    for (int i = 0; i < n; ++i) {
      agp::AcquireRequest req;
      req.target = icrs(az(rng), alt(rng));
      req.tolerance_arcsec = 0.2;
      req.max_iterations = 2;
      truth.set_target(req.target);
      auto r = run((*unit)->acquire(req));
      if (!r || !*r || (*r)->steps.empty()) {
        ++failed;
        continue;
      }
      const agp::AcquisitionResult& a = **r;
      const auto e = truth.mean_error(a.steps.back().field.time, req.exptime_s);
      errors.push_back(std::hypot(e[0], e[1]));
      // The last solve against the same truth (its error is target - pointing).
      const agp::AcquisitionStep& last = a.steps.back();
      if (last.field.solved)
        solve_errors.push_back(
            std::hypot(last.error_ra_arcsec + e[0], last.error_dec_arcsec + e[1]));
      corrections.push_back(a.corrections);
      clock_s.push_back(a.seconds);
    }
    truth.set_target(std::nullopt);
    if (errors.empty()) {
      state.SkipWithError("no acquisition succeeded");
      return;
    }
    auto fraction_below = [&](double x) {
      return static_cast<double>(
                 std::count_if(errors.begin(), errors.end(), [x](double e) { return e < x; })) /
             static_cast<double>(errors.size());
    };
    double total_clock = 0;
    for (double s : clock_s) total_clock += s;
    state.counters["targets"] = static_cast<double>(errors.size());
    state.counters["failed"] = failed;
    state.counters["below_0.2"] = fraction_below(0.2);
    state.counters["below_0.5"] = fraction_below(0.5);
    state.counters["below_1.0"] = fraction_below(1.0);
    state.counters["median_arcsec"] = percentile(errors, 0.5);
    state.counters["p90_arcsec"] = percentile(errors, 0.9);
    state.counters["p99_arcsec"] = percentile(errors, 0.99);
    state.counters["solve_error_median_arcsec"] = percentile(solve_errors, 0.5);
    state.counters["corrections"] = percentile(corrections, 0.5);
    state.counters["clock_s"] = percentile(clock_s, 0.5);
    state.counters["solve_pct"] = 100.0 * timed->seconds / total_clock;
  }
}
BENCHMARK(BM_AcquisitionSurvey)
    ->ArgNames({"targets", "wind"})
    ->Args({100, 1})
    ->Args({100, 0})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
