// InProcessBus: AMQP topic routing, mandatory publishing, exclusive queues, delivery order.
#include "actor/inprocess_bus.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <thread>

#include "topic_cases.hpp"

namespace lvmagp::actor {
namespace {

Envelope message(std::string key, std::string body = "{}") {
  Envelope e;
  e.routing_key = std::move(key);
  e.content_type = std::string(kCluContentType);
  e.body = std::move(body);
  return e;
}

TEST(TopicMatches, AmqpTopicRules) {
  for (const auto& c : test::topic_cases()) {
    EXPECT_EQ(topic_matches(c.pattern, c.key), c.matches) << c.pattern << " vs " << c.key;
  }
}

TEST(QueueSpec, CluNamesAndValidation) {
  QueueSpec c = commands_queue("lvm.sci.guider");
  EXPECT_EQ(c.name, "lvm.sci.guider_commands");
  ASSERT_EQ(c.binding_keys.size(), 1u);
  EXPECT_EQ(c.binding_keys[0], "command.lvm.sci.guider");
  EXPECT_TRUE(c.exclusive);
  EXPECT_EQ(commands_queue("x", CommandBinding::kCluWide).binding_keys[0], "command.x.#");
  QueueSpec r = replies_queue("lvm.sci.guider");
  EXPECT_EQ(r.name, "lvm.sci.guider_replies");
  EXPECT_EQ(r.binding_keys[0], "reply.#");
  EXPECT_TRUE(c.validate());

  QueueSpec bad;
  bad.binding_keys = {"a"};
  ASSERT_FALSE(bad.validate());
  EXPECT_NE(bad.validate().error().message.find("QueueSpec.name"), std::string::npos);
  bad.name = "q";
  bad.binding_keys.clear();
  EXPECT_NE(bad.validate().error().message.find("binding_keys"), std::string::npos);
  bad.binding_keys = {std::string(256, 'k')};
  EXPECT_NE(bad.validate().error().message.find("255"), std::string::npos);
}

TEST(InProcessBus, RoutesByTopicAndSharesOneEnvelope) {
  InProcessBus bus;
  auto actor = bus.connect("actor");
  auto c1 = bus.connect("c1");
  auto c2 = bus.connect("c2");
  std::vector<std::shared_ptr<const Envelope>> got_actor, got1, got2;
  ASSERT_TRUE(actor->bind(commands_queue("lvm.test"),
                          [&](const Delivery& d) { got_actor.push_back(d.envelope); }));
  ASSERT_TRUE(
      c1->bind(replies_queue("c1"), [&](const Delivery& d) { got1.push_back(d.envelope); }));
  ASSERT_TRUE(c2->bind(replies_queue("c2"), [&](const Delivery& d) {
    EXPECT_EQ(d.queue, "c2_replies");
    got2.push_back(d.envelope);
  }));
  EXPECT_EQ(bus.queue_count(), 3u);

  Envelope cmd = message("command.lvm.test", R"({"command_string": "ping"})");
  cmd.headers.set("command_id", "id-1");
  const Envelope sent = cmd;
  c1->publish(std::move(cmd));
  ASSERT_EQ(got_actor.size(), 1u);
  EXPECT_EQ(*got_actor[0], sent);
  EXPECT_TRUE(got1.empty());

  actor->publish(message("reply.c1.lvm.test"));
  ASSERT_EQ(got1.size(), 1u);
  ASSERT_EQ(got2.size(), 1u);
  EXPECT_EQ(got1[0].get(), got2[0].get());  // zero-copy: the very same object
  EXPECT_TRUE(got_actor.size() == 1u);
}

TEST(InProcessBus, OneDeliveryPerQueueEvenWithSeveralMatchingBindings) {
  InProcessBus bus;
  auto c = bus.connect();
  int n = 0;
  QueueSpec spec{"q", {"a.#", "a.*", "#"}, true};
  ASSERT_TRUE(c->bind(spec, [&](const Delivery&) { ++n; }));
  c->publish(message("a.b"));
  EXPECT_EQ(n, 1);
}

TEST(InProcessBus, MandatoryPublishToNobodyFailsLikeBasicReturn) {
  InProcessBus bus;
  auto c = bus.connect("client");
  std::optional<core::Status> result;
  c->publish(message("command.nobody"), [&](core::Status s) { result = s; });
  ASSERT_TRUE(result.has_value());  // reported before publish returns
  ASSERT_FALSE(*result);
  EXPECT_EQ(result->error().code, core::ErrorCode::kNotFound);
  EXPECT_EQ(result->error().message, "Failed routing message to consumer 'nobody'.");

  auto actor = bus.connect("actor");
  auto id = actor->bind(commands_queue("nobody"), [](const Delivery&) {});
  ASSERT_TRUE(id);
  result.reset();
  c->publish(message("command.nobody"), [&](core::Status s) { result = s; });
  ASSERT_TRUE(result.has_value());
  EXPECT_TRUE(*result);

  // Unbinding deletes the queue: unroutable again.
  std::optional<core::Status> unbound;
  actor->unbind(*id, [&](core::Status s) { unbound = s; });
  ASSERT_TRUE(unbound.has_value() && *unbound);
  c->publish(message("command.nobody"), [&](core::Status s) { result = s; });
  EXPECT_FALSE(*result);
  actor->unbind(*id, [&](core::Status s) { unbound = s; });
  EXPECT_EQ(unbound->error().code, core::ErrorCode::kNotFound);
}

TEST(InProcessBus, ExclusiveQueueBelongsToOneConnectionUntilItCloses) {
  InProcessBus bus;
  auto a = bus.connect("a");
  auto b = bus.connect("b");
  ASSERT_TRUE(a->bind(commands_queue("lvm.x"), [](const Delivery&) {}));
  auto again = a->bind(commands_queue("lvm.x"), [](const Delivery&) {});
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, core::ErrorCode::kBusy);
  auto other = b->bind(commands_queue("lvm.x"), [](const Delivery&) {});
  ASSERT_FALSE(other);
  EXPECT_EQ(other.error().code, core::ErrorCode::kBusy);
  EXPECT_NE(other.error().message.find("another instance"), std::string::npos);
  a->close();
  EXPECT_EQ(bus.queue_count(), 0u);
  EXPECT_TRUE(b->bind(commands_queue("lvm.x"), [](const Delivery&) {}));
}

TEST(InProcessBus, PublishFromAHandlerIsQueuedInFifoOrderNotRecursive) {
  // R1 goes to q1 and q2; q1's handler publishes R2 while R1 is still on its way to q2. As with
  // a broker, q2 must see R1 before R2.
  InProcessBus bus;
  auto c1 = bus.connect();
  auto c2 = bus.connect();
  std::vector<std::string> seen2;
  int depth = 0, max_depth = 0;
  ASSERT_TRUE(c1->bind({"q1", {"reply.#"}, true}, [&](const Delivery& d) {
    ++depth;
    max_depth = std::max(max_depth, depth);
    if (d->body == "R1") c1->publish(message("reply.x", "R2"));
    --depth;
  }));
  ASSERT_TRUE(
      c2->bind({"q2", {"reply.#"}, true}, [&](const Delivery& d) { seen2.push_back(d->body); }));
  c1->publish(message("reply.x", "R1"));
  ASSERT_EQ(seen2.size(), 2u);
  EXPECT_EQ(seen2[0], "R1");
  EXPECT_EQ(seen2[1], "R2");
  EXPECT_EQ(max_depth, 1);
}

TEST(InProcessBus, ClosedConnectionRefusesAndReportsState) {
  InProcessBus bus;
  auto c = bus.connect("gone");
  std::vector<ConnectionState> states;
  c->set_state_handler([&](ConnectionState s, const std::string&) { states.push_back(s); });
  c->close();
  c->close();  // idempotent
  ASSERT_EQ(states.size(), 2u);
  EXPECT_EQ(states[0], ConnectionState::kConnected);
  EXPECT_EQ(states[1], ConnectionState::kClosed);
  EXPECT_EQ(c->state(), ConnectionState::kClosed);
  std::optional<core::Status> r;
  c->publish(message("reply.x"), [&](core::Status s) { r = s; });
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->error().code, core::ErrorCode::kUnavailable);
  EXPECT_FALSE(c->bind(replies_queue("gone"), [](const Delivery&) {}));
}

TEST(InProcessBus, BadBindsAndThrowingHandlers) {
  InProcessBus bus;
  auto c = bus.connect();
  auto empty = c->bind(replies_queue("x"), DeliveryHandler{});
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().code, core::ErrorCode::kInvalidArgument);
  int after = 0;
  ASSERT_TRUE(c->bind({"thrower", {"t"}, true}, [](const Delivery&) { throw 42; }));
  ASSERT_TRUE(c->bind({"after", {"t"}, true}, [&](const Delivery&) { ++after; }));
  c->publish(message("t"));
  c->publish(message("t"));
  EXPECT_EQ(after, 2);
  EXPECT_EQ(bus.handler_exceptions(), 2u);
}

TEST(InProcessBus, ConcurrentPublishersLoseNothingAndKeepPerPublisherOrder) {
  InProcessBus bus;
  auto consumer = bus.connect();
  constexpr int kThreads = 4, kEach = 2000;
  std::map<int, int> last;  // handlers run one at a time: no lock needed
  std::atomic<int> total{0};
  bool in_order = true;
  ASSERT_TRUE(consumer->bind({"sink", {"load.*"}, true}, [&](const Delivery& d) {
    const int t = d->body[0] - '0';
    const int i = std::stoi(d->body.substr(2));
    if (last.count(t) && last[t] + 1 != i) in_order = false;
    last[t] = i;
    total.fetch_add(1);
  }));
  std::vector<std::thread> threads;
  std::atomic<int> unroutable{0};
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      auto p = bus.connect();
      for (int i = 0; i < kEach; ++i) {
        p->publish(
            message("load." + std::to_string(t), std::to_string(t) + ":" + std::to_string(i)),
            [&](core::Status s) {
              if (!s) unroutable.fetch_add(1);
            });
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(total.load(), kThreads * kEach);
  EXPECT_EQ(unroutable.load(), 0);
  EXPECT_TRUE(in_order);
}

}  // namespace
}  // namespace lvmagp::actor
