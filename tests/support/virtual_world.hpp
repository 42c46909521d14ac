// tests/support/virtual_world.hpp: the deterministic world under the actor-runtime tests
// (tests/actor/runtime_fixture.hpp) and the instrument-actor tests (tests/instruments/world.hpp):
// a VirtualClock, an Executor driven by it (discrete-event), an InProcessBus, and helpers to run a
// coroutine to completion and to advance virtual time. Each suite's World derives from it with
// its own start time and run() limit, and adds its own actors and clients. Test-only.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <asio/co_spawn.hpp>

#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "core/clock.hpp"

namespace lvmagp::actor::testing {

class VirtualWorld {
 public:
  // `t0`: the clock's start. `run_limit`: the virtual time run() waits for its coroutine, after
  // which the test fails (later timers stay pending).
  VirtualWorld(core::TimePoint t0, core::Duration run_limit)
      : clock(t0), t0_(t0), run_limit_(run_limit) {}

  core::VirtualClock clock;
  Executor ex{clock};
  InProcessBus bus;

  // Runs `coro` and every other ready handler and timer until it completes, on virtual time.
  template <class T>
  T run(asio::awaitable<T> coro) {
    std::optional<T> out;
    asio::co_spawn(ex.io(), std::move(coro), [&](std::exception_ptr e, T v) {
      if (e) std::rethrow_exception(e);
      out = std::move(v);
    });
    // Discrete-event loop that stops as soon as `coro` is done (so later timers stay pending).
    const core::TimePoint limit = clock.now() + run_limit_;
    while (!out) {
      if (ex.poll() > 0) continue;
      auto next = clock.next_due();
      if (!next || *next > limit || !clock.step()) break;
    }
    EXPECT_TRUE(out.has_value()) << "coroutine did not complete";
    if (!out) return T{};
    return std::move(*out);
  }
  // Runs everything until nothing is pending.
  void settle() { ex.run_virtual(clock); }
  // Advances virtual time by `s` seconds, running everything due.
  void advance(double s) {
    const core::TimePoint until = clock.now() + seconds(s);
    for (;;) {
      if (ex.poll() > 0) continue;
      auto next = clock.next_due();
      if (!next || *next > until) break;
      clock.step();
    }
    clock.advance_to(until);
    ex.poll();
  }
  double elapsed_s() const { return std::chrono::duration<double>(clock.now() - t0_).count(); }

  // A transport on the bus that the world keeps until it ends (after the derived world's members,
  // before the bus).
  Transport& attach(const std::string& name) {
    transports_.push_back(bus.connect(name));
    return *transports_.back();
  }

 private:
  core::TimePoint t0_;
  core::Duration run_limit_;
  std::vector<std::unique_ptr<Transport>> transports_;
};

}  // namespace lvmagp::actor::testing
