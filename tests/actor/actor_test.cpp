// The actor runtime on virtual time over the in-process bus: reply order, concurrency, time-outs,
// uniqueness, --stop, child commands, schema failures, exceptions and bad input on the wire.
// Expected texts are CLU's (sdss/clu parsers/click.py, actor.py; reference/lvm-software.md §1).
#include "actor/actor.hpp"

#include <gtest/gtest.h>

#include <set>
#include <stdexcept>

#include "runtime_fixture.hpp"

namespace lvmagp::actor {
namespace {

using testing::codes;
using testing::World;

// wait SECONDS: i {"text": "start"}, sleeps on the executor clock, i {"text": "end"}, `:`.
CommandDef wait_command(std::string name = "wait", CommandOptions o = {}) {
  return make_command(
      std::move(name), "Waits.",
      {argument("SECONDS", {.type = ParamType::float_type(), .default_value = 1.0})},
      [](CommandContext& c) -> asio::awaitable<void> {
        c.info("start");
        core::Status s = co_await c.sleep_for(seconds(c.param("seconds").get<double>()));
        if (!s) co_return;  // stopped or timed out: the runtime answers
        c.info("end");
        c.finish(Json{{"waited", c.param("seconds")}});
      },
      o);
}

ActorOptions opts(std::string name = "lvm.test") {
  ActorOptions o;
  o.name = std::move(name);
  o.version = "1.2.3";
  return o;
}

TEST(Actor, PingIsRunningThenPongWithCluHeadersOnTheWire) {
  World w;
  auto a = w.actor(opts());
  auto c = w.client();
  // Watch every reply on the wire, as any CLU client would.
  std::vector<std::shared_ptr<const Envelope>> wire;
  ASSERT_TRUE(w.raw("watcher").bind(replies_queue("watcher"),
                                    [&](const Delivery& d) { wire.push_back(d.envelope); }));
  CommandResult r = w.run(c->send_command("lvm.test", "ping"));
  ASSERT_EQ(codes(r), (std::vector<char>{'>', ':'}));
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.replies[0].keywords, Json::object());
  EXPECT_TRUE(r.replies[0].internal);   // `>` is always internal
  EXPECT_FALSE(r.replies[1].internal);  // the command was not
  EXPECT_EQ(r.replies[1].keywords, Json({{"text", "Pong."}}));
  EXPECT_EQ(r.replies[1].sender, "lvm.test");
  ASSERT_EQ(wire.size(), 2u);
  const Envelope& done = *wire[1];
  EXPECT_EQ(done.routing_key, "reply.tester.lvm.test");  // reply.{commander_id}
  EXPECT_EQ(done.correlation_id, r.command.command_id);
  EXPECT_EQ(done.content_type, "text/json");
  EXPECT_EQ(done.body, R"({"text": "Pong."})");  // Python's json.dumps separators
  ASSERT_NE(done.headers.find("message_code"), nullptr);
  EXPECT_EQ(*done.headers.find("message_code")->as_string(), ":");
  EXPECT_EQ(*done.headers.find("sender")->as_string(), "lvm.test");
  EXPECT_EQ(*done.headers.find("commander_id")->as_string(), "tester.lvm.test");
  EXPECT_EQ(*done.headers.find("internal")->as_bool(), false);
  EXPECT_EQ(done.timestamp_s, static_cast<std::uint64_t>(1767225600));  // the virtual clock
}

TEST(Actor, TwoCommandsInterleaveOnVirtualTime) {
  World w;
  auto a = w.actor(opts(), {wait_command()});
  auto c = w.client();
  std::vector<std::pair<std::string, double>> seen;  // (command, virtual seconds) per reply
  auto run_two = [&]() -> asio::awaitable<int> {
    std::vector<CommandResult> results;
    int finished = 0;
    for (const char* s : {"wait 10", "wait 4"}) {
      SendOptions o;
      std::string tag = s;
      o.on_reply = [&, tag](const Reply& r) {
        seen.emplace_back(tag + " " + to_char(r.code), w.elapsed_s());
      };
      c->send_command("lvm.test", s, o, [&](CommandResult r) {
        EXPECT_TRUE(r.ok()) << r.error_text();
        ++finished;
      });
    }
    while (finished < 2) co_await sleep_for(w.ex, std::chrono::milliseconds(500));
    co_return finished;
  };
  EXPECT_EQ(w.run(run_two()), 2);
  // Both start at t=0 (the order of their first replies is the executor's FIFO and not part of
  // the contract); then the short one ends at 4 s while the long one still runs, and the long
  // one at 10 s. Exact: virtual time has no jitter.
  ASSERT_EQ(seen.size(), 8u);
  std::multiset<std::pair<std::string, double>> start(seen.begin(), seen.begin() + 4);
  std::multiset<std::pair<std::string, double>> want_start = {
      {"wait 10 >", 0}, {"wait 10 i", 0}, {"wait 4 >", 0}, {"wait 4 i", 0}};
  EXPECT_EQ(start, want_start);
  std::vector<std::pair<std::string, double>> rest(seen.begin() + 4, seen.end());
  std::vector<std::pair<std::string, double>> want_rest = {
      {"wait 4 i", 4}, {"wait 4 :", 4}, {"wait 10 i", 10}, {"wait 10 :", 10}};
  EXPECT_EQ(rest, want_rest);
  EXPECT_EQ(a->running(), 0u);
}

TEST(Actor, TimeoutFailsWithCluTextAtTheVirtualDeadline) {
  World w;
  auto a = w.actor(opts(), {wait_command("slow", {.timeout_s = 2})});
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.test", "slow 60"));
  ASSERT_EQ(codes(r), (std::vector<char>{'>', 'i', 'f'}));
  EXPECT_EQ(r.replies.back().keywords, Json({{"error", "Command timed out after 2 seconds."}}));
  EXPECT_DOUBLE_EQ(w.elapsed_s(), 2.0);
  EXPECT_EQ(a->running(), 0u);
  EXPECT_EQ(w.clock.pending(), 0u);  // the handler's 60 s clock timer was removed
}

TEST(Actor, UniqueCommandRejectsASecondWhileTheFirstRuns) {
  World w;
  auto a = w.actor(opts(), {wait_command("exclusive", {.unique = true})});
  auto c = w.client();
  auto both = [&]() -> asio::awaitable<std::vector<CommandResult>> {
    std::vector<CommandResult> out(2);
    int done = 0;
    c->send_command("lvm.test", "exclusive 5", {}, [&](CommandResult r) {
      out[0] = std::move(r);
      ++done;
    });
    co_await sleep_for(w.ex, std::chrono::seconds(1));
    c->send_command("lvm.test", "exclusive 1", {}, [&](CommandResult r) {
      out[1] = std::move(r);
      ++done;
    });
    while (done < 2) co_await sleep_for(w.ex, std::chrono::milliseconds(100));
    co_return out;
  };
  auto r = w.run(both());
  EXPECT_TRUE(r[0].ok());
  ASSERT_EQ(codes(r[1]), (std::vector<char>{'>', 'f'}));
  EXPECT_EQ(r[1].error_text(), "Another command with name exclusive is already running.");
  // After the first ended, a new one runs.
  EXPECT_TRUE(w.run(c->send_command("lvm.test", "exclusive 1")).ok());
}

TEST(Actor, StopCancelsTheRunningCommand) {
  World w;
  auto a = w.actor(opts(), {wait_command("expose", {.cancellable = true})});
  auto c = w.client();
  CommandResult none = w.run(c->send_command("lvm.test", "expose --stop"));
  EXPECT_EQ(none.error_text(), "Cannot find a running command expose.");
  auto scenario = [&]() -> asio::awaitable<std::vector<CommandResult>> {
    std::vector<CommandResult> out(2);
    int done = 0;
    c->send_command("lvm.test", "expose 900", {}, [&](CommandResult r) {
      out[0] = std::move(r);
      ++done;
    });
    co_await sleep_for(w.ex, std::chrono::seconds(3));
    auto stop = c->send_command("lvm.test", "expose --stop");
    out[1] = co_await std::move(stop);
    while (done < 1) co_await sleep_for(w.ex, std::chrono::milliseconds(100));
    co_return out;
  };
  auto r = w.run(scenario());
  ASSERT_EQ(codes(r[0]), (std::vector<char>{'>', 'i', 'f'}));
  EXPECT_EQ(r[0].error_text(), "This command has been cancelled.");
  ASSERT_EQ(codes(r[1]), (std::vector<char>{'>', ':'}));
  EXPECT_EQ(*r[1].keyword("text"), "Command has been stopped.");
  EXPECT_DOUBLE_EQ(w.elapsed_s(), 3.0);  // not 900
  EXPECT_EQ(a->running(), 0u);
}

TEST(Actor, ChildCommandToAnotherActorCarriesTheCommanderChain) {
  World w;
  std::string seen_commander;
  auto b = w.actor(opts("lvm.b"), {make_sync_command("whoami", "", {}, [&](CommandContext& c) {
                     seen_commander = c.command().commander_id;
                     c.finish(Json{{"text", "b here"}});
                   })});
  auto a = w.actor(
      opts("lvm.a"), {make_command("relay", "", {}, [](CommandContext& c) -> asio::awaitable<void> {
        auto op = c.send_command("lvm.b", "whoami");
        CommandResult child = co_await std::move(op);
        if (!child.ok()) {
          c.fail(child.error_text());
          co_return;
        }
        c.finish(Json{{"text", "b said: " + child.keyword("text")->get<std::string>()}});
      })});
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.a", "relay"));
  ASSERT_TRUE(r.ok()) << r.error_text();
  EXPECT_EQ(*r.keyword("text"), "b said: b here");
  EXPECT_EQ(seen_commander, "tester.lvm.a.lvm.b");  // "{parent commander}.{consumer}"
  // A child command to an actor that is not running fails at once with CLU's routing text.
  auto lone =
      w.actor(opts("lvm.lone"),
              {make_command("relay", "", {}, [](CommandContext& c) -> asio::awaitable<void> {
                auto op = c.send_command("lvm.nobody", "ping");
                CommandResult child = co_await std::move(op);
                c.fail(child.error_text());
              })});
  CommandResult f = w.run(c->send_command("lvm.lone", "relay"));
  EXPECT_EQ(f.error_text(), "Failed routing message to consumer 'lvm.nobody'.");
  EXPECT_DOUBLE_EQ(w.elapsed_s(), 0.0);
}

// A command awaiting a child command that never ends is cancelled by its own time-out: the
// awaited send_command returns kCancelled at once (the child is forgotten by the actor's client,
// no clock timer is left) and the command fails with CLU's time-out text.
TEST(Actor, TimeoutCancelsAnAwaitedChildCommand) {
  World w;
  Transport& silent = w.raw("silent");
  int received = 0;
  ASSERT_TRUE(silent.bind(commands_queue("lvm.silent"), [&](const Delivery&) { ++received; }));
  std::optional<CommandStatus> child_status;
  auto a = w.actor(opts("lvm.a"), {make_command("relay", "", {},
                                                [&](CommandContext& c) -> asio::awaitable<void> {
                                                  auto op = c.send_command("lvm.silent", "ping");
                                                  CommandResult child = co_await std::move(op);
                                                  child_status = child.status;
                                                  co_return;
                                                },
                                                {.timeout_s = 3})});
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.a", "relay"));
  EXPECT_EQ(received, 1);
  ASSERT_EQ(codes(r), (std::vector<char>{'>', 'f'}));
  EXPECT_EQ(r.replies.back().keywords, Json({{"error", "Command timed out after 3 seconds."}}));
  EXPECT_DOUBLE_EQ(w.elapsed_s(), 3.0);
  EXPECT_EQ(child_status, CommandStatus::kCancelled);
  EXPECT_EQ(a->running(), 0u);
  EXPECT_EQ(a->client().running(), 0u);
  EXPECT_EQ(w.clock.pending(), 0u);
}

TEST(Actor, RepliesThatFailTheSchemaBecomeErrorsAndTheFinalOneStillEnds) {
  World w;
  ActorOptions o = opts();
  o.schema = Json::parse(R"({"type": "object", "properties": {
      "temperature": {"type": "number"}, "state": {"enum": ["idle", "busy"]}}})");
  auto a = w.actor(
      o, {make_sync_command("report", "", {argument("MODE", {.type = ParamType::int_type()})},
                            [](CommandContext& c) {
                              const int mode = c.param("mode").get<int>();
                              c.info(Json{{"temperature", mode == 0 ? Json(12.5) : Json("warm")}});
                              c.info(Json{{"state", "idle"}});
                              if (mode == 2) {
                                c.finish(Json{{"state", "asleep"}});
                              } else {
                                c.finish(Json{{"undeclared", 1}});
                              }
                            })});
  auto c = w.client();
  CommandResult bad = w.run(c->send_command("lvm.test", "report 1"));
  ASSERT_EQ(codes(bad), (std::vector<char>{'>', 'e', 'i', 'f'}));
  const std::string e1 = bad.replies[1].keywords["error"].get<std::string>();
  EXPECT_NE(e1.find("Failed validating the reply"), std::string::npos) << e1;
  EXPECT_NE(e1.find("$.temperature"), std::string::npos) << e1;
  const std::string e3 = bad.replies[3].keywords["error"].get<std::string>();
  EXPECT_NE(e3.find("additional property \"undeclared\""), std::string::npos) << e3;
  CommandResult enum_bad = w.run(c->send_command("lvm.test", "report 2"));
  ASSERT_EQ(codes(enum_bad),
            (std::vector<char>{'>', 'e', 'i', 'f'}));  // "warm" again, then the enum
  EXPECT_NE(enum_bad.error_text().find("$.state"), std::string::npos);
}

TEST(Actor, ExceptionsBecomeTheCluErrorObjectAndText) {
  World w;
  auto a = w.actor(opts(),
                   {make_command("boom", "", {},
                                 [](CommandContext&) -> asio::awaitable<void> {
                                   throw std::runtime_error("mirror stuck");
                                   co_return;
                                 }),
                    make_sync_command("sboom", "", {},
                                      [](CommandContext&) { throw std::invalid_argument("bad"); }),
                    make_sync_command("lazy", "", {}, [](CommandContext&) {})});
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.test", "boom"));
  ASSERT_EQ(codes(r), (std::vector<char>{'>', 'e', 'f'}));
  const Json& ex = r.replies[1].keywords["exception"];
  EXPECT_EQ(ex["type"], "std::runtime_error");
  EXPECT_EQ(ex["message"], "mirror stuck");
  EXPECT_EQ(r.error_text(),
            "Command 'boom' failed because of an uncaught error 'std::runtime_error: mirror "
            "stuck'. See traceback in the log for more information.");
  CommandResult s = w.run(c->send_command("lvm.test", "sboom"));
  EXPECT_EQ(codes(s), (std::vector<char>{'>', 'e', 'f'}));
  // A handler that returns without finishing still ends the command.
  EXPECT_EQ(codes(w.run(c->send_command("lvm.test", "lazy"))), (std::vector<char>{'>', ':'}));
}

TEST(Actor, UnknownCommandsAndBadArgumentsGetHelpThenCluFailure) {
  World w;
  auto a = w.actor(opts(), {wait_command()});
  auto c = w.client();
  CommandResult u = w.run(c->send_command("lvm.test", "fly"));
  ASSERT_EQ(codes(u), (std::vector<char>{'>', 'w', 'f'}));
  EXPECT_TRUE(u.replies[1].keywords["help"].is_array());
  EXPECT_EQ(u.error_text(), "Command 'fly' does not exist or cannot be parsed.");
  CommandResult t = w.run(c->send_command("lvm.test", "wait soon"));
  EXPECT_EQ(t.error_text(), "Command 'wait soon' does not exist or cannot be parsed.");
  CommandResult e = w.run(c->send_command("lvm.test", ""));
  EXPECT_EQ(codes(e).back(), 'f');  // CLU never answers an empty command; we do
}

TEST(Actor, BadMessagesOnTheWireGetAnFOrAreDroppedAndTheActorKeepsServing) {
  World w;
  auto a = w.actor(opts());
  auto c = w.client();
  Transport& raw = w.raw("raw");
  std::vector<Reply> replies;
  ASSERT_TRUE(raw.bind(replies_queue("raw"), [&](const Delivery& d) {
    if (auto r = decode_reply(*d); r && r->commander_id && *r->commander_id == "raw.lvm.test") {
      replies.push_back(*r);
    }
  }));
  auto send = [&](std::string body, FieldTable headers) {
    Envelope e;
    e.routing_key = "command.lvm.test";
    e.content_type = "text/json";
    e.body = std::move(body);
    e.headers = std::move(headers);
    raw.publish(e);
    w.settle();
  };
  FieldTable ids{{"command_id", "id-1"}, {"commander_id", "raw.lvm.test"}};
  send("not json {", ids);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].code, MessageCode::kFailed);
  EXPECT_NE(replies[0].keywords["error"].get<std::string>().find(
                "Could not parse the following as a command"),
            std::string::npos);
  FieldTable wrong = ids;
  wrong.set("internal", "yes");  // a string where CLU sends a bool
  send(R"({"command_string": "ping"})", wrong);
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[1].code, MessageCode::kFailed);
  send("garbage", {});  // no ids at all: nobody to answer
  EXPECT_EQ(a->dropped(), 1u);
  EXPECT_EQ(replies.size(), 2u);
  // A 10 MB command string: `>` then a short `f` (the text is not echoed back).
  Json big = {{"command_string", "ping " + std::string(10 << 20, 'x')}};
  send(dump_json(big), ids);
  ASSERT_EQ(replies.size(), 4u);
  EXPECT_EQ(replies[2].code, MessageCode::kRunning);
  EXPECT_EQ(replies[3].code, MessageCode::kFailed);
  EXPECT_LT(dump_json(replies[3].keywords).size(), 200u);
  EXPECT_NE(replies[3].keywords["error"].get<std::string>().find("exceeds the limit of 65536"),
            std::string::npos);
  // Still serving.
  EXPECT_TRUE(w.run(c->send_command("lvm.test", "ping")).ok());
  EXPECT_EQ(a->commands_received(), 5u);
}

TEST(Actor, ClientTimeLimitEndsTheWaitOnVirtualTime) {
  World w;
  auto a = w.actor(opts(), {wait_command()});
  auto c = w.client();
  SendOptions o;
  o.time_limit_s = 5;
  CommandResult r = w.run(c->send_command("lvm.test", "wait 100", o));
  EXPECT_TRUE(r.timed_out);
  EXPECT_EQ(r.status, CommandStatus::kTimedOut);
  EXPECT_EQ(codes(r), (std::vector<char>{'>', 'i'}));
  EXPECT_DOUBLE_EQ(w.elapsed_s(), 5.0);
  EXPECT_EQ(c->running(), 0u);
}

TEST(Actor, BroadcastsAndOptionsAreChecked) {
  World w;
  ActorOptions bad;
  Transport& t = w.raw("x");
  auto none = Actor::create(bad, t, w.ex);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("ActorOptions.name"), std::string::npos);
  ActorOptions s = opts();
  s.schema = Json::parse(R"({"type": "array"})");
  EXPECT_FALSE(Actor::create(s, t, w.ex));
  auto a = Actor::create(opts("lvm.dup"), t, w.ex);
  ASSERT_TRUE(a);
  EXPECT_FALSE((*a)->add_command(make_sync_command("ping", "", {}, [](CommandContext&) {})));
  CommandDef no_handler;
  no_handler.name = "nothing";
  EXPECT_FALSE((*a)->add_command(no_handler));
}

}  // namespace
}  // namespace lvmagp::actor
