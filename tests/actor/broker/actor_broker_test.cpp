// The actor runtime end to end over a private RabbitMQ node (tests/support/rabbitmq.sh): a Python
// CLU client (pika) checks a C++ actor's wire format; the C++ client drives a pika CLU actor; a
// broker restart during a running command ends it (failure or reply, never a hang) and the actor
// serves again afterwards; the `lvmagp send` CLI and its exit codes. Real time throughout; every
// wait has a time limit.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <asio/co_spawn.hpp>

#include "../../support/broker_suite.hpp"
#include "actor/actor.hpp"
#include "actor/amqp_transport.hpp"
#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "lvmagp/commands.hpp"

namespace lvmagp::actor {
namespace {

using namespace std::chrono_literals;

const std::string kPikaClient = std::string(LVMAGP_SOURCE_DIR) + "/tests/actor/pika_clu_client.py";
const std::string kPikaActor = std::string(LVMAGP_SOURCE_DIR) + "/tests/actor/pika_clu_actor.py";

// One participant: its transport, an executor running on its own thread.
class Node {
 public:
  Node(const std::string& url, const std::string& name) {
    AmqpOptions o;
    o.clock = &clock_;
    o.url = url;
    o.connection_name = name;
    o.heartbeat_s = 2;
    auto connected = std::make_shared<std::promise<void>>();
    auto once = std::make_shared<std::once_flag>();
    o.on_state = [connected, once](ConnectionState s, const std::string&) {
      if (s == ConnectionState::kConnected) std::call_once(*once, [&] { connected->set_value(); });
    };
    auto fut = connected->get_future();
    auto t = AmqpTransport::create(o);
    EXPECT_TRUE(t);
    transport_ = std::move(*t);
    EXPECT_EQ(fut.wait_for(30s), std::future_status::ready) << name << " did not connect";
    thread_ = std::thread([this] { ex_.run(); });
  }
  ~Node() {
    // Objects living on the executor go on its thread, then the thread stops.
    std::promise<void> p;
    asio::post(ex_.io(), [&] {
      actor_.reset();
      client_.reset();
      p.set_value();
    });
    p.get_future().wait_for(10s);
    ex_.stop();
    thread_.join();
    transport_->close();
  }

  // Runs `coro` on the executor and waits (at most `limit`) for its value.
  template <class T>
  T run(asio::awaitable<T> coro, std::chrono::seconds limit = 60s) {
    auto p = std::make_shared<std::promise<T>>();
    auto f = p->get_future();
    asio::co_spawn(ex_.io(), std::move(coro),
                   [p](std::exception_ptr, T v) { p->set_value(std::move(v)); });
    EXPECT_EQ(f.wait_for(limit), std::future_status::ready) << "no result in time";
    return f.get();
  }

  Client& client(const std::string& name) {
    ClientOptions o;
    o.name = name;
    auto c = Client::create(o, *transport_, ex_);
    EXPECT_TRUE(c);
    client_ = std::move(*c);
    EXPECT_TRUE(run(client_->start()));
    return *client_;
  }
  Actor& actor(ActorOptions o, std::vector<CommandDef> commands) {
    auto a = Actor::create(std::move(o), *transport_, ex_);
    EXPECT_TRUE(a);
    actor_ = std::move(*a);
    for (auto& c : commands) EXPECT_TRUE(actor_->add_command(std::move(c)));
    core::Status s = run(actor_->start());
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    return *actor_;
  }
  AmqpTransport& transport() { return *transport_; }

 private:
  core::RealClock clock_;
  std::unique_ptr<AmqpTransport> transport_;
  Executor ex_{clock_};
  std::unique_ptr<Client> client_;
  std::unique_ptr<Actor> actor_;
  std::thread thread_;
};

std::vector<CommandDef> test_commands() {
  return {make_sync_command("nan", "Replies with NaN.", {},
                            [](CommandContext& c) {
                              c.finish(Json{{"value", std::numeric_limits<double>::quiet_NaN()}});
                            }),
          make_command("wait", "Waits.", {argument("SECONDS", {.type = ParamType::float_type()})},
                       [](CommandContext& c) -> asio::awaitable<void> {
                         c.info("waiting");
                         // No temporaries inside co_await (GCC 12): the awaitable first.
                         const double wait_s = c.param("seconds").get<double>();
                         auto sleep = c.sleep_for(seconds(wait_s));
                         if (co_await std::move(sleep)) c.finish("waited");
                       }),
          make_sync_command("crash", "Ends with a critical failure.", {}, [](CommandContext& c) {
            c.write(MessageCode::kCritical, Json{{"error", "on fire"}});
          })};
}

// One broker for the whole suite (a node takes seconds to boot).
class ActorBroker : public testing::BrokerSuite {};

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

TEST_F(ActorBroker, PikaClientSeesCluWireFormatFromTheCppActor) {
  Node node(broker_->url(), "lvm.test.wire");
  ActorOptions o;
  o.name = "lvm.test.wire";
  o.schema = Json::parse(R"({"type": "object", "properties": {"value": {"type": "number"}}})");
  node.actor(o, test_commands());
  int status = -1;
  auto lines = run_python(kPikaClient, "lvm.test.wire", &status);
  EXPECT_EQ(status, 0) << joined(lines);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back(), "OK") << joined(lines);
}

TEST_F(ActorBroker, CppClientDrivesAPikaCluActor) {
  Node node(broker_->url(), "lvm.test.driver");
  Client& c = node.client("lvm.test.driver");
  std::thread peer;
  std::promise<void> ready;
  int status = -1;
  peer = std::thread([&] {
    bool signalled = false;
    run_python(kPikaActor, "lvm.py.actor 20", &status, [&] {
      signalled = true;
      ready.set_value();
    });
    if (!signalled) ready.set_value();
  });
  ASSERT_EQ(ready.get_future().wait_for(30s), std::future_status::ready);
  SendOptions o;
  o.time_limit_s = 20;
  CommandResult add = node.run(c.send_command("lvm.py.actor", "add 2 3.5", o));
  ASSERT_TRUE(add.ok()) << add.error_text();
  std::vector<char> want = {'>', 'i', ':'};
  std::vector<char> got;
  for (const Reply& r : add.replies) got.push_back(to_char(r.code));
  EXPECT_EQ(got, want);
  EXPECT_TRUE(add.replies[0].internal);
  EXPECT_EQ(add.replies[0].sender, "lvm.py.actor");
  EXPECT_DOUBLE_EQ(add.keyword("sum")->get<double>(), 5.5);
  CommandResult nan = node.run(c.send_command("lvm.py.actor", "nan", o));
  ASSERT_TRUE(nan.ok());
  EXPECT_TRUE(std::isnan(nan.keyword("value")->get<double>()));  // Python's bare NaN token
  CommandResult f = node.run(c.send_command("lvm.py.actor", "fail", o));
  EXPECT_EQ(f.status, CommandStatus::kFailed);
  EXPECT_EQ(f.error_text(), "asked to fail");
  CommandResult none = node.run(c.send_command("lvm.py.nobody", "ping", o));
  EXPECT_EQ(none.error_text(), "Failed routing message to consumer 'lvm.py.nobody'.");
  // The model of the Python actor was kept from its replies.
  const KeywordModel* m = c.models().find("lvm.py.actor");
  ASSERT_NE(m, nullptr);
  EXPECT_DOUBLE_EQ(m->get("sum")->value.get<double>(), 5.5);
  CommandResult quit = node.run(c.send_command("lvm.py.actor", "quit", o));
  EXPECT_TRUE(quit.ok()) << quit.error_text();
  peer.join();
  EXPECT_EQ(status, 0);
}

TEST_F(ActorBroker, BrokerRestartDuringACommandEndsItAndTheActorServesAfter) {
  Node actor_node(broker_->url(), "lvm.test.restart");
  actor_node.actor(
      [] {
        ActorOptions o;
        o.name = "lvm.test.restart";
        return o;
      }(),
      test_commands());
  Node client_node(broker_->url(), "lvm.test.restart.client");
  Client& c = client_node.client("lvm.test.restart.client");
  SendOptions o;
  o.time_limit_s = 60;  // a bound for the test only; the loss must end it much sooner
  auto p = std::make_shared<std::promise<CommandResult>>();
  auto f = p->get_future();
  std::thread sender(
      [&] { p->set_value(client_node.run(c.send_command("lvm.test.restart", "wait 4", o), 90s)); });
  std::this_thread::sleep_for(1s);  // test-only real wait: the command is running on the actor
  broker_->stop();
  ASSERT_EQ(f.wait_for(60s), std::future_status::ready) << "the client hung after the broker died";
  sender.join();
  CommandResult r = f.get();
  EXPECT_FALSE(r.timed_out);
  EXPECT_TRUE(r.ok() || r.status == CommandStatus::kFailed) << static_cast<int>(r.status);
  if (!r.ok()) {
    EXPECT_NE(r.error_text().find("Lost the connection"), std::string::npos) << r.error_text();
  }
  ASSERT_TRUE(broker_->start_node());
  // Both reconnect with backoff; then the actor serves again (retry ping until it answers).
  bool served = false;
  for (int i = 0; i < 60 && !served; ++i) {
    SendOptions po;
    po.time_limit_s = 5;
    CommandResult ping = client_node.run(c.send_command("lvm.test.restart", "ping", po), 30s);
    served = ping.ok();
    if (!served) std::this_thread::sleep_for(500ms);
  }
  EXPECT_TRUE(served) << "the actor did not serve after the broker came back";
}

TEST_F(ActorBroker, SendCliPrintsRepliesAndMapsCodesToExitStatus) {
  Node node(broker_->url(), "lvm.test.cli");
  ActorOptions o;
  o.name = "lvm.test.cli";
  node.actor(o, test_commands());
  auto send = [&](std::vector<std::string> args, std::string* out_text) {
    // `lvmagp send ARGS...` as commands_main.cpp runs it, with only the send subcommand.
    std::vector<std::string> argv = {"send"};
    argv.insert(argv.end(), args.begin(), args.end());
    std::reverse(argv.begin(), argv.end());  // CLI11 parses a reversed vector
    std::ostringstream out, err;
    app::Context ctx{out, err};
    CLI::App root("lvmagp");
    root.require_subcommand(1);
    app::add_send_command(root, ctx);
    int code = 0;
    try {
      root.parse(argv);
      code = ctx.exit_code;
    } catch (const CLI::ParseError& e) {
      code = root.exit(e, out, err) == 0 ? 0 : 2;
    }
    *out_text = out.str() + err.str();
    return code;
  };
  const std::string url = broker_->url();
  std::string text;
  EXPECT_EQ(send({"lvm.test.cli", "ping", "--amqp", url}, &text), 0) << text;
  EXPECT_NE(text.find("lvm.test.cli : {\"text\": \"Pong.\"}"), std::string::npos) << text;
  EXPECT_EQ(send({"lvm.test.cli", "ping", "--amqp", url, "--json"}, &text), 0) << text;
  EXPECT_NE(text.find("\"code\": \":\""), std::string::npos) << text;
  EXPECT_EQ(send({"lvm.test.cli", "fly", "--amqp", url}, &text), 1) << text;
  EXPECT_NE(text.find("Command 'fly' does not exist or cannot be parsed."), std::string::npos)
      << text;
  EXPECT_EQ(send({"lvm.test.cli", "crash", "--amqp", url}, &text), 2) << text;
  EXPECT_NE(text.find("on fire"), std::string::npos) << text;
  EXPECT_EQ(send({"lvm.nobody", "ping", "--amqp", url}, &text), 1) << text;
  EXPECT_NE(text.find("Failed routing message to consumer 'lvm.nobody'."), std::string::npos);
  EXPECT_EQ(send({"lvm.test.cli", "wait 30", "--amqp", url, "--timeout", "1"}, &text), 3) << text;
  EXPECT_EQ(
      send({"lvm.test.cli", "ping", "--amqp", "amqp://guest:guest@127.0.0.1:1/", "--timeout", "2"},
           &text),
      4)
      << text;
  unsetenv("LVMAGP_AMQP_URL");
  EXPECT_EQ(send({"lvm.test.cli", "ping"}, &text), 4);
  EXPECT_NE(text.find("LVMAGP_AMQP_URL"), std::string::npos) << text;
}

}  // namespace
}  // namespace lvmagp::actor
