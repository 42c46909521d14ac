// AmqpTransport against a private RabbitMQ node (tests/support/rabbitmq.sh), with python3-pika as
// an independent peer for the wire format. In lvmagp_actor_broker_tests (CTest label "broker"), so
// the fast lvmagp_actor_tests binary needs no broker.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "../../support/broker_suite.hpp"
#include "../inbox.hpp"
#include "../topic_cases.hpp"
#include "actor/amqp_transport.hpp"

namespace lvmagp::actor {
namespace {

using namespace std::chrono_literals;
using test::await_status;
using test::Inbox;

const std::string kPeer = std::string(LVMAGP_SOURCE_DIR) + "/tests/actor/pika_peer.py";

class AmqpBroker : public testing::BrokerSuite {
 protected:
  struct Peer {
    std::unique_ptr<AmqpTransport> t;
    std::shared_ptr<Inbox<ConnectionState>> states = std::make_shared<Inbox<ConnectionState>>();
  };
  // A connected transport (fails the test if it does not connect within 30 s).
  Peer connect(const std::string& name) {
    Peer p;
    AmqpOptions o;
    o.clock = &clock_;
    o.url = broker_->url();
    o.connection_name = name;
    o.heartbeat_s = 2;
    auto states = p.states;
    o.on_state = [states](ConnectionState s, const std::string&) { states->push(s); };
    auto t = AmqpTransport::create(o);
    EXPECT_TRUE(t) << (t ? "" : t.error().message);
    if (!t) return p;
    p.t = std::move(*t);
    EXPECT_TRUE(p.states->wait(1));
    EXPECT_EQ(p.t->state(), ConnectionState::kConnected);
    return p;
  }
  static core::Status bind(Transport& t, QueueSpec spec, DeliveryHandler h) {
    return await_status([&](StatusHandler done) {
      auto id = t.bind(spec, h, done);
      if (!id) done(tl::unexpected(id.error()));
    });
  }
  static core::Status publish(Transport& t, Envelope e, std::chrono::duration<double> limit = 30s) {
    return await_status([&](StatusHandler done) { t.publish(std::move(e), done); }, limit);
  }

  // Runs the pika peer; returns its stdout lines. For "consume", `after_ready` runs once the
  // peer's queue is bound.
  static std::vector<std::string> run_peer(const std::string& args,
                                           const std::function<void()>& after_ready = {}) {
    return run_python(kPeer, args, nullptr, after_ready);
  }

  core::RealClock clock_;
};

TEST_F(AmqpBroker, EveryHeaderTypeAndPropertySurvivesTheBroker) {
  Peer actor = connect("lvm.test.actor");
  Peer client = connect("lvm.test.client");
  Inbox<std::shared_ptr<const Envelope>> got;
  ASSERT_TRUE(
      bind(*actor.t, commands_queue("lvm.test"), [&](const Delivery& d) { got.push(d.envelope); }));
  Envelope e;
  e.routing_key = command_routing_key("lvm.test");
  e.content_type = "text/json";
  e.correlation_id = "0b5c-1";
  e.reply_to = "lvm.test.client_replies";
  e.message_id = "m-1";
  e.timestamp_s = 1700000000;
  e.headers = FieldTable{{"command_id", "0b5c-1"},
                         {"commander_id", "lvm.test.client.lvm.test"},
                         {"internal", false},
                         {"write_to_log", true},
                         {"none", Void{}},
                         {"count", std::int64_t{-1234567890123}},
                         {"ratio", 0.25},
                         {"nested", FieldTable{{"a", "b"}, {"deep", FieldTable{{"x", 1}}}}},
                         {"list", FieldArray{"s", true, 3}}};
  e.body = std::string("{\"command_string\": \"ping\"}\0binary\xff", 35);
  ASSERT_TRUE(publish(*client.t, e));
  ASSERT_TRUE(got.wait(1));
  EXPECT_EQ(*got.items()[0], e);  // exact: every field, type and byte
}

TEST_F(AmqpBroker, MandatoryPublishToNobodyFailsWithClusText) {
  Peer client = connect("lvm.test.lonely");
  Envelope e;
  e.routing_key = command_routing_key("lvm.nobody.here");
  e.correlation_id = "c-9";
  core::Status s = publish(*client.t, e);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, core::ErrorCode::kNotFound);
  EXPECT_EQ(s.error().message, "Failed routing message to consumer 'lvm.nobody.here'.");
  // The channel is still good: a routed publish right after succeeds.
  Inbox<int> got;
  ASSERT_TRUE(
      bind(*client.t, commands_queue("lvm.nobody.here"), [&](const Delivery&) { got.push(1); }));
  EXPECT_TRUE(publish(*client.t, e));
  EXPECT_TRUE(got.wait(1));
}

// sdss_exchange is auto-delete, as CLU declares it: a client leaving with the last binding
// deletes it. A transport connected before that (it declared the exchange then) binds afterwards:
// the broker answers 404 NOT_FOUND, the transport declares the exchange again, and the queue is
// bound and routed. (Two actors starting while a client comes and goes hit exactly this.)
TEST_F(AmqpBroker, ABindAfterTheExchangeWasAutoDeletedDeclaresItAgain) {
  Peer early = connect("lvm.test.early");
  Peer leaver = connect("lvm.test.leaver");
  std::optional<SubscriptionId> id;
  ASSERT_TRUE(await_status([&](StatusHandler done) {
    auto r = leaver.t->bind(
        commands_queue("lvm.test.leaver"), [](const Delivery&) {}, done);
    if (r) id = *r;
    if (!r) done(tl::unexpected(r.error()));
  }));
  // The last binding goes with the queue: the broker deletes the exchange.
  ASSERT_TRUE(await_status([&](StatusHandler done) { leaver.t->unbind(*id, done); }));
  Inbox<int> got;
  ASSERT_TRUE(
      bind(*early.t, commands_queue("lvm.test.early"), [&](const Delivery&) { got.push(1); }));
  Envelope e;
  e.routing_key = command_routing_key("lvm.test.early");
  e.correlation_id = "c-1";
  EXPECT_TRUE(publish(*leaver.t, e));
  EXPECT_TRUE(got.wait(1));
  EXPECT_EQ(early.t->state(), ConnectionState::kConnected);
}

TEST_F(AmqpBroker, TopicRoutingMatchesTheInProcessRules) {
  Peer p = connect("lvm.test.topics");
  const auto& cases = test::topic_cases();
  auto hits = std::make_shared<Inbox<std::pair<int, std::string>>>();
  for (std::size_t i = 0; i < cases.size(); ++i) {
    QueueSpec spec{"topic_q" + std::to_string(i), {cases[i].pattern}, true};
    const int idx = static_cast<int>(i);
    ASSERT_TRUE(bind(*p.t, spec, [hits, idx](const Delivery& d) {
      hits->push({idx, d->routing_key});
    }));
  }
  std::set<std::string> keys;
  for (const auto& c : cases) keys.insert(c.key);
  std::size_t expected = 0;
  for (const auto& key : keys) {
    for (const auto& c : cases) expected += topic_matches(c.pattern, key) ? 1 : 0;
    Envelope e;
    e.routing_key = key;
    core::Status s = publish(*p.t, e);  // confirmed: routing is done when this returns
    (void)s;
  }
  hits->wait(expected, 10s);
  std::set<std::pair<int, std::string>> seen;
  for (auto& h : hits->items()) seen.insert(h);
  EXPECT_EQ(hits->size(), expected);
  // The broker's verdict for every (pattern, key) pair equals topic_matches and the table.
  for (std::size_t i = 0; i < cases.size(); ++i) {
    for (const auto& key : keys) {
      const bool broker = seen.count({static_cast<int>(i), key}) > 0;
      EXPECT_EQ(broker, topic_matches(cases[i].pattern, key)) << cases[i].pattern << " vs " << key;
      if (key == cases[i].key) {
        EXPECT_EQ(broker, cases[i].matches) << cases[i].pattern;
      }
    }
  }
}

TEST_F(AmqpBroker, ExclusiveQueueOfAnotherConnectionIsBusyAndTheTransportGoesOn) {
  Peer a = connect("lvm.test.first");
  Peer b = connect("lvm.test.second");
  ASSERT_TRUE(bind(*a.t, commands_queue("lvm.dup"), [](const Delivery&) {}));
  Inbox<int> got;
  ASSERT_TRUE(bind(*b.t, replies_queue("lvm.test.second"), [&](const Delivery&) { got.push(1); }));
  core::Status s = bind(*b.t, commands_queue("lvm.dup"), [](const Delivery&) {});
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, core::ErrorCode::kBusy);
  EXPECT_NE(s.error().message.find("another instance"), std::string::npos);
  // b's channel was closed by the broker (405); it re-opened one and re-declared its replies.
  Envelope e;
  e.routing_key = "reply.broadcast";
  EXPECT_TRUE(publish(*b.t, e));
  EXPECT_TRUE(got.wait(1));
  EXPECT_EQ(b.t->state(), ConnectionState::kConnected);
}

TEST_F(AmqpBroker, PikaSeesCluHeaderTypesOnTheWire) {
  Peer actor = connect("lvm.test.wire");
  Envelope r;
  r.routing_key = reply_routing_key("pika.client");
  r.content_type = "text/json";
  r.correlation_id = "cid-7";
  r.timestamp_s = 1700000001;
  r.headers = FieldTable{{"message_code", ":"},
                         {"commander_id", Void{}},
                         {"command_id", "cid-7"},
                         {"sender", "lvm.test.wire"},
                         {"internal", true},
                         {"n", std::int64_t{42}},
                         {"x", 2.75},
                         {"t", FieldTable{{"k", "v"}}}};
  r.body = R"({"text": "Pong."})";
  core::Status published = core::fail(core::ErrorCode::kInternal, "not run");
  auto lines = run_peer("consume 'reply.#' 20", [&] { published = publish(*actor.t, r); });
  ASSERT_TRUE(published) << published.error().message;
  ASSERT_EQ(lines.size(), 2u) << (lines.empty() ? "" : lines.back());
  const nlohmann::json j = nlohmann::json::parse(lines[1], nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << lines[1];
  EXPECT_EQ(j["routing_key"], "reply.pika.client");
  EXPECT_EQ(j["exchange"], "sdss_exchange");
  EXPECT_EQ(j["content_type"], "text/json");
  EXPECT_EQ(j["correlation_id"], "cid-7");
  EXPECT_TRUE(j["reply_to"].is_null());
  EXPECT_TRUE(j["message_id"].is_null());
  EXPECT_EQ(j["timestamp"], 1700000001);
  EXPECT_EQ(j["body"], R"({"text": "Pong."})");
  // [name, AMQP type letter, pika's value, raw value bytes in hex], in our order. The raw bytes
  // are the truth where pika 1.2's decoder is lossy ('d' goes through long(): 2.75 -> 2).
  const nlohmann::json want = nlohmann::json::parse(R"([
    ["message_code", "S", ":", "000000013a"],
    ["commander_id", "V", null, ""],
    ["command_id", "S", "cid-7", "000000056369642d37"],
    ["sender", "S", "lvm.test.wire", "0000000d6c766d2e746573742e77697265"],
    ["internal", "t", true, "01"],
    ["n", "l", 42, "000000000000002a"],
    ["x", "d", 2, "4006000000000000"],
    ["t", "F", {"k": "v"}, "00000008016b530000000176"]
  ])");
  ASSERT_EQ(j["headers"].size(), want.size()) << lines[1];
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(j["headers"][i], want[i]) << "header " << i << ": " << lines[1];
  }
}

TEST_F(AmqpBroker, CppDecodesWhatPikaWrites) {
  Peer actor = connect("lvm.pikatest");
  Inbox<std::shared_ptr<const Envelope>> got;
  ASSERT_TRUE(bind(*actor.t, commands_queue("lvm.pikatest"),
                   [&](const Delivery& d) { got.push(d.envelope); }));
  auto lines = run_peer("publish command.lvm.pikatest");
  ASSERT_EQ(lines, std::vector<std::string>{"ROUTED"});
  ASSERT_TRUE(got.wait(1));
  const Envelope& e = *got.items()[0];
  EXPECT_EQ(e.routing_key, "command.lvm.pikatest");
  EXPECT_EQ(e.content_type, "text/json");
  EXPECT_EQ(e.correlation_id, "4b2f-cid");
  EXPECT_EQ(e.reply_to, "pika.client_replies");
  EXPECT_EQ(e.body, R"({"command_string": "ping"})");
  const FieldTable& h = e.headers;
  ASSERT_NE(h.find("command_id"), nullptr);
  EXPECT_EQ(*h.find("command_id"), FieldValue("4b2f-cid"));
  EXPECT_EQ(*h.find("commander_id"), FieldValue("pika.client.lvm.test"));
  EXPECT_EQ(*h.find("internal"), FieldValue(false));
  EXPECT_EQ(*h.find("write_to_log"), FieldValue(true));
  EXPECT_TRUE(h.find("nothing")->is_void());
  EXPECT_EQ(*h.find("small"), FieldValue(7));                    // 'I' on the wire
  EXPECT_EQ(*h.find("big"), FieldValue(std::int64_t{1} << 40));  // 'l'
  EXPECT_EQ(*h.find("neg"), FieldValue(-5));
  EXPECT_EQ(*h.find("nested"), FieldValue(FieldTable{{"a", "b"}, {"t", true}}));
  EXPECT_EQ(*h.find("raw"), FieldValue(std::string("\x01\x02")));  // 'x' bytes
  // And pika's mandatory publish to a key nobody binds comes back unroutable.
  EXPECT_EQ(run_peer("publish command.lvm.nobody"), std::vector<std::string>{"UNROUTABLE"});
}

TEST_F(AmqpBroker, TenMegabyteBodyCrossesInManyFrames) {
  Peer p = connect("lvm.test.big");
  Inbox<std::shared_ptr<const Envelope>> got;
  ASSERT_TRUE(
      bind(*p.t, commands_queue("lvm.big"), [&](const Delivery& d) { got.push(d.envelope); }));
  Envelope e;
  e.routing_key = "command.lvm.big";
  e.body.resize(10 << 20);
  for (std::size_t i = 0; i < e.body.size(); ++i) e.body[i] = static_cast<char>(i * 131 % 251);
  ASSERT_TRUE(publish(*p.t, e));
  ASSERT_TRUE(got.wait(1));
  EXPECT_EQ(got.items()[0]->body, e.body);
}

TEST_F(AmqpBroker, BrokerRestartIsReportedThenRecoveredWithoutHanging) {
  Peer actor = connect("lvm.test.restart.actor");
  Peer client = connect("lvm.test.restart.client");
  Inbox<std::string> got;
  ASSERT_TRUE(
      bind(*actor.t, commands_queue("lvm.restart"), [&](const Delivery& d) { got.push(d->body); }));
  Envelope e;
  e.routing_key = "command.lvm.restart";
  e.body = "before";
  ASSERT_TRUE(publish(*client.t, e));
  ASSERT_TRUE(got.wait(1));

  broker_->stop();
  // Both notice the loss (TCP close or, at worst, two missed 2 s heartbeats).
  ASSERT_TRUE(actor.states->wait(2, 30s));
  ASSERT_TRUE(client.states->wait(2, 30s));
  EXPECT_EQ(actor.states->items()[1], ConnectionState::kDisconnected);
  EXPECT_EQ(client.states->items()[1], ConnectionState::kDisconnected);
  e.body = "while down";
  core::Status down = publish(*client.t, e, 5s);
  ASSERT_FALSE(down);
  EXPECT_EQ(down.error().code, core::ErrorCode::kUnavailable);

  ASSERT_TRUE(broker_->start_node()) << "restart failed";
  ASSERT_TRUE(actor.states->wait(3, 60s));
  ASSERT_TRUE(client.states->wait(3, 60s));
  EXPECT_EQ(actor.states->items()[2], ConnectionState::kConnected);
  EXPECT_EQ(client.states->items()[2], ConnectionState::kConnected);
  EXPECT_GE(actor.t->connections(), 2u);
  // The actor's queue, binding and consumer were declared again on the new broker.
  e.body = "after";
  ASSERT_TRUE(publish(*client.t, e));
  ASSERT_TRUE(got.wait(2));
  EXPECT_EQ(got.items()[1], "after");
}

TEST_F(AmqpBroker, FrozenBrokerIsDetectedByHeartbeatsThenRecovered) {
  // A broker that stops answering without closing the socket: only heartbeats (2 s here) can
  // tell. The loss must be reported, publishing must fail instead of hanging, and after the
  // broker wakes up the transport reconnects and its queue works again.
  Peer p = connect("lvm.test.frozen");
  Inbox<std::string> got;
  ASSERT_TRUE(
      bind(*p.t, commands_queue("lvm.frozen"), [&](const Delivery& d) { got.push(d->body); }));
  broker_->freeze();
  const bool lost = p.states->wait(2, 30s);  // rabbitmq-c's limit is 2 heartbeats: ~4 s
  Envelope e;
  e.routing_key = "command.lvm.frozen";
  e.body = "while frozen";
  core::Status down = publish(*p.t, e, 10s);
  broker_->thaw();
  ASSERT_TRUE(lost);
  EXPECT_EQ(p.states->items()[1], ConnectionState::kDisconnected);
  ASSERT_FALSE(down);
  EXPECT_EQ(down.error().code, core::ErrorCode::kUnavailable);
  ASSERT_TRUE(p.states->wait(3, 60s));
  EXPECT_EQ(p.states->items()[2], ConnectionState::kConnected);
  e.body = "thawed";
  ASSERT_TRUE(publish(*p.t, e));
  ASSERT_TRUE(got.wait(1));
  EXPECT_EQ(got.items().back(), "thawed");
}
}  // namespace
}  // namespace lvmagp::actor
