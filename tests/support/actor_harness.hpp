// tests/support/actor_harness.hpp: an instrument actor under test on a RealTimeWorld's bus, and a
// client "tester" that drives it, for the hardware drivers' actor tests. Test-only.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "actor/client.hpp"
#include "instruments/instrument_actor.hpp"
#include "real_time_world.hpp"

namespace lvmagp::actor::testing {

class ActorHarness {
 public:
  // Builds the actor with make(transport) on the executor thread (a Result of a unique_ptr to an
  // InstrumentActor) and the client, and starts both.
  template <class Make>
  ::testing::AssertionResult start(RealTimeWorld& world, const std::string& actor_name, Make make) {
    world_ = &world;
    actor_name_ = actor_name;
    actor_transport_ = world.bus.connect(actor_name);
    client_transport_ = world.bus.connect("tester");
    std::string error;
    world.on_executor([&] {
      auto a = make(*actor_transport_);
      if (!a) {
        error = a.error().message;
        return;
      }
      actor = std::move(*a);
      ClientOptions cl;
      cl.name = "tester";
      auto c = Client::create(cl, *client_transport_, world.ex);
      if (!c) {
        error = c.error().message;
        return;
      }
      client = std::move(*c);
    });
    if (!error.empty()) return ::testing::AssertionFailure() << error;
    if (auto s = world.run(actor->start()); !s)
      return ::testing::AssertionFailure() << s.error().message;
    if (auto s = world.run(client->start()); !s)
      return ::testing::AssertionFailure() << s.error().message;
    return ::testing::AssertionSuccess();
  }
  CommandResult send(const std::string& command, double time_limit_s = 60.0) {
    SendOptions o;
    o.time_limit_s = time_limit_s;
    return world_->run(client->send_command(actor_name_, command, o));
  }
  // Destroys the client and the actor on the executor thread (call before the devices go).
  void reset() {
    if (world_ == nullptr) return;
    world_->on_executor([this] {
      client.reset();
      actor.reset();
    });
  }

  std::unique_ptr<instruments::InstrumentActor> actor;
  std::unique_ptr<Client> client;

 private:
  RealTimeWorld* world_ = nullptr;
  std::string actor_name_;
  std::unique_ptr<Transport> actor_transport_, client_transport_;
};

}  // namespace lvmagp::actor::testing
