// Benchmarks of the actor library (Google Benchmark). Shared file: each engineer adds functions,
// one BENCHMARK each, in their own section.
#include <benchmark/benchmark.h>

#include <amqp.h>
#include <amqp_tcp_socket.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include "../tests/support/rabbitmq_broker.hpp"
#include "actor/amqp_transport.hpp"
#include "actor/inprocess_bus.hpp"

namespace {

using namespace lvmagp;
using namespace lvmagp::actor;

// ===== transports (amqp): envelope round trips =================================================

Envelope bench_command(const std::string& consumer) {
  Envelope e;
  e.routing_key = command_routing_key(consumer);
  e.content_type = std::string(kCluContentType);
  e.correlation_id = "0123456789abcdef0123456789abcdef";
  e.reply_to = "bench.client_replies";
  e.headers = FieldTable{{"command_id", "0123456789abcdef0123456789abcdef"},
                         {"commander_id", "bench.client." + consumer},
                         {"internal", false},
                         {"write_to_log", true}};
  e.body = R"({"command_string": "ping"})";
  return e;
}

// Command to an "actor" connection whose handler answers with a reply to reply.<client>, which
// the client connection consumes: two publishes and two deliveries, as a CLU ping without the
// JSON and the parser. Everything runs on the publishing thread.
void BM_InProcessBus_CommandReplyRoundTrip(benchmark::State& state) {
  InProcessBus bus;
  auto actor = bus.connect("bench.actor");
  auto client = bus.connect("bench.client");
  std::int64_t replies = 0;
  Transport* a = actor.get();
  actor->bind(commands_queue("bench.actor"), [a](const Delivery& d) {
    Envelope r;
    r.routing_key = "reply.bench.client.bench.actor";
    r.content_type = d->content_type;
    r.correlation_id = d->correlation_id;
    r.headers = FieldTable{{"message_code", ":"}, {"sender", "bench.actor"}, {"internal", false}};
    r.body = R"({"text": "Pong."})";
    a->publish(std::move(r));
  });
  client->bind(replies_queue("bench.client"), [&](const Delivery&) { ++replies; });
  const Envelope cmd = bench_command("bench.actor");
  for (auto _ : state) {
    client->publish(cmd);
  }
  if (replies != static_cast<std::int64_t>(state.iterations())) state.SkipWithError("lost replies");
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_InProcessBus_CommandReplyRoundTrip);

// A private broker for the RabbitMQ benchmarks (or LVMAGP_AMQP_URL if set), started once.
const std::string* bench_broker_url() {
  static std::unique_ptr<testing::RabbitMqBroker> broker;
  static std::string url;
  static bool tried = false;
  if (!tried) {
    tried = true;
    if (const char* env = std::getenv("LVMAGP_AMQP_URL"); env && *env) {
      url = env;
    } else {
      const std::string script = (std::filesystem::path(__FILE__).parent_path().parent_path() /
                                  "tests/support/rabbitmq.sh")
                                     .string();
      std::string err;
      if (testing::RabbitMqBroker::available(script))
        broker = testing::RabbitMqBroker::start(script, &err);
      if (broker) url = broker->url();
    }
  }
  return url.empty() ? nullptr : &url;
}

// One message through RabbitMQ on loopback with AmqpTransport: mandatory publish with publisher
// confirm, delivery to a queue of the same connection, manual ack. Waits for both the delivery
// and the confirm, so it does exactly the protocol work of BM_RawRabbitmqC_RoundTrip below plus
// the hand-offs to and from the I/O thread.
void BM_AmqpTransport_RoundTrip(benchmark::State& state) {
  const std::string* url = bench_broker_url();
  if (url == nullptr) {
    state.SkipWithError("no RabbitMQ (rabbitmq-server not installed or did not start)");
    return;
  }
  core::RealClock clock;
  AmqpOptions o;
  o.clock = &clock;
  o.url = *url;
  auto t = AmqpTransport::create(o);
  if (!t) {
    state.SkipWithError(t.error().message.c_str());
    return;
  }
  std::atomic<int> events{0};
  std::atomic<int> bound{0};
  (*t)->bind(
      commands_queue("bench.amqp"),
      [&](const Delivery&) {
        events.fetch_add(1);
        events.notify_one();
      },
      [&](core::Status s) {
        bound.store(s ? 1 : -1);
        bound.notify_one();
      });
  bound.wait(0);
  if (bound.load() != 1) {
    state.SkipWithError("bind failed");
    return;
  }
  const Envelope cmd = bench_command("bench.amqp");
  std::atomic<int> failures{0};
  int expected = 0;
  for (auto _ : state) {
    (*t)->publish(cmd, [&](core::Status s) {
      if (!s) failures.fetch_add(1);
      events.fetch_add(1);
      events.notify_one();
    });
    expected += 2;
    for (int v = events.load(); v < expected; v = events.load()) events.wait(v);
  }
  if (failures.load() != 0) state.SkipWithError("publish failed");
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_AmqpTransport_RoundTrip)->UseRealTime();

// The same round trip with rabbitmq-c alone, on one thread: the floor AmqpTransport is compared
// with (issue 5: within 2x).
void BM_RawRabbitmqC_RoundTrip(benchmark::State& state) {
  const std::string* url = bench_broker_url();
  if (url == nullptr) {
    state.SkipWithError("no RabbitMQ (rabbitmq-server not installed or did not start)");
    return;
  }
  auto parsed = parse_amqp_url(*url);
  amqp_connection_state_t conn = amqp_new_connection();
  amqp_socket_t* sock = amqp_tcp_socket_new(conn);
  if (!parsed || amqp_socket_open(sock, parsed->host.c_str(), parsed->port) != AMQP_STATUS_OK) {
    state.SkipWithError("cannot connect");
    amqp_destroy_connection(conn);
    return;
  }
  amqp_login(conn, parsed->vhost.c_str(), 0, 131072, 0, AMQP_SASL_METHOD_PLAIN,
             parsed->user.c_str(), parsed->password.c_str());
  amqp_channel_open(conn, 1);
  amqp_basic_qos(conn, 1, 0, 1, 0);
  amqp_confirm_select(conn, 1);
  amqp_exchange_declare(conn, 1, amqp_cstring_bytes("sdss_exchange"), amqp_cstring_bytes("topic"),
                        0, 0, 1, 0, amqp_empty_table);
  amqp_queue_declare(conn, 1, amqp_cstring_bytes("bench.raw_commands"), 0, 0, 1, 0,
                     amqp_empty_table);
  amqp_queue_bind(conn, 1, amqp_cstring_bytes("bench.raw_commands"),
                  amqp_cstring_bytes("sdss_exchange"), amqp_cstring_bytes("command.bench.raw"),
                  amqp_empty_table);
  amqp_basic_consume(conn, 1, amqp_cstring_bytes("bench.raw_commands"), amqp_empty_bytes, 0, 0, 0,
                     amqp_empty_table);
  if (amqp_get_rpc_reply(conn).reply_type != AMQP_RESPONSE_NORMAL) {
    state.SkipWithError("setup failed");
    amqp_destroy_connection(conn);
    return;
  }
  // The same properties and headers as bench_command(), encoded by hand.
  const std::string body = R"({"command_string": "ping"})";
  const std::string cid = "0123456789abcdef0123456789abcdef";
  amqp_table_entry_t entries[4];
  entries[0].key = amqp_cstring_bytes("command_id");
  entries[0].value.kind = AMQP_FIELD_KIND_UTF8;
  entries[0].value.value.bytes = amqp_cstring_bytes(cid.c_str());
  entries[1].key = amqp_cstring_bytes("commander_id");
  entries[1].value.kind = AMQP_FIELD_KIND_UTF8;
  entries[1].value.value.bytes = amqp_cstring_bytes("bench.client.bench.raw");
  entries[2].key = amqp_cstring_bytes("internal");
  entries[2].value.kind = AMQP_FIELD_KIND_BOOLEAN;
  entries[2].value.value.boolean = 0;
  entries[3].key = amqp_cstring_bytes("write_to_log");
  entries[3].value.kind = AMQP_FIELD_KIND_BOOLEAN;
  entries[3].value.value.boolean = 1;
  amqp_basic_properties_t props;
  std::memset(&props, 0, sizeof(props));
  props._flags = AMQP_BASIC_CONTENT_TYPE_FLAG | AMQP_BASIC_CORRELATION_ID_FLAG |
                 AMQP_BASIC_REPLY_TO_FLAG | AMQP_BASIC_HEADERS_FLAG;
  props.content_type = amqp_cstring_bytes("text/json");
  props.correlation_id = amqp_cstring_bytes(cid.c_str());
  props.reply_to = amqp_cstring_bytes("bench.client_replies");
  props.headers = amqp_table_t{4, entries};
  bool ok = true;
  for (auto _ : state) {
    amqp_basic_publish(conn, 1, amqp_cstring_bytes("sdss_exchange"),
                       amqp_cstring_bytes("command.bench.raw"), 1, 0, &props,
                       amqp_cstring_bytes(body.c_str()));
    bool delivered = false, confirmed = false;
    while (ok && !(delivered && confirmed)) {
      amqp_maybe_release_buffers(conn);
      amqp_envelope_t env;
      amqp_rpc_reply_t r = amqp_consume_message(conn, &env, nullptr, 0);
      if (r.reply_type == AMQP_RESPONSE_NORMAL) {
        amqp_basic_ack(conn, 1, env.delivery_tag, 0);
        amqp_destroy_envelope(&env);
        delivered = true;
      } else if (r.reply_type == AMQP_RESPONSE_LIBRARY_EXCEPTION &&
                 r.library_error == AMQP_STATUS_UNEXPECTED_STATE) {
        amqp_frame_t f;
        if (amqp_simple_wait_frame(conn, &f) != AMQP_STATUS_OK) ok = false;
        if (f.frame_type == AMQP_FRAME_METHOD && f.payload.method.id == AMQP_BASIC_ACK_METHOD) {
          confirmed = true;
        }
      } else {
        ok = false;
      }
    }
  }
  if (!ok) state.SkipWithError("raw round trip failed");
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  amqp_channel_close(conn, 1, AMQP_REPLY_SUCCESS);
  amqp_connection_close(conn, AMQP_REPLY_SUCCESS);
  amqp_destroy_connection(conn);
}
BENCHMARK(BM_RawRabbitmqC_RoundTrip)->UseRealTime();

// ===== end of transports (amqp) ================================================================

}  // namespace

BENCHMARK_MAIN();
