// instruments_bench: the whole embedded observatory's instrument actors under a guiding-like
// load, on a VirtualClock: 4 lvm.<tel>.pwi (1 s status broadcasts), 4 .foc, 3 .km (derotating),
// lvm.spec.fibsel, and the 7 cameras of the 4 .agcam actors each taking one frame every 3 s
// (expose 2.5 s + 0.5 s read-out, rendered by the simulator and written as lvmcam FITS files),
// plus a status poll of every agcam every 2 s (lvmguider's). BM_ObservatoryActors runs it on a
// VirtualClock and reports CPU seconds per simulated second; BM_ObservatoryActorsRealTime runs
// it in real time and reports CPU seconds per wall-clock second, the load in cores (goal < 0.5).
// Both count the whole process (actors, simulator, renderer, FITS writing and the bench's own
// client) and report frames_per_cam_per_3s, the camera duty achieved (1 = one frame every 3 s).
#include <benchmark/benchmark.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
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
#include "sim/observatory.hpp"
#include "sim_devices/observatory_actors.hpp"

namespace {

using namespace lvmagp;

double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Commands sent by loop(): how many ended, how many with `:`, the last failure.
struct Tally {
  int ended = 0;
  int ok = 0;
  std::string error;
};

// Sends `cmd` to `actor` every `period_s` until `end` (at least once).
asio::awaitable<void> loop(actor::Client& c, actor::Executor& ex, std::string actor,
                           std::string cmd, double period_s, core::TimePoint end, Tally* tally) {
  do {
    const core::TimePoint next = ex.now() + actor::seconds(period_s);
    actor::SendOptions o;
    o.time_limit_s = 600.0;  // a K-mirror's slewStart first turns up to 180 deg at 2 deg/s
    auto op = c.send_command(actor, cmd, o);
    actor::CommandResult r = co_await std::move(op);
    if (tally != nullptr) {
      ++tally->ended;
      if (r.ok()) {
        ++tally->ok;
      } else {
        tally->error = actor + " " + cmd + ": " +
                       (r.timed_out ? std::string("timed out") : r.error_text()) + "; ";
      }
    }
    if (ex.now() >= end) break;
    auto w = actor::sleep_until(ex, next);
    co_await std::move(w);
  } while (ex.now() < end);
}

// Runs the executor until `until` on its clock or until `pred` holds: discrete-event on a
// VirtualClock, in real time otherwise (a watcher on the executor stops run()).
void run_until(
    actor::Executor& ex, core::VirtualClock* virtual_clock, core::TimePoint until,
    const std::function<bool()>& pred = [] { return false; }) {
  if (virtual_clock != nullptr) {
    while (!pred() && virtual_clock->now() < until) {
      ex.run_virtual(*virtual_clock, std::min(until, virtual_clock->now() + actor::seconds(0.5)));
    }
    return;
  }
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        while (!pred() && ex.now() < until) {
          auto w = actor::sleep_for(ex, actor::seconds(0.1));
          co_await std::move(w);
        }
        ex.stop();
      },
      [](std::exception_ptr) {});
  ex.run();
}

// The whole scenario on `clock` (`virtual_clock`: the same clock when it is a VirtualClock):
// start every actor, slew the four mounts, start the three K-mirrors (none of it measured), then
// `measure_s` seconds of clock time of camera and status traffic. Returns CPU seconds per clock
// second over that span; `frames_per_camera_per_3s` the camera duty achieved (1 = the goal).
double observatory_load(benchmark::State& state, core::Clock& clock,
                        core::VirtualClock* virtual_clock,
                        std::shared_ptr<const astrometry::Catalog> catalog, double measure_s,
                        double* frames_per_camera_per_3s) {
  const auto dir = std::filesystem::temp_directory_path() / "lvmagp-instruments-bench";
  std::filesystem::remove_all(dir);
  actor::Executor ex(clock);
  actor::InProcessBus bus;
  auto obs =
      sim::SimulatedObservatory::create(core::default_observatory_config(), {}, clock, catalog);
  if (!obs) {
    state.SkipWithError(obs.error().message.c_str());
    return 0.0;
  }
  sim_devices::ObservatoryActorsOptions ao;
  ao.data_dir = dir.string();
  auto actors = sim_devices::ObservatoryActors::create(
      **obs, ex,
      [&](const std::string& n) -> core::Result<std::unique_ptr<actor::Transport>> {
        return bus.connect(n);
      },
      ao);
  if (!actors) {
    state.SkipWithError(actors.error().message.c_str());
    return 0.0;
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
  run_until(ex, virtual_clock, clock.now() + std::chrono::seconds(10), [&] { return started; });
  if (!started) {
    state.SkipWithError("actors did not start");
    return 0.0;
  }
  // Point the telescopes half an hour east of the meridian at Dec -40 (high at LCO whenever the
  // bench runs: the RA of the zenith from lvm.sci.pwi, which starts at home), let them settle,
  // start the K-mirrors (not measured).
  std::string target;
  Tally probe;
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        actor::SendOptions o;
        o.time_limit_s = 60.0;
        auto op = (*client)->send_command("lvm.sci.pwi", "status", o);
        actor::CommandResult r = co_await std::move(op);
        ++probe.ended;
        const actor::Json* ra = r.keyword("ra_j2000_hours");
        if (!r.ok() || ra == nullptr || !ra->is_number()) {
          probe.error = "lvm.sci.pwi status: " + r.error_text();
          co_return;
        }
        target = std::to_string(std::fmod(ra->get<double>() + 0.5, 24.0)) + " -40";
      },
      [](std::exception_ptr) {});
  run_until(ex, virtual_clock, clock.now() + std::chrono::seconds(30),
            [&] { return probe.ended == 1; });
  if (target.empty()) {
    state.SkipWithError(probe.error.c_str());
    return 0.0;
  }
  Tally slews;
  for (const char* tel : {"sci", "skye", "skyw", "spec"}) {
    asio::co_spawn(ex.io(),
                   loop(**client, ex, std::string("lvm.") + tel + ".pwi",
                        "gotoRaDecJ2000 " + target, 0.0, clock.now(), &slews),
                   [](std::exception_ptr) {});
  }
  run_until(ex, virtual_clock, clock.now() + std::chrono::seconds(300),
            [&] { return slews.ended == 4; });
  run_until(ex, virtual_clock, clock.now() + std::chrono::seconds(5));
  Tally derotations;
  for (const char* tel : {"sci", "skye", "skyw"}) {
    asio::co_spawn(ex.io(),
                   loop(**client, ex, std::string("lvm.") + tel + ".km", "slewStart " + target, 0.0,
                        clock.now(), &derotations),
                   [](std::exception_ptr) {});
  }
  // The K-mirrors turn to their start positions (up to 90 s) and derotate while measured.
  run_until(ex, virtual_clock, clock.now() + std::chrono::seconds(1));
  if (slews.ok != 4 || derotations.ended != 0) {
    const std::string e = "setup failed: " + slews.error + derotations.error;
    state.SkipWithError(e.c_str());
    return 0.0;
  }
  const core::TimePoint t0 = clock.now();
  const core::TimePoint end = t0 + actor::seconds(measure_s);
  // One expose of an agcam takes a frame with each of its cameras: 2, 2, 2 and 1 (spec).
  std::vector<Tally> exposed(4);
  const std::vector<int> cameras = {2, 2, 2, 1};
  const std::vector<std::string> tels = {"sci", "skye", "skyw", "spec"};
  for (std::size_t i = 0; i < tels.size(); ++i) {
    const std::string agcam = "lvm." + tels[i] + ".agcam";
    asio::co_spawn(ex.io(), loop(**client, ex, agcam, "expose 2.5", 3.0, end, &exposed[i]),
                   [](std::exception_ptr) {});
    asio::co_spawn(ex.io(), loop(**client, ex, agcam, "status", 2.0, end, nullptr),
                   [](std::exception_ptr) {});
  }
  const double c0 = cpu_s();
  const core::TimePoint m0 = clock.now();
  run_until(ex, virtual_clock, end);
  const double c1 = cpu_s();
  const double span_s = std::chrono::duration<double>(clock.now() - m0).count();
  if (!derotations.error.empty()) {
    state.SkipWithError(derotations.error.c_str());
    return 0.0;
  }
  int frames = 0;
  for (std::size_t i = 0; i < tels.size(); ++i) frames += exposed[i].ok * cameras[i];
  *frames_per_camera_per_3s = frames / 7.0 / (span_s / 3.0);
  state.SetIterationTime(c1 - c0);
  actors->reset();
  client->reset();
  std::filesystem::remove_all(dir);
  return (c1 - c0) / span_s;
}

// Discrete-event (VirtualClock): CPU seconds per simulated second (= cores at speed 1, without
// waiting); real time (RealClock): CPU seconds per wall-clock second, the goal's figure.
void run_observatory(benchmark::State& state, bool real_time) {
  auto cat = astrometry::simulated_sky({});
  if (!cat) {
    state.SkipWithError(cat.error().message.c_str());
    return;
  }
  const double measure_s = static_cast<double>(state.range(0));
  double load = 0.0, duty = 0.0;
  for (auto _ : state) {
    if (real_time) {
      core::RealClock clock;
      load = observatory_load(state, clock, nullptr, cat->catalog, measure_s, &duty);
    } else {
      core::VirtualClock clock(core::TimePoint(std::chrono::seconds(1772337600)));
      load = observatory_load(state, clock, &clock, cat->catalog, measure_s, &duty);
    }
  }
  state.counters[real_time ? "cpu_s_per_wall_s" : "cpu_s_per_sim_s"] = load;
  state.counters["frames_per_cam_per_3s"] = duty;
}

void BM_ObservatoryActors(benchmark::State& state) {
  run_observatory(state, false);
}
BENCHMARK(BM_ObservatoryActors)
    ->Arg(60)
    ->Iterations(1)
    ->Repetitions(3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

void BM_ObservatoryActorsRealTime(benchmark::State& state) {
  run_observatory(state, true);
}
BENCHMARK(BM_ObservatoryActorsRealTime)
    ->Arg(30)
    ->Iterations(1)
    ->Repetitions(3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
