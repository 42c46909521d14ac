// instruments_bench: the whole embedded observatory's instrument actors under a guiding-like
// load, on a VirtualClock: 4 lvm.<tel>.pwi (1 s status broadcasts), 4 .foc, 3 .km (derotating),
// lvm.spec.fibsel, and the 7 cameras of the 4 .agcam actors each taking one frame every 3 s
// (expose 2.5 s + 0.5 s read-out, rendered by the simulator and written as lvmcam FITS files),
// plus a status poll of every agcam every 2 s (lvmguider's). Reports CPU seconds spent per
// simulated second: the load in cores if the observatory ran in real time (goal < 0.5).
#include <benchmark/benchmark.h>

#include <time.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <asio/co_spawn.hpp>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "astrometry/catalog.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "instruments/observatory_actors.hpp"
#include "sim/observatory.hpp"

namespace {

using namespace lvmagp;

double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

asio::awaitable<void> loop(actor::Client& c, actor::Executor& ex, std::string actor,
                           std::string cmd, double period_s, core::TimePoint end) {
  while (ex.now() < end) {
    const core::TimePoint next = ex.now() + actor::seconds(period_s);
    actor::SendOptions o;
    o.time_limit_s = 60.0;
    auto op = c.send_command(actor, cmd, o);
    co_await std::move(op);
    auto w = actor::sleep_until(ex, next);
    co_await std::move(w);
  }
}

void BM_ObservatoryActors(benchmark::State& state) {
  const double sim_s = static_cast<double>(state.range(0));
  const auto dir = std::filesystem::temp_directory_path() / "lvmagp-instruments-bench";
  auto cat = astrometry::default_catalog({});
  if (!cat) {
    state.SkipWithError(cat.error().message.c_str());
    return;
  }
  double cpu_per_sim_s = 0.0;
  for (auto _ : state) {
    std::filesystem::remove_all(dir);
    core::VirtualClock clock(core::TimePoint(std::chrono::seconds(1772337600)));
    actor::Executor ex(clock);
    actor::InProcessBus bus;
    auto obs = sim::SimulatedObservatory::create(core::default_observatory_config(), {}, clock,
                                                 cat->catalog);
    if (!obs) {
      state.SkipWithError(obs.error().message.c_str());
      return;
    }
    instruments::ObservatoryActorsOptions ao;
    ao.data_dir = dir.string();
    auto actors = instruments::ObservatoryActors::create(
        **obs, ex,
        [&](const std::string& n) -> core::Result<std::unique_ptr<actor::Transport>> {
          return bus.connect(n);
        },
        ao);
    if (!actors) {
      state.SkipWithError(actors.error().message.c_str());
      return;
    }
    auto ct = bus.connect("bench");
    actor::ClientOptions co;
    co.name = "bench";
    co.track_models = false;
    auto client = actor::Client::create(co, *ct, ex);
    bool started = false;
    asio::co_spawn(
        ex.io(),
        [&]() -> asio::awaitable<void> {
          auto a = (*actors)->start();
          co_await std::move(a);
          auto b = (*client)->start();
          co_await std::move(b);
          started = true;
        },
        [](std::exception_ptr) {});
    ex.run_virtual(clock, clock.now() + std::chrono::seconds(1));
    if (!started) {
      state.SkipWithError("actors did not start");
      return;
    }
    // Point the telescopes and start the K-mirrors (not timed).
    const core::TimePoint setup_end = clock.now() + std::chrono::seconds(120);
    for (const char* tel : {"sci", "skye", "skyw", "spec"}) {
      asio::co_spawn(ex.io(),
                     loop(**client, ex, std::string("lvm.") + tel + ".pwi",
                          "gotoRaDecJ2000 3.0 -35", 1e9, clock.now()),
                     [](std::exception_ptr) {});
    }
    ex.run_virtual(clock, setup_end);
    for (const char* tel : {"sci", "skye", "skyw"}) {
      asio::co_spawn(ex.io(),
                     loop(**client, ex, std::string("lvm.") + tel + ".km", "slewStart 3.0 -35", 1e9,
                          clock.now()),
                     [](std::exception_ptr) {});
    }
    ex.run_virtual(clock, clock.now() + std::chrono::seconds(10));
    const core::TimePoint t0 = clock.now();
    const core::TimePoint end = t0 + actor::seconds(sim_s);
    for (const char* tel : {"sci", "skye", "skyw", "spec"}) {
      const std::string agcam = std::string("lvm.") + tel + ".agcam";
      asio::co_spawn(ex.io(), loop(**client, ex, agcam, "expose 2.5", 3.0, end),
                     [](std::exception_ptr) {});
      asio::co_spawn(ex.io(), loop(**client, ex, agcam, "status", 2.0, end),
                     [](std::exception_ptr) {});
    }
    const double c0 = cpu_s();
    ex.run_virtual(clock, end);
    const double c1 = cpu_s();
    cpu_per_sim_s = (c1 - c0) / sim_s;
    state.SetIterationTime(c1 - c0);
    actors->reset();
    client->reset();
  }
  std::filesystem::remove_all(dir);
  state.counters["cpu_s_per_sim_s"] = cpu_per_sim_s;
}
BENCHMARK(BM_ObservatoryActors)
    ->Arg(60)
    ->Iterations(1)
    ->Repetitions(3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
