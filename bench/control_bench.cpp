// control_bench: the per-frame guide computation of `full` mode (issue 7: under 20 ms per frame;
// goal here well under 1 ms): ~40 matched stars over the two guide cameras of a telescope,
// catalog positions through the reference WCS, the similarity fit with clipping, the pointing
// and PA at the guide pixel, and the axis offsets and K-mirror turn of the correction. Also the
// focus-curve fits of an autofocus sweep. Medians over repetitions (--benchmark_repetitions).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "astrometry/wcs.hpp"
#include "control/focus_curve.hpp"
#include "control/guide_solution.hpp"
#include "control/offsets.hpp"
#include "optics/focal_plane.hpp"

namespace {

using namespace lvmagp;
using core::Angle;

struct Frame {
  astrometry::Wcs reference;
  std::vector<control::PixelPosition> measured;
  std::vector<core::SkyPosition> catalog;
};

// 20 stars per camera (sci east and west), placed in camera pixels, taken to the full frame; the
// field moved by (1.3, -0.8) px and turned by 20" since the reference; 0.1 px centroid noise and
// two mismatched stars.
Frame make_frame() {
  auto ref = astrometry::Wcs::from_pointing({Angle::from_deg(150.0), Angle::from_deg(-30.0)},
                                            2501.0, 1001.0, 1.009, Angle::from_deg(20.0), -1);
  Frame f{*ref, {}, {}};
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> x(30.0, 1570.0), y(30.0, 1070.0);
  std::normal_distribution<double> noise(0.0, 0.1);
  const double theta = Angle::from_arcsec(20.0).rad();
  for (const char* cam : {"east", "west"}) {
    const auto placement = *optics::lvm_camera_placement("sci", cam);
    for (int i = 0; i < 20; ++i) {
      const auto ff = optics::camera_to_full_frame(placement, x(rng), y(rng));
      f.catalog.push_back(*f.reference.pixel_to_sky(ff[0], ff[1]));
      const double dx = ff[0] - 2501.0, dz = ff[1] - 1001.0;
      f.measured.push_back(
          {2501.0 + std::cos(theta) * dx - std::sin(theta) * dz + 1.3 + noise(rng),
           1001.0 + std::sin(theta) * dx + std::cos(theta) * dz - 0.8 + noise(rng)});
    }
  }
  f.measured[5].x_ff += 12.0;
  f.measured[27].z_ff -= 9.0;
  return f;
}

void BM_GuideFrameFull(benchmark::State& state) {
  const Frame f = make_frame();
  const optics::Siderostat sid;
  const optics::Vector3 pointing =
      optics::direction_from_altaz(Angle::from_deg(120.0), Angle::from_deg(55.0));
  const Angle latitude = Angle::from_deg(-29.01091);
  for (auto _ : state) {
    auto pairs = control::pairs_from_catalog(f.measured, f.catalog, f.reference);
    auto sol = control::solve_guide(*pairs, f.reference, 2501.0, 1001.0);
    auto axes = control::sky_to_axis_offset(sid, pointing, latitude,
                                            {-sol->ra_error_arcsec, -sol->dec_error_arcsec});
    auto km = control::kmirror_turn_for_pa_error(sol->pa_error, f.reference.parity());
    benchmark::DoNotOptimize(axes);
    benchmark::DoNotOptimize(km);
  }
}
BENCHMARK(BM_GuideFrameFull)->Unit(benchmark::kMicrosecond);

// The fit alone (pairs already in pixels): what remains when the catalog's reference pixels are
// cached between frames.
void BM_GuideSolveOnly(benchmark::State& state) {
  const Frame f = make_frame();
  const auto pairs = *control::pairs_from_catalog(f.measured, f.catalog, f.reference);
  for (auto _ : state) {
    auto sol = control::solve_guide(pairs, f.reference, 2501.0, 1001.0);
    benchmark::DoNotOptimize(sol);
  }
}
BENCHMARK(BM_GuideSolveOnly)->Unit(benchmark::kMicrosecond);

void BM_FocusFit(benchmark::State& state) {
  std::vector<control::FocusPoint> pts;
  for (int i = 0; i < 7; ++i) {
    const double x = 40.0 + (i - 3) * 0.3;
    pts.push_back({x, 1.5 * std::sqrt(1.0 + (x - 40.07) * (x - 40.07) / 0.09), 0.03, 3});
  }
  control::FocusFitOptions o;
  o.model =
      state.range(0) ? control::FocusCurveModel::kHyperbola : control::FocusCurveModel::kQuadratic;
  for (auto _ : state) {
    auto fit = control::fit_focus_curve(pts, o);
    benchmark::DoNotOptimize(fit);
  }
}
BENCHMARK(BM_FocusFit)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
