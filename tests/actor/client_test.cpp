// The client alone: ids, commander ids, routing failures, connection loss, reply validation and
// callbacks, against hand-made replies on the in-process bus.
#include "actor/client.hpp"

#include <gtest/gtest.h>

#include <regex>

#include "runtime_fixture.hpp"

namespace lvmagp::actor {
namespace {

using testing::codes;
using testing::World;

TEST(Client, Uuid4IsCanonicalAndSeeded) {
  std::uint64_t a = 7, b = 7;
  const std::string u = make_uuid4(a);
  EXPECT_TRUE(std::regex_match(
      u, std::regex("[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}")))
      << u;
  EXPECT_EQ(u, make_uuid4(b));
  EXPECT_NE(make_uuid4(a), u);
}

TEST(Client, SendsCluCommandAndMatchesRepliesByCorrelationId) {
  World w;
  Transport& fake_actor = w.raw("fake");
  std::vector<Envelope> got;
  ASSERT_TRUE(
      fake_actor.bind(commands_queue("lvm.fake"), [&](const Delivery& d) { got.push_back(*d); }));
  auto c = w.client("lvm.gort");
  std::vector<char> callback_codes;
  SendOptions o;
  o.on_reply = [&](const Reply& r) { callback_codes.push_back(to_char(r.code)); };
  auto scenario = [&]() -> asio::awaitable<CommandResult> {
    CommandResult r;
    bool done = false;
    c->send_command("lvm.fake", "status --verbose", o, [&](CommandResult x) {
      r = std::move(x);
      done = true;
    });
    co_await sleep_for(w.ex, std::chrono::seconds(1));
    EXPECT_EQ(got.size(), 1u);
    const Envelope& e = got.at(0);
    EXPECT_EQ(e.routing_key, "command.lvm.fake");
    EXPECT_EQ(e.body, R"({"command_string": "status --verbose"})");
    EXPECT_EQ(e.reply_to, "lvm.gort_replies");
    EXPECT_EQ(*e.headers.find("commander_id")->as_string(), "lvm.gort.lvm.fake");
    EXPECT_EQ(*e.headers.find("command_id")->as_string(), *e.correlation_id);
    Command cmd;
    cmd.command_id = *e.correlation_id;
    cmd.commander_id = "lvm.gort.lvm.fake";
    // A reply to someone else's command, an invalid one (command_id header != correlation id),
    // then ours: `>`, `e` (not terminal), `:`.
    Command other = cmd;
    other.command_id = "someone-else";
    fake_actor.publish(encode_reply(make_reply(other, "lvm.fake", MessageCode::kDone)));
    Envelope invalid = encode_reply(make_reply(cmd, "lvm.fake", MessageCode::kDone));
    invalid.correlation_id = "different";
    fake_actor.publish(invalid);
    for (MessageCode m : {MessageCode::kRunning, MessageCode::kError, MessageCode::kDone}) {
      fake_actor.publish(encode_reply(make_reply(cmd, "lvm.fake", m, Json{{"n", 1}})));
    }
    while (!done) co_await sleep_for(w.ex, std::chrono::milliseconds(10));
    co_return r;
  };
  CommandResult r = w.run(scenario());
  EXPECT_EQ(codes(r), (std::vector<char>{'>', 'e', ':'}));
  EXPECT_EQ(callback_codes, codes(r));
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(c->dropped(), 1u);
}

// own_replies_only: the queue takes the replies to this client's commands (its own commander ids
// and those of commands an actor sends while it runs one) and none of the rest, which every
// "reply.#" queue on the exchange gets; the client's commands still complete.
TEST(Client, OwnRepliesOnlyTakesTheRepliesToItsCommandsAlone) {
  World w;
  Transport& probe = w.raw("probe");
  std::vector<std::string> keys;
  QueueSpec as_guider = replies_queue("lvm.sci.guider", true);
  as_guider.name = "probe_replies";  // the client's own queue is exclusive to it
  ASSERT_TRUE(probe.bind(as_guider, [&](const Delivery& d) { keys.push_back(d->routing_key); }));
  Transport& fake_actor = w.raw("fake");
  ASSERT_TRUE(fake_actor.bind(commands_queue("lvm.fake"), [&](const Delivery& d) {
    Command cmd;
    cmd.command_id = *d->correlation_id;
    cmd.commander_id = *d->headers.find("commander_id")->as_string();
    fake_actor.publish(encode_reply(make_reply(cmd, "lvm.fake", MessageCode::kDone)));
  }));
  ClientOptions o;
  o.track_models = false;
  o.own_replies_only = true;
  auto c = w.client("lvm.sci.guider", o);
  auto scenario = [&]() -> asio::awaitable<CommandResult> {
    Command cmd;
    cmd.command_id = "x";
    for (const char* commander : {"lvm.sci.guider.lvm.sci.pwi", "gort.lvm.sci.guider.lvm.sci.km",
                                  "gort.lvm.sci.agcam", "lvm.sci.guider2.lvm.sci.pwi"}) {
      cmd.commander_id = commander;
      fake_actor.publish(encode_reply(make_reply(cmd, "lvm.fake", MessageCode::kDone)));
    }
    Reply broadcast = make_reply(cmd, "lvm.fake", MessageCode::kInfo);
    broadcast.broadcast = true;
    fake_actor.publish(encode_reply(broadcast));
    auto op = c->send_command("lvm.fake", "ping");
    CommandResult r = co_await std::move(op);
    co_return r;
  };
  CommandResult r = w.run(scenario());
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(keys, (std::vector<std::string>{"reply.lvm.sci.guider.lvm.sci.pwi",
                                            "reply.gort.lvm.sci.guider.lvm.sci.km",
                                            "reply.lvm.sci.guider.lvm.fake"}));
  EXPECT_EQ(replies_queue("lvm.sci.guider").binding_keys, (std::vector<std::string>{"reply.#"}));
  o.track_models = true;
  EXPECT_FALSE(o.validate());
}

TEST(Client, UnroutableCommandFailsAtOnceWithCluText) {
  World w;
  auto c = w.client();
  CommandResult r = w.run(c->send_command("lvm.absent", "ping"));
  ASSERT_EQ(codes(r), std::vector<char>{'f'});
  EXPECT_EQ(r.replies[0].sender, "lvm.absent");
  EXPECT_EQ(r.error_text(), "Failed routing message to consumer 'lvm.absent'.");
  EXPECT_EQ(r.status, CommandStatus::kFailed);
}

TEST(Client, LostConnectionFailsRunningCommands) {
  World w;
  Transport& fake_actor = w.raw("fake");
  ASSERT_TRUE(fake_actor.bind(commands_queue("lvm.fake"), [](const Delivery&) {}));
  auto c = w.client();
  auto scenario = [&]() -> asio::awaitable<CommandResult> {
    CommandResult r;
    bool done = false;
    c->send_command("lvm.fake", "hang", {}, [&](CommandResult x) {
      r = std::move(x);
      done = true;
    });
    co_await sleep_for(w.ex, std::chrono::seconds(1));
    c->on_connection_state(ConnectionState::kDisconnected, "broker gone");
    while (!done) co_await sleep_for(w.ex, std::chrono::milliseconds(10));
    co_return r;
  };
  CommandResult r = w.run(scenario());
  EXPECT_EQ(r.status, CommandStatus::kFailed);
  EXPECT_NE(r.error_text().find("Lost the connection to the broker"), std::string::npos);
  EXPECT_FALSE(Client::create({}, fake_actor, w.ex));
}

}  // namespace
}  // namespace lvmagp::actor
