// tests/instruments/world.hpp: a deterministic world for the instrument-actor tests: the shared
// VirtualWorld (tests/support/virtual_world.hpp: a VirtualClock, an Executor driven by it, an
// InProcessBus, run() to completion with a 2 h limit, advance()) plus a client, and helpers to
// run a command to completion on virtual time and to check replies against the actor's schema.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>

#include "../support/virtual_world.hpp"
#include "actor/client.hpp"
#include "actor/schema.hpp"
#include "core/clock.hpp"
#include "instruments/instrument_actor.hpp"

namespace lvmagp::instruments::testing {

// 2026-03-01T04:00:00Z: night at LCO.
inline const core::TimePoint kT0 = core::TimePoint(std::chrono::seconds(1772337600));

class World : public actor::testing::VirtualWorld {
 public:
  World() : VirtualWorld(kT0, std::chrono::hours(2)) {}

  std::unique_ptr<actor::Transport> connect(const std::string& name) { return bus.connect(name); }

  actor::Client& client() {
    if (!client_) {
      actor::Transport& transport = attach("tester");
      actor::ClientOptions o;
      o.name = "tester";
      o.seed = 7;
      auto c = actor::Client::create(o, transport, ex);
      EXPECT_TRUE(c);
      client_ = std::move(*c);
      core::Status s = run(client_->start());
      EXPECT_TRUE(s);
    }
    return *client_;
  }
  actor::CommandResult send(const std::string& actor, const std::string& command) {
    actor::SendOptions o;
    o.time_limit_s = 3600.0;
    return run(client().send_command(actor, command, o));
  }
  // Starts `a` on this world.
  void start(InstrumentActor& a) {
    core::Status s = run(a.start());
    ASSERT_TRUE(s) << s.error().message;
  }

  std::unique_ptr<actor::Client> client_;
};

inline std::string codes(const actor::CommandResult& r) {
  std::string out;
  for (const auto& x : r.replies) out.push_back(actor::to_char(x.code));
  return out;
}

// Every reply body validates against the actor's prepared schema.
inline void expect_schema_valid(const actor::Json& prepared, const actor::CommandResult& r) {
  auto schema = actor::Schema::create(prepared);
  ASSERT_TRUE(schema) << schema.error().message;
  for (const auto& x : r.replies) {
    auto st = schema->validate(x.keywords);
    EXPECT_TRUE(st) << (st ? "" : st.error().message) << " in " << actor::dump_json(x.keywords);
  }
}

inline const actor::Json& last(const actor::CommandResult& r) {
  return r.replies.back().keywords;
}

}  // namespace lvmagp::instruments::testing
