// tests/support/real_time_world.hpp: a real-time world for the hardware drivers' tests (Aravis,
// INDI): a ScaledClock at speed 1 set to a night in 2026, far from the system clock (so a driver
// that reads the system clock shows), an Executor on its own thread and an in-process bus.
// Test-only.
#pragma once

#include <chrono>
#include <future>
#include <thread>

#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "core/clock.hpp"
#include "run_on_thread.hpp"

namespace lvmagp::actor::testing {

// 2026-03-01T04:00:00Z.
inline const core::TimePoint kNight = core::TimePoint(std::chrono::seconds(1772337600));

class RealTimeWorld {
 public:
  RealTimeWorld() : runner_([this] { ex.run(); }) {}
  ~RealTimeWorld() { stop(); }
  // Stops the executor thread; objects that belong to it must be destroyed through
  // on_executor() before.
  void stop() {
    if (!runner_.joinable()) return;
    ex.stop();
    runner_.join();
  }

  // Runs `op` on the executor thread and waits for its result, at most `limit`.
  template <typename T>
  T run(asio::awaitable<T> op, std::chrono::seconds limit = std::chrono::seconds(90)) {
    return run_on_thread(ex, std::move(op), limit);
  }
  template <typename F>
  void on_executor(F fn) {
    std::promise<void> done;
    ex.post([&] {
      fn();
      done.set_value();
    });
    done.get_future().wait();
  }

  core::ScaledClock clock{kNight, 1.0};
  actor::Executor ex{clock};
  actor::InProcessBus bus;

 private:
  std::thread runner_;
};

}  // namespace lvmagp::actor::testing
