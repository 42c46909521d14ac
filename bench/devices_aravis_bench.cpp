// devices_aravis_bench: a GigE Vision guide camera's frames through lvmagp, on Aravis' own fake
// camera (arv-fake-gv-camera-0.8 -i 127.0.0.1, aravis-tools) at LVM's full 1600 x 1100 Mono16
// frame, in real time. BM_AravisExpose times AravisCamera::expose alone (trigger, the fake's
// frame period, the GigE stream, the frame in memory); BM_AgcamAravisExposeToDisk times
// lvm.sci.agcam's `expose` over the in-process bus, which also writes the lvmcam FITS file
// (RAW, RICE_1, and PROC) before it answers. The difference of the medians is the time from
// readout to the file on disk. Both take the 1,000 exposures and count those lost (an
// expose that failed) as lost_frames (~2 min in all). Skips without aravis-tools or when the
// fake cannot start (its port 3956 on 127.0.0.1 is taken).
#include <benchmark/benchmark.h>

#include <arv.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "../apps/lvmagp/child_process.hpp"
#include "../tests/support/real_time_world.hpp"
#include "actor/client.hpp"
#include "devices_aravis/aravis_camera.hpp"
#include "instruments/agcam_actor.hpp"

namespace {

using namespace lvmagp;

constexpr const char* kFake = "/usr/bin/arv-fake-gv-camera-0.8";

// The fake camera as a child process, ready once Aravis opens it (at most 20 s).
std::unique_ptr<app::ChildProcess> start_fake(std::string* why) {
  if (!std::filesystem::exists(kFake)) {
    *why = std::string(kFake) + " is not installed (aravis-tools)";
    return nullptr;
  }
  const std::string log =
      (std::filesystem::temp_directory_path() / "lvmagp-bench-fake-camera.log").string();
  auto p = app::ChildProcess::spawn({kFake, "-i", "127.0.0.1", "-s", "BENCH01"}, log);
  if (!p) {
    *why = p.error().message;
    return nullptr;
  }
  for (int i = 0; i < 100; ++i) {
    GError* error = nullptr;
    ArvCamera* camera = arv_camera_new("127.0.0.1", &error);
    if (error != nullptr) g_error_free(error);
    if (camera != nullptr) {
      g_object_unref(camera);
      return std::move(*p);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  *why = "the fake camera did not answer on 127.0.0.1 (see " + log + ")";
  return nullptr;
}

std::shared_ptr<devices_aravis::AravisCamera> open_camera(actor::Executor& ex, std::string* why) {
  devices_aravis::AravisCameraOptions co;
  co.name = "east";
  co.device_id = "127.0.0.1";
  co.readout.roi = {0, 0, 1600, 1100};
  auto cam = devices_aravis::AravisCamera::create(co, ex);
  if (!cam) {
    *why = cam.error().message;
    return nullptr;
  }
  return std::move(*cam);
}

void BM_AravisExpose(benchmark::State& state) {
  std::string why;
  auto fake = start_fake(&why);
  if (!fake) return state.SkipWithError(why.c_str());
  actor::testing::RealTimeWorld world;
  std::shared_ptr<devices_aravis::AravisCamera> camera;
  world.on_executor([&] { camera = open_camera(world.ex, &why); });
  if (!camera) return state.SkipWithError(why.c_str());
  int lost = 0;
  for (auto _ : state) {
    auto frame = world.run(camera->expose({0.001}));
    if (!frame || frame->image.width() != 1600) ++lost;
  }
  state.counters["lost_frames"] = lost;
  world.on_executor([&] { camera.reset(); });
}

void BM_AgcamAravisExposeToDisk(benchmark::State& state) {
  std::string why;
  auto fake = start_fake(&why);
  if (!fake) return state.SkipWithError(why.c_str());
  const auto dir = std::filesystem::temp_directory_path() / "lvmagp-bench-agcam-aravis";
  std::filesystem::remove_all(dir);
  actor::testing::RealTimeWorld world;
  auto actor_transport = world.bus.connect("lvm.sci.agcam");
  auto client_transport = world.bus.connect("bench");
  std::shared_ptr<devices_aravis::AravisCamera> camera;
  std::unique_ptr<instruments::InstrumentActor> agcam;
  std::unique_ptr<actor::Client> client;
  world.on_executor([&] {
    camera = open_camera(world.ex, &why);
    if (!camera) return;
    instruments::AgcamActorOptions o;
    o.name = "lvm.sci.agcam";
    o.telescope = "sci";
    o.data_dir = dir.string();
    auto a = instruments::make_agcam_actor(o, {camera}, *actor_transport, world.ex);
    actor::ClientOptions cl;
    cl.name = "bench";
    auto c = actor::Client::create(cl, *client_transport, world.ex);
    if (!a || !c) {
      why = !a ? a.error().message : c.error().message;
      return;
    }
    agcam = std::move(*a);
    client = std::move(*c);
  });
  if (!agcam || !client || !world.run(agcam->start()) || !world.run(client->start())) {
    if (why.empty()) why = "the agcam actor did not start";
    return state.SkipWithError(why.c_str());
  }
  int lost = 0;
  for (auto _ : state) {
    actor::SendOptions so;
    so.time_limit_s = 30.0;
    actor::CommandResult r = world.run(client->send_command("lvm.sci.agcam", "expose 0.001", so));
    if (!r.ok()) ++lost;
    state.PauseTiming();  // one frame's directory entry at a time, so the disk does not fill
    std::error_code ec;
    for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
      if (it->is_regular_file()) std::filesystem::remove(it->path(), ec);
    state.ResumeTiming();
  }
  state.counters["lost_frames"] = lost;
  world.on_executor([&] {
    client.reset();
    agcam.reset();
    camera.reset();
  });
  std::filesystem::remove_all(dir);
}

BENCHMARK(BM_AravisExpose)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1000);
BENCHMARK(BM_AgcamAravisExposeToDisk)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1000);

}  // namespace

BENCHMARK_MAIN();
