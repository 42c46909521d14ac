// Detection + measurement + selection on a 1600x1100 rendered LVM frame (sim::Renderer), single
// thread, each detector, plus the stages alone and the chain on a synthetic frame; then photutils
// DAOStarFinder (+ astropy Gaussian fits) and SEP on the same frame (bench/detect_peers.py via
// /usr/bin/python3) and the ratios, in 3 rounds of ours then theirs (the median ratio is the
// figure: the loaded machine moves both sides). Run: build/<dir>/bench/detect_bench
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
    auto catalog = lvmagp::astrometry::simulated_sky({});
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

// find_sources (the solver's stars) on a crowded Galactic-plane frame, (l, b) = (300, 0): ~2600
// stars on the chip, ~2000 detections. Arg 0: without the linear-feature rule, 1: with it; the
// ratio is the rule's cost where it is largest.
const ImageF& plane_frame() {
  static const ImageF f = [] {
    auto catalog = lvmagp::astrometry::simulated_sky({});
    auto renderer = lvmagp::sim::Renderer::create(lvmagp::sim::CameraModel{});
    if (!catalog || !renderer) return synthetic_frame();
    constexpr double k = std::numbers::pi / 180.0;
    double ra = 0, dec = 0;
    eraG2icrs(300.0 * k, 0.0, &ra, &dec);
    const lvmagp::sim::Pointing p{
        {lvmagp::core::Angle::from_rad(ra), lvmagp::core::Angle::from_rad(dec)},
        lvmagp::core::Angle::from_deg(0.0),
        1};
    lvmagp::sim::RenderOptions o;
    lvmagp::sim::Rng rng(42);
    auto frame = renderer->render(*catalog->catalog, p, o, std::nullopt, rng);
    return frame ? to_float(frame->image) : synthetic_frame();
  }();
  return f;
}

void BM_FindSourcesCrowded(benchmark::State& state) {
  FindStarsOptions o = options(DetectorKind::kDaofind, 2.0 / 1.009);
  if (state.range(0) == 0) o.lines.min_members = 0;
  std::size_t n = 0;
  for (auto _ : state) {
    auto r = find_sources(plane_frame(), o);
    n = r ? r->sources.size() : 0;
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(std::string(state.range(0) ? "lines flagged, " : "no line rule, ") +
                 std::to_string(n) + " sources");
}
BENCHMARK(BM_FindSourcesCrowded)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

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

// The frame minus a dark of 10-14 ADU (uniform, seeded): no longer integer-valued, as the guide
// loop's calibrated frames (TelescopeUnit::calibrated) are.
const ImageF& dark_subtracted_frame() {
  static const ImageF f = [] {
    ImageF out = frame();
    std::mt19937_64 rng(77);
    std::uniform_real_distribution<float> dark(10.0f, 14.0f);
    for (float& v : out.pixels()) v -= dark(rng);
    return out;
  }();
  return f;
}

void BM_Background(benchmark::State& state) {
  BackgroundOptions o;
  o.method = state.range(0) == 1 ? BackgroundMethod::kSep : BackgroundMethod::kMesh;
  const ImageF& im = state.range(0) == 2 ? dark_subtracted_frame() : frame();
  for (auto _ : state) benchmark::DoNotOptimize(estimate_background(im, o));
  state.SetLabel(state.range(0) == 0   ? "mesh"
                 : state.range(0) == 1 ? "sep"
                                       : "mesh, dark-subtracted");
}
BENCHMARK(BM_Background)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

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

// One side-by-side round: our two chains (median of 10 each) and the python peers (median of 5)
// back to back, so a change of the machine's load between rounds hits both sides alike.
struct Round {
  Timing dao, sep;
  double pu = -1, pf = -1, puc = -1, pfc = -1, se = -1, sec = -1, nfit = 0;
  std::string out;
};
Round run_round(const std::string& path) {
  Round r;
  r.dao = median_ms(DetectorKind::kDaofind, 10);
  r.sep = median_ms(DetectorKind::kSep, 10);
  const std::string cmd =
      std::string("OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 /usr/bin/python3 ") +
      LVMAGP_SOURCE_DIR + "/bench/detect_peers.py " + path + " " + std::to_string(frame_fwhm_px()) +
      " 5.0 5 20 2>&1";
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[4096];
    while (fgets(buf, sizeof buf, p)) r.out += buf;
    pclose(p);
  }
  r.pu = json_number(r.out, "photutils_ms");
  r.pf = json_number(r.out, "photutils_fit_ms");
  r.puc = json_number(r.out, "photutils_cpu_ms");
  r.pfc = json_number(r.out, "photutils_fit_cpu_ms");
  r.nfit = json_number(r.out, "photutils_fit_n");
  r.se = json_number(r.out, "sep_ms");
  r.sec = json_number(r.out, "sep_cpu_ms");
  return r;
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? -1.0 : v[v.size() / 2];
}

void compare_with_peers() {
  const std::string path = "/tmp/lvmagp_detect_bench_frame.fits";
  FitsWriteOptions wo;
  wo.overwrite = true;
  if (auto s = write_fits(path, frame(), Header{}, wo); !s) {
    std::printf("peers: cannot write %s: %s\n", path.c_str(), s.error().brief().c_str());
    return;
  }
  std::printf(
      "\nSide by side on the same 1600x1100 %s frame (median per frame, single thread;\n"
      "wall ms / CPU ms), in 3 rounds of lvmagp then the python peers:\n",
      rendered_frame().rendered ? "rendered LVM" : "synthetic");
  constexpr int kRounds = 3;
  std::vector<double> pu_w, pu_c, se_dw, se_dc, se_sw, se_sc, dao_c, sep_c;
  for (int k = 0; k < kRounds; ++k) {
    const Round r = run_round(path);
    std::printf("round %d:\n", k + 1);
    std::printf("  lvmagp daofind detect+measure+select: %8.2f / %8.2f\n", r.dao.wall_ms,
                r.dao.cpu_ms);
    std::printf("  lvmagp sep     detect+measure+select: %8.2f / %8.2f\n", r.sep.wall_ms,
                r.sep.cpu_ms);
    dao_c.push_back(r.dao.cpu_ms);
    sep_c.push_back(r.sep.cpu_ms);
    if (r.pu > 0) {
      std::printf(
          "  photutils DAOStarFinder:              %8.2f / %8.2f (+ %.2f / %.2f for %g astropy "
          "Gaussian fits)\n",
          r.pu, r.puc, r.pf, r.pfc, r.nfit);
      pu_w.push_back((r.pu + std::max(r.pf, 0.0)) / r.dao.wall_ms);
      pu_c.push_back((r.puc + std::max(r.pfc, 0.0)) / r.dao.cpu_ms);
      std::printf("  ratio photutils(+fits) / lvmagp daofind: wall %.1fx, CPU %.1fx\n", pu_w.back(),
                  pu_c.back());
    }
    if (r.se > 0) {
      std::printf("  python sep Background + extract:      %8.2f / %8.2f\n", r.se, r.sec);
      se_dw.push_back(r.se / r.dao.wall_ms);
      se_dc.push_back(r.sec / r.dao.cpu_ms);
      se_sw.push_back(r.se / r.sep.wall_ms);
      se_sc.push_back(r.sec / r.sep.cpu_ms);
      std::printf(
          "  ratio sep / lvmagp daofind: wall %.1fx, CPU %.1fx; sep / lvmagp sep: wall %.1fx, "
          "CPU %.1fx\n",
          se_dw.back(), se_dc.back(), se_sw.back(), se_sc.back());
    }
    if (r.pu <= 0 && r.se <= 0) {
      std::printf("  peers unavailable: %s\n", r.out.c_str());
      return;
    }
  }
  std::printf("median over the rounds: lvmagp daofind %.2f ms CPU, sep %.2f ms CPU\n",
              median_of(dao_c), median_of(sep_c));
  if (!pu_c.empty())
    std::printf("  photutils(+fits) / lvmagp daofind: wall %.1fx, CPU %.1fx\n", median_of(pu_w),
                median_of(pu_c));
  if (!se_dc.empty())
    std::printf(
        "  python sep / lvmagp daofind: wall %.1fx, CPU %.1fx; python sep / lvmagp sep: wall "
        "%.1fx, CPU %.1fx\n",
        median_of(se_dw), median_of(se_dc), median_of(se_sw), median_of(se_sc));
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
