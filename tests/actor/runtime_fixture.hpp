// tests/actor/runtime_fixture.hpp: a deterministic world for actor-runtime tests: the shared
// VirtualWorld (tests/support/virtual_world.hpp: a VirtualClock, an Executor driven by it, an
// InProcessBus, run() to completion with a 24 h limit) plus started actors and clients and raw
// transports to watch envelopes on the bus.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <asio/detached.hpp>

#include "../support/virtual_world.hpp"
#include "actor/actor.hpp"
#include "actor/client.hpp"
#include "actor/codec.hpp"
#include "core/clock.hpp"

namespace lvmagp::actor::testing {

using namespace std::chrono_literals;

// 2026-01-01T00:00:00Z.
inline const core::TimePoint kT0 = core::TimePoint(std::chrono::seconds(1767225600));

class World : public VirtualWorld {
 public:
  World() : VirtualWorld(kT0, std::chrono::hours(24)) {}

  // An actor on this bus, started.
  std::unique_ptr<Actor> actor(ActorOptions o, std::vector<CommandDef> commands = {}) {
    Transport& transport = attach(o.name);
    auto a = Actor::create(std::move(o), transport, ex);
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
    Transport& transport = attach(name);
    o.name = name;
    auto c = Client::create(std::move(o), transport, ex);
    EXPECT_TRUE(c);
    core::Status s = run((*c)->start());
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    return std::move(*c);
  }
  // A raw transport for publishing hand-made envelopes and watching the wire.
  Transport& raw(std::string name = "raw") { return attach(name); }
};

inline std::vector<char> codes(const CommandResult& r) {
  std::vector<char> out;
  for (const Reply& x : r.replies) out.push_back(to_char(x.code));
  return out;
}

}  // namespace lvmagp::actor::testing
