// tests/actor/runtime_fixture.hpp: a deterministic world for actor-runtime tests: a VirtualClock,
// an Executor driven by it (discrete-event), an InProcessBus, and helpers to run coroutines to
// completion and to watch raw envelopes on the bus.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <asio/co_spawn.hpp>
#include <asio/detached.hpp>

#include "actor/actor.hpp"
#include "actor/client.hpp"
#include "actor/codec.hpp"
#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "core/clock.hpp"

namespace lvmagp::actor::testing {

using namespace std::chrono_literals;

// 2026-01-01T00:00:00Z.
inline const core::TimePoint kT0 = core::TimePoint(std::chrono::seconds(1767225600));

class World {
 public:
  core::VirtualClock clock{kT0};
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
    const core::TimePoint limit = clock.now() + std::chrono::hours(24);
    while (!out) {
      if (ex.poll() > 0) continue;
      auto next = clock.next_due();
      if (!next || *next > limit || !clock.step()) break;
    }
    EXPECT_TRUE(out.has_value()) << "coroutine did not complete";
    if (!out) return T{};
    return std::move(*out);
  }
  void settle() { ex.run_virtual(clock); }

  // An actor on this bus, started.
  std::unique_ptr<Actor> actor(ActorOptions o, std::vector<CommandDef> commands = {}) {
    transports_.push_back(bus.connect(o.name));
    auto a = Actor::create(std::move(o), *transports_.back(), ex);
    EXPECT_TRUE(a) << (a ? "" : a.error().message);
    if (!a) return nullptr;
    for (auto& c : commands) {
      auto st = (*a)->add_command(std::move(c));
      EXPECT_TRUE(st) << (st ? "" : st.error().message);
    }
    core::Status s = run((*a)->start());
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    return std::move(*a);
  }
  std::unique_ptr<Client> client(std::string name = "tester", ClientOptions o = {}) {
    transports_.push_back(bus.connect(name));
    o.name = name;
    auto c = Client::create(std::move(o), *transports_.back(), ex);
    EXPECT_TRUE(c);
    core::Status s = run((*c)->start());
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    return std::move(*c);
  }
  // A raw transport for publishing hand-made envelopes and watching the wire.
  Transport& raw(std::string name = "raw") {
    transports_.push_back(bus.connect(name));
    return *transports_.back();
  }
  double elapsed_s() const { return std::chrono::duration<double>(clock.now() - kT0).count(); }

 private:
  std::vector<std::unique_ptr<Transport>> transports_;
};

inline std::vector<char> codes(const CommandResult& r) {
  std::vector<char> out;
  for (const Reply& x : r.replies) out.push_back(to_char(x.code));
  return out;
}

}  // namespace lvmagp::actor::testing
