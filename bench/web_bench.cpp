// The operator's page's costs (web/server.hpp): folding one guide frame's replies (frame, two
// cameras' sources of 150 stars, measured_pointing, correction) into the view with one event
// stream connected, and turning an lvmcam frame (1600x1100, RICE) into the page's PNG. With four
// telescopes guiding at 5 s and seven cameras, the server's share of a core is
// (4 x fold + 7 x render) / 5 s (docs/performance.md).
#include <benchmark/benchmark.h>

#include <httplib.h>

#include <filesystem>
#include <random>
#include <thread>

#include "image/fits.hpp"
#include "web/frame_png.hpp"
#include "web/server.hpp"

namespace {

using lvmagp::actor::Json;

lvmagp::actor::Reply reply(Json keywords) {
  lvmagp::actor::Reply r;
  r.sender = "lvm.sci.guider";
  r.keywords = std::move(keywords);
  r.timestamp_s = 1'797'000'000;
  return r;
}

std::vector<lvmagp::actor::Reply> guide_frame(int n) {
  Json xy = Json::array();
  for (int i = 0; i < 150; ++i) xy.push_back({10.0 * i, 7.0 * i, 1000.0 + i, i % 2});
  std::vector<lvmagp::actor::Reply> out;
  out.push_back(
      reply({{"frame", {{"seqno", n}, {"filenames", Json::array()}, {"n_sources", 300}}}}));
  for (const char* cam : {"east", "west"})
    out.push_back(reply(
        {{"sources",
          {{"frameno", n}, {"camera", cam}, {"width", 1600}, {"height", 1100}, {"xy", xy}}}}));
  out.push_back(reply({{"measured_pointing",
                        {{"frameno", n},
                         {"radec_offset", {0.1, -0.2}},
                         {"pa_offset", 0.001},
                         {"mode", "guide"},
                         {"measured", true}}}}));
  out.push_back(reply({{"correction_applied",
                        {{"frameno", n}, {"radec_applied", {0.1, -0.2}}, {"rot_applied", 0.0}}}}));
  return out;
}

void BM_FoldGuideFrameWithAStreamReading(benchmark::State& state) {
  lvmagp::web::WebOptions o;
  o.listen = "127.0.0.1:0";
  auto server = lvmagp::web::WebServer::start(o);
  if (!server) {
    state.SkipWithError(server.error().message.c_str());
    return;
  }
  const std::string a = (*server)->address();
  std::thread reader([a] {
    httplib::Client c(a.substr(0, a.rfind(':')), std::stoi(a.substr(a.rfind(':') + 1)));
    c.Get("/api/events", [](const char*, std::size_t) { return true; });
  });
  int n = 0;
  for (auto _ : state)
    for (const auto& r : guide_frame(++n)) (*server)->ingest(r);
  (*server)->stop();
  reader.join();
}
BENCHMARK(BM_FoldGuideFrameWithAStreamReading)->Unit(benchmark::kMicrosecond);

void BM_RenderLvmcamFrame(benchmark::State& state) {
  lvmagp::image::ImageU16 img(1600, 1100);
  std::mt19937 rng(1);
  std::normal_distribution<double> sky(1000.0, 10.0);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) img.at(x, y) = static_cast<std::uint16_t>(sky(rng));
  const auto path = std::filesystem::temp_directory_path() / "lvmagp-web-bench.fits";
  if (!lvmagp::image::write_lvmcam_fits(path.string(), img, {}, {}, true)) {
    state.SkipWithError("cannot write the frame");
    return;
  }
  for (auto _ : state) {
    auto f = lvmagp::image::read_fits_image(path.string(), "RAW");
    auto png = lvmagp::web::render_frame_png(f->pixels);
    benchmark::DoNotOptimize(png);
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_RenderLvmcamFrame)->Unit(benchmark::kMillisecond);

// The PNG alone, of a frame already read (the render's share of BM_RenderLvmcamFrame).
void BM_RenderFramePng(benchmark::State& state) {
  lvmagp::image::ImageF img(1600, 1100);
  std::mt19937 rng(1);
  std::normal_distribution<float> sky(1000.0f, 10.0f);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) img.at(x, y) = sky(rng);
  for (auto _ : state) benchmark::DoNotOptimize(lvmagp::web::render_frame_png(img));
}
BENCHMARK(BM_RenderFramePng)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
