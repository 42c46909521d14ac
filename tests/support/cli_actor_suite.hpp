// tests/support/cli_actor_suite.hpp: one `lvmagp actor ...` as a child process (as a deployment
// runs it) on the suite's private RabbitMQ node, and a client "tester" in the test's process
// (a RealTimeWorld) that drives it. Test-only.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../../apps/lvmagp/child_process.hpp"
#include "actor/amqp_transport.hpp"
#include "actor/client.hpp"
#include "broker_suite.hpp"
#include "child_helpers.hpp"
#include "real_time_world.hpp"

namespace lvmagp::testing {

class CliActorSuite : public BrokerSuite {
 protected:
  // Spawns `lvmagp args... --amqp URL` (output to `log`), waits until it says it is running on
  // amqp (at most 30 s), then connects the client.
  void start_actor(std::vector<std::string> args, const std::filesystem::path& log_path) {
    log = log_path;
    args.insert(args.begin(), LVMAGP_CLI);
    args.insert(args.end(), {"--amqp", broker_->url()});
    auto p = app::ChildProcess::spawn(args, log.string());
    ASSERT_TRUE(p) << p.error().message;
    child = std::move(*p);
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (slurp(log).find("running on amqp") == std::string::npos) {
      ASSERT_FALSE(child->exit_status()) << args[1] << " exited:\n" << slurp(log);
      ASSERT_LT(std::chrono::steady_clock::now(), end) << "not running after 30 s:\n" << slurp(log);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    connect_client();
  }
  void TearDown() override {
    world.on_executor([this] { client.reset(); });
    world.stop();
    if (transport) transport->close();
    child.reset();
  }
  actor::CommandResult send(const std::string& actor, const std::string& command) {
    actor::SendOptions o;
    o.time_limit_s = 60.0;
    return world.run(client->send_command(actor, command, o));
  }

  actor::testing::RealTimeWorld world;
  std::filesystem::path log;
  std::unique_ptr<app::ChildProcess> child;

 private:
  void connect_client() {
    actor::AmqpOptions o;
    o.clock = &world.clock;
    o.url = broker_->url();
    o.connection_name = "tester";
    auto connected = std::make_shared<std::promise<void>>();
    auto once = std::make_shared<std::once_flag>();
    o.on_state = [connected, once](actor::ConnectionState s, const std::string&) {
      if (s == actor::ConnectionState::kConnected)
        std::call_once(*once, [&] { connected->set_value(); });
    };
    auto fut = connected->get_future();
    auto t = actor::AmqpTransport::create(o);
    ASSERT_TRUE(t) << t.error().message;
    transport = std::move(*t);
    ASSERT_EQ(fut.wait_for(std::chrono::seconds(30)), std::future_status::ready);
    world.on_executor([this] {
      actor::ClientOptions cl;
      cl.name = "tester";
      auto c = actor::Client::create(cl, *transport, world.ex);
      ASSERT_TRUE(c) << c.error().message;
      client = std::move(*c);
    });
    ASSERT_TRUE(client);
    ASSERT_TRUE(world.run(client->start()));
  }
  std::unique_ptr<actor::AmqpTransport> transport;
  std::unique_ptr<actor::Client> client;
};

}  // namespace lvmagp::testing
