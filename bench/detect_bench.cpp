// Detection + measurement + selection on a 1600x1100 rendered LVM frame (sim::Renderer), single
// thread, each detector, plus the stages alone and the chain on a synthetic frame; then photutils
// DAOStarFinder (+ astropy Gaussian fits) and SEP on the same frame (bench/detect_peers.py via
// /usr/bin/python3) and the ratios. Run: build/<dir>/bench/detect_bench
// [--benchmark_repetitions=...] [--no_peers]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <erfa.h>

#include "../tests/image/star_synth.hpp"
#include "astrometry/catalog.hpp"
#include "image/fits.hpp"
#include "image/select.hpp"
#include "sim/renderer.hpp"

namespace {

using namespace lvmagp::image;

// The LVM guider frame: sim::Renderer's 1600x1100 frame of the default sky (Tycho-2 + synthetic
// stars to G 17) at Galactic (l, b) = (100, 30) deg, 5 s, 2.5" seeing, with the camera's 40 fixed
// hot pixels, Poisson and read noise. Falls back to the synthetic frame below when the catalog
// cannot be built.
// The synthetic frame (tests/image/star_synth.hpp): gain 5, read noise 5.6 e-, sky 200 ADU, FWHM
// 3 px, 150 Gaussian stars of SNR 5-3000 and 16 hot pixels (the count SEP reports per LVM frame).
const ImageF& synthetic_frame() {
  static const ImageF f = [] {
    std::mt19937_64 rng(1234);
    std::vector<test::TruthStar> truth;
    ImageD mean =
        test::make_field(1600, 1100, 150, 3.0, 200.0, 5.0, 5.6, 5, 3000, 12, 5, rng, truth);
    ImageF im = test::add_noise(mean, 5.0, 5.6, rng);
    std::uniform_int_distribution<int> ux(5, 1594), uy(5, 1094);
    for (int k = 0; k < 16; ++k) im.at(ux(rng), uy(rng)) += 3000.0f;
    return im;
  }();
  return f;
}

struct RenderedLvmFrame {
  ImageF image;
  int n_truth = 0;
  bool rendered = false;
};
const RenderedLvmFrame& rendered_frame() {
  static const RenderedLvmFrame f = [] {
    RenderedLvmFrame out;
    auto catalog = lvmagp::astrometry::default_catalog({});
    auto renderer = lvmagp::sim::Renderer::create(lvmagp::sim::CameraModel{});
    if (!catalog || !renderer) return out;
    constexpr double k = std::numbers::pi / 180.0;
    double ra = 0, dec = 0;
    eraG2icrs(100.0 * k, 30.0 * k, &ra, &dec);
    const lvmagp::sim::Pointing p{
        {lvmagp::core::Angle::from_rad(ra), lvmagp::core::Angle::from_rad(dec)},
        lvmagp::core::Angle::from_deg(0.0),
        1};
    lvmagp::sim::RenderOptions o;
    o.seeing_fwhm_arcsec = 2.5;
    lvmagp::sim::Rng rng(42);
    auto frame = renderer->render(*catalog->catalog, p, o, std::nullopt, rng);
    if (!frame) return out;
    out.image = to_float(frame->image);
    out.n_truth = int(frame->truth.size());
    out.rendered = true;
    return out;
  }();
  return f;
}

const ImageF& frame() {
  return rendered_frame().rendered ? rendered_frame().image : synthetic_frame();
}
// The FWHM the detectors are told, px: the rendered seeing 2.5" / 1.009"/px, or the synthetic 3.
double frame_fwhm_px() {
  return rendered_frame().rendered ? 2.5 / 1.009 : 3.0;
}

FindStarsOptions options(DetectorKind kind, double fwhm_px = frame_fwhm_px()) {
  FindStarsOptions o;
  o.detector = kind;
  o.daofind.fwhm_px = fwhm_px;
  o.sep.shape.fwhm_px = fwhm_px;
  o.measure.fwhm_guess_px = fwhm_px;
  return o;
}

void BM_FindStars(benchmark::State& state) {
  const auto o = options(state.range(0) == 0 ? DetectorKind::kDaofind : DetectorKind::kSep);
  std::size_t n = 0;
  for (auto _ : state) {
    auto r = find_stars(frame(), o);
    n = r ? r->n_detected : 0;
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(std::string(to_string(o.detector)) + ", " +
                 (rendered_frame().rendered ? "rendered" : "synthetic") + " frame, " +
                 std::to_string(n) + " detections");
}
BENCHMARK(BM_FindStars)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_FindStarsSynthetic(benchmark::State& state) {
  const auto o = options(state.range(0) == 0 ? DetectorKind::kDaofind : DetectorKind::kSep, 3.0);
  std::size_t n = 0;
  for (auto _ : state) {
    auto r = find_stars(synthetic_frame(), o);
    n = r ? r->n_detected : 0;
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(std::string(to_string(o.detector)) + ", synthetic frame, " + std::to_string(n) +
                 " detections");
}
BENCHMARK(BM_FindStarsSynthetic)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Background(benchmark::State& state) {
  BackgroundOptions o;
  o.method = state.range(0) == 0 ? BackgroundMethod::kMesh : BackgroundMethod::kSep;
  for (auto _ : state) benchmark::DoNotOptimize(estimate_background(frame(), o));
  state.SetLabel(state.range(0) == 0 ? "mesh" : "sep");
}
BENCHMARK(BM_Background)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Detect(benchmark::State& state) {
  const auto bkg = *estimate_background(frame(), {});
  for (auto _ : state) {
    if (state.range(0) == 0)
      benchmark::DoNotOptimize(
          DaofindDetector(options(DetectorKind::kDaofind).daofind).detect(frame(), bkg));
    else
      benchmark::DoNotOptimize(SepDetector(options(DetectorKind::kSep).sep).detect(frame(), bkg));
  }
  state.SetLabel(state.range(0) == 0 ? "daofind" : "sep");
}
BENCHMARK(BM_Detect)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_MeasureStar(benchmark::State& state) {
  const auto bkg = *estimate_background(frame(), {});
  const auto o = options(DetectorKind::kDaofind);
  const auto det = *DaofindDetector(o.daofind).detect(frame(), bkg);
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        measure_star(frame(), bkg, nullptr, det.stars[k % det.stars.size()], o.measure));
    ++k;
  }
  state.SetLabel("Gaussian + Moffat fit, one star");
}
BENCHMARK(BM_MeasureStar)->Unit(benchmark::kMicrosecond);

// Median wall and thread-CPU milliseconds of the whole chain (the machine may be loaded: CPU
// time is the steadier figure).
struct Timing {
  double wall_ms = 0, cpu_ms = 0;
};
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
Timing median_ms(DetectorKind kind, int repeats) {
  std::vector<double> t, c;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    auto r = find_stars(frame(), options(kind));
    benchmark::DoNotOptimize(r);
    c.push_back(thread_cpu_ms() - c0);
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  std::sort(c.begin(), c.end());
  return {t[t.size() / 2], c[c.size() / 2]};
}

double json_number(const std::string& s, const std::string& key) {
  const auto p = s.find("\"" + key + "\":");
  return p == std::string::npos ? -1.0 : std::atof(s.c_str() + p + key.size() + 3);
}

void compare_with_peers() {
  const std::string path = "/tmp/lvmagp_detect_bench_frame.fits";
  FitsWriteOptions wo;
  wo.overwrite = true;
  if (auto s = write_fits(path, frame(), Header{}, wo); !s) {
    std::printf("peers: cannot write %s: %s\n", path.c_str(), s.error().brief().c_str());
    return;
  }
  const Timing dao = median_ms(DetectorKind::kDaofind, 30);
  const Timing sep = median_ms(DetectorKind::kSep, 30);
  const std::string cmd =
      std::string("OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 /usr/bin/python3 ") + LVMAGP_BENCH_DIR +
      "/detect_peers.py " + path + " " + std::to_string(frame_fwhm_px()) + " 5.0 5 20 2>&1";
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[4096];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  std::printf(
      "\nSide by side on the same 1600x1100 %s frame (median per frame, single thread;\n"
      "wall ms / CPU ms):\n",
      rendered_frame().rendered ? "rendered LVM" : "synthetic");
  std::printf("  lvmagp daofind detect+measure+select: %8.2f / %8.2f\n", dao.wall_ms, dao.cpu_ms);
  std::printf("  lvmagp sep     detect+measure+select: %8.2f / %8.2f\n", sep.wall_ms, sep.cpu_ms);
  const double pu = json_number(out, "photutils_ms"), pf = json_number(out, "photutils_fit_ms");
  const double puc = json_number(out, "photutils_cpu_ms"),
               pfc = json_number(out, "photutils_fit_cpu_ms");
  const double se = json_number(out, "sep_ms"), sec = json_number(out, "sep_cpu_ms");
  if (pu > 0) {
    std::printf(
        "  photutils DAOStarFinder:              %8.2f / %8.2f (+ %.2f / %.2f for %g astropy "
        "Gaussian fits)\n",
        pu, puc, pf, pfc, json_number(out, "photutils_fit_n"));
    std::printf("  ratio photutils(+fits) / lvmagp daofind: wall %.1fx, CPU %.1fx\n",
                (pu + std::max(pf, 0.0)) / dao.wall_ms, (puc + std::max(pfc, 0.0)) / dao.cpu_ms);
  }
  if (se > 0) {
    std::printf("  python sep Background + extract:      %8.2f / %8.2f\n", se, sec);
    std::printf(
        "  ratio sep / lvmagp daofind: wall %.1fx, CPU %.1fx; sep / lvmagp sep: wall %.1fx, "
        "CPU %.1fx\n",
        se / dao.wall_ms, sec / dao.cpu_ms, se / sep.wall_ms, sec / sep.cpu_ms);
  }
  if (pu <= 0 && se <= 0) std::printf("  peers unavailable: %s\n", out.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  // --no_peers: skip the side-by-side run (for profiling the benchmarks alone).
  bool peers = true;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--no_peers") {
      peers = false;
      for (int k = i; k + 1 < argc; ++k) argv[k] = argv[k + 1];
      --argc;
      break;
    }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (peers) compare_with_peers();
  return 0;
}
