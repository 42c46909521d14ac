// Benchmarks of the actor library (Google Benchmark). Shared file: each engineer adds functions,
// one BENCHMARK each, in their own section.
#include <benchmark/benchmark.h>

#include <amqp.h>
#include <amqp_tcp_socket.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../tests/support/rabbitmq_broker.hpp"
#include "actor/actor.hpp"
#include "actor/amqp_transport.hpp"
#include "actor/client.hpp"
#include "actor/executor.hpp"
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

// ===== actor runtime (runtime): CLU ping through Actor and Client ===========================
// A full CLU ping: client encodes the command, the actor decodes and parses it, replies `>` and
// `:` (JSON, schema-free actor), the client decodes both and resolves the command.

struct PingWorld {
  core::VirtualClock clock{core::TimePoint{}};
  Executor ex{clock};
  InProcessBus bus;
  std::unique_ptr<Transport> actor_transport = bus.connect("bench.actor");
  std::unique_ptr<Transport> client_transport = bus.connect("bench.client");
  std::unique_ptr<Actor> actor;
  std::unique_ptr<Client> client;

  bool start() {
    ActorOptions ao;
    ao.name = "bench.actor";
    auto a = Actor::create(ao, *actor_transport, ex);
    ClientOptions co;
    co.name = "bench.client";
    co.track_models = false;
    auto c = Client::create(co, *client_transport, ex);
    if (!a || !c) return false;
    actor = std::move(*a);
    client = std::move(*c);
    int ready = 0;
    actor->start([&](core::Status s) { ready += s ? 1 : 100; });
    client->start([&](core::Status s) { ready += s ? 1 : 100; });
    while (ready < 2) ex.poll();
    return ready == 2;
  }
};

double percentile_us(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// Throughput: 1000 pings per iteration with 64 in flight, one thread (goal >= 200,000/s).
void BM_ActorPing_InProcess_Throughput(benchmark::State& state) {
  PingWorld w;
  if (!w.start()) {
    state.SkipWithError("start failed");
    return;
  }
  constexpr int kBatch = 1000, kInFlight = 64;
  int failed = 0;
  for (auto _ : state) {
    int sent = 0, done = 0;
    std::function<void()> send_one = [&] {
      ++sent;
      w.client->send_command("bench.actor", "ping", {}, [&](CommandResult r) {
        ++done;
        if (!r.ok()) ++failed;
        if (sent < kBatch) send_one();
      });
    };
    for (int i = 0; i < kInFlight; ++i) send_one();
    while (done < kBatch) w.ex.poll();
  }
  if (failed != 0) state.SkipWithError("a ping failed");
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kBatch);
}
BENCHMARK(BM_ActorPing_InProcess_Throughput);

// Latency: one ping at a time; p50/p99 of the round trip in microseconds as counters.
void BM_ActorPing_InProcess_RoundTrip(benchmark::State& state) {
  PingWorld w;
  if (!w.start()) {
    state.SkipWithError("start failed");
    return;
  }
  std::vector<double> us;
  us.reserve(1 << 20);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    bool done = false;
    w.client->send_command("bench.actor", "ping", {}, [&](CommandResult) { done = true; });
    while (!done) w.ex.poll();
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["p50_us"] = percentile_us(us, 0.50);
  state.counters["p99_us"] = percentile_us(us, 0.99);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_ActorPing_InProcess_RoundTrip);

// The same ping over RabbitMQ on loopback: actor and client each with their own AmqpTransport
// (as separate CLU processes would), one executor thread; compare with BM_RawRabbitmqC_RoundTrip
// (one message) in the same run: a ping is one command and two replies through the broker.
void BM_ActorPing_Amqp_RoundTrip(benchmark::State& state) {
  const std::string* url = bench_broker_url();
  if (url == nullptr) {
    state.SkipWithError("no RabbitMQ (rabbitmq-server not installed or did not start)");
    return;
  }
  core::RealClock clock;
  AmqpOptions o;
  o.clock = &clock;
  o.url = *url;
  o.connection_name = "bench.ping.actor";
  auto ta = AmqpTransport::create(o);
  o.connection_name = "bench.ping.client";
  auto tc = AmqpTransport::create(o);
  if (!ta || !tc) {
    state.SkipWithError("transport");
    return;
  }
  Executor ex(clock);
  ActorOptions ao;
  ao.name = "bench.ping.actor";
  auto a = Actor::create(ao, **ta, ex);
  ClientOptions co;
  co.name = "bench.ping.client";
  co.track_models = false;
  auto c = Client::create(co, **tc, ex);
  std::atomic<int> ready{0};
  (*a)->start([&](core::Status s) {
    ready.fetch_add(s ? 1 : 100);
    ready.notify_all();
  });
  (*c)->start([&](core::Status s) {
    ready.fetch_add(s ? 1 : 100);
    ready.notify_all();
  });
  std::thread io([&] { ex.run(); });
  for (int v = ready.load(); v < 2; v = ready.load()) ready.wait(v);
  std::vector<double> us;
  int failed = ready.load() == 2 ? 0 : 1;
  for (auto _ : state) {
    if (failed != 0) break;
    const auto t0 = std::chrono::steady_clock::now();
    std::atomic<int> done{0};
    ex.post([&] {
      SendOptions so;
      so.time_limit_s = 10;
      (*c)->send_command("bench.ping.actor", "ping", so, [&](CommandResult r) {
        done.store(r.ok() ? 1 : 2);
        done.notify_one();
      });
    });
    done.wait(0);
    if (done.load() != 1) ++failed;
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::atomic<bool> cleaned{false};
  ex.post([&] {
    a->reset();
    c->reset();
    cleaned = true;
    cleaned.notify_one();
  });
  cleaned.wait(false);
  ex.stop();
  io.join();
  (*ta)->close();
  (*tc)->close();
  if (failed != 0) state.SkipWithError("a ping failed");
  state.counters["p50_us"] = percentile_us(us, 0.50);
  state.counters["p99_us"] = percentile_us(us, 0.99);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_ActorPing_Amqp_RoundTrip)->UseRealTime();

// ===== end of actor runtime (runtime) ==========================================================

}  // namespace

BENCHMARK_MAIN();
