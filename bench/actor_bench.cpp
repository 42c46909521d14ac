// Benchmarks of the actor library (Google Benchmark). Shared file: each engineer adds functions,
// one BENCHMARK each, in their own section.
#include <benchmark/benchmark.h>

#include <amqp.h>
#include <amqp_tcp_socket.h>
#include <asio/co_spawn.hpp>
#include <asio/detached.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../tests/support/rabbitmq_broker.hpp"
#include "actor/actor.hpp"
#include "actor/amqp_transport.hpp"
#include "actor/client.hpp"
#include "actor/codec.hpp"
#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "actor/json.hpp"
#include "actor/message.hpp"
#include "actor/parser.hpp"

namespace {

using namespace lvmagp;
using namespace lvmagp::actor;

// ===== codec and parser (clu) ==================================================================

lvmagp::actor::CommandParser make_guider_parser() {
  using namespace lvmagp::actor;
  using T = ParamType;
  CommandDef root = CommandDef::group("command-parser");
  for (const char* verb : {"ping", "version", "status", "stop", "corrections", "reset-pixel"}) {
    root.add(
        {.name = verb, .handler = std::function<int(const Json&)>([](const Json&) { return 0; })});
  }
  // lvmguider's `guide` shape.
  root.add(
      {.name = "guide",
       .help = "Starts the guide loop.",
       .params = {argument("RA", {.type = T::float_type(), .required = false}),
                  argument("DEC", {.type = T::float_type(), .required = false}),
                  option({"--exposure-time", "-t"},
                         {.type = T::float_type(), .default_value = 5.0}),
                  option({"--reference-pixel"}, {.type = T::float_type(), .nargs = 2}),
                  option({"--guide-tolerance"}, {.type = T::float_type(), .default_value = 1.0}),
                  flag({"--apply-corrections/--no-apply-corrections"}, {.default_value = true}),
                  option({"--mode"},
                         {.type = T::choice({"auto", "manual"}), .default_value = "auto"})},
       .handler =
           std::function<int(const Json&)>([](const Json& v) { return v.empty() ? 0 : 1; })});
  return CommandParser("lvm.sci.guider", root);
}

// Parse + dispatch of a typical command: --help rewrite check, shlex, resolve, convert, call.
void BM_Parser_ParseAndDispatchGuide(benchmark::State& state) {
  using namespace lvmagp::actor;
  const CommandParser parser = make_guider_parser();
  const std::string body =
      "guide 150.25 -20.5 -t 10 --reference-pixel 2500 1000 --no-apply-corrections";
  for (auto _ : state) {
    auto parsed = parser.parse(body);
    const auto* h = std::any_cast<std::function<int(const Json&)>>(&parsed->command->handler);
    benchmark::DoNotOptimize((*h)(parsed->values));
  }
}
BENCHMARK(BM_Parser_ParseAndDispatchGuide);

void BM_Parser_ParseAndDispatchPing(benchmark::State& state) {
  using namespace lvmagp::actor;
  const CommandParser parser = make_guider_parser();
  for (auto _ : state) {
    auto parsed = parser.parse("ping");
    const auto* h = std::any_cast<std::function<int(const Json&)>>(&parsed->command->handler);
    benchmark::DoNotOptimize((*h)(parsed->values));
  }
}
BENCHMARK(BM_Parser_ParseAndDispatchPing);

lvmagp::actor::Reply typical_guider_reply() {
  using namespace lvmagp::actor;
  Command c;
  c.command_id = "6f1c2a9e-4b7d-4c1e-9a57-0d3e2b1f8c44";
  c.commander_id = "lvm.sci.guider.lvm.sci.agcam";
  Reply r = make_reply(c, "lvm.sci.guider", MessageCode::kInfo);
  r.keywords["measured_pointing"] =
      Json{{"ra", 150.2500123},  {"dec", -20.4999871}, {"radec_offset", Json::array({0.12, -0.34})},
           {"separation", 0.36}, {"mode", "guide"},    {"fwhm", 1.42},
           {"n_sources", 37}};
  r.keywords["correction_applied"] =
      Json::array({0.1, -0.3, std::numeric_limits<double>::quiet_NaN()});
  r.timestamp_s = 1765620000;
  return r;
}

void BM_Codec_EncodeReply(benchmark::State& state) {
  const auto r = typical_guider_reply();
  for (auto _ : state) benchmark::DoNotOptimize(lvmagp::actor::encode_reply(r));
}
BENCHMARK(BM_Codec_EncodeReply);

void BM_Codec_DecodeReply(benchmark::State& state) {
  const auto e = lvmagp::actor::encode_reply(typical_guider_reply());
  for (auto _ : state) benchmark::DoNotOptimize(lvmagp::actor::decode_reply(e));
}
BENCHMARK(BM_Codec_DecodeReply);

// ===== end of codec and parser (clu) ===========================================================

// ===== transports (amqp): envelope round trips =================================================

// The q-quantile of round trips in microseconds (sorts v).
double percentile_us(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// The round trips of one latency benchmark: start() as a round trip begins, stop() when it
// ends; report() sets the counters p50_us and p99_us (microseconds, wall).
class LatencyLog {
 public:
  LatencyLog() { us_.reserve(1 << 16); }
  void start() { t0_ = std::chrono::steady_clock::now(); }
  void stop() {
    us_.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0_).count());
  }
  void report(benchmark::State& state) {
    state.counters["p50_us"] = percentile_us(us_, 0.50);
    state.counters["p99_us"] = percentile_us(us_, 0.99);
  }

 private:
  std::vector<double> us_;
  std::chrono::steady_clock::time_point t0_;
};

// A CLU command's properties and headers for rabbitmq-c, as bench_command() has them
// (command_id = correlation id, commander_id, internal false, write_to_log true). Points into
// `cid`, `commander_id` and `reply_to`, which must outlive every publish of it.
struct RawCommandProps {
  amqp_table_entry_t headers[4];
  amqp_basic_properties_t props;

  RawCommandProps(const std::string& cid, const char* commander_id, const char* reply_to) {
    auto set = [](amqp_table_entry_t& e, const char* key, amqp_field_value_kind_t kind) {
      e.key = amqp_cstring_bytes(key);
      e.value.kind = kind;
    };
    set(headers[0], "command_id", AMQP_FIELD_KIND_UTF8);
    headers[0].value.value.bytes = amqp_cstring_bytes(cid.c_str());
    set(headers[1], "commander_id", AMQP_FIELD_KIND_UTF8);
    headers[1].value.value.bytes = amqp_cstring_bytes(commander_id);
    set(headers[2], "internal", AMQP_FIELD_KIND_BOOLEAN);
    headers[2].value.value.boolean = 0;
    set(headers[3], "write_to_log", AMQP_FIELD_KIND_BOOLEAN);
    headers[3].value.value.boolean = 1;
    std::memset(&props, 0, sizeof(props));
    props._flags = AMQP_BASIC_CONTENT_TYPE_FLAG | AMQP_BASIC_CORRELATION_ID_FLAG |
                   AMQP_BASIC_REPLY_TO_FLAG | AMQP_BASIC_HEADERS_FLAG;
    props.content_type = amqp_cstring_bytes("text/json");
    props.correlation_id = amqp_cstring_bytes(cid.c_str());
    props.reply_to = amqp_cstring_bytes(reply_to);
    props.headers = amqp_table_t{4, headers};
  }
  RawCommandProps(const RawCommandProps&) = delete;  // props points into headers
  RawCommandProps& operator=(const RawCommandProps&) = delete;
};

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
      // The source root from the build (LVMAGP_SOURCE_DIR), not __FILE__: under ccache's
      // CCACHE_BASEDIR __FILE__ is relative to the build directory, so it only resolved from there.
      const std::string script = std::string(LVMAGP_SOURCE_DIR) + "/tests/support/rabbitmq.sh";
      std::string err;
      if (testing::RabbitMqBroker::available(script))
        broker = testing::RabbitMqBroker::start(script, &err);
      if (broker) url = broker->url();
    }
  }
  return url.empty() ? nullptr : &url;
}

// bench_broker_url(), or nullptr after marking the benchmark skipped.
const std::string* broker_url_or_skip(benchmark::State& state) {
  const std::string* url = bench_broker_url();
  if (url == nullptr) {
    state.SkipWithError("no RabbitMQ (rabbitmq-server not installed or did not start)");
  }
  return url;
}

// One message through RabbitMQ on loopback with AmqpTransport: mandatory publish with publisher
// confirm, delivery to a queue of the same connection, manual ack. Waits for both the delivery
// and the confirm, so it does exactly the protocol work of BM_RawRabbitmqC_RoundTrip below plus
// the hand-offs to and from the I/O thread.
void BM_AmqpTransport_RoundTrip(benchmark::State& state) {
  const std::string* url = broker_url_or_skip(state);
  if (url == nullptr) return;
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
  const std::string* url = broker_url_or_skip(state);
  if (url == nullptr) return;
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
  const RawCommandProps command(cid, "bench.client.bench.raw", "bench.client_replies");
  bool ok = true;
  for (auto _ : state) {
    amqp_basic_publish(conn, 1, amqp_cstring_bytes("sdss_exchange"),
                       amqp_cstring_bytes("command.bench.raw"), 1, 0, &command.props,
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

// A CLU ping done with rabbitmq-c alone, the floor for BM_ActorPing_Amqp_RoundTrip: a client
// connection publishes the command (mandatory, confirmed) and an actor connection on its own
// thread answers with `>` {} and `:` {"text": "Pong."} (confirmed, as aio-pika does) with CLU's
// headers; the round trip ends when the client has the confirm and both replies. No JSON, no
// parser, no asio: the same broker work as the actor ping, nothing else.
struct RawConn {
  amqp_connection_state_t conn = nullptr;
  bool ok = false;
  // prefetch: basic.qos prefetch_count of the channel (CLU: 1; 0: unlimited).
  explicit RawConn(const AmqpUrl& u, int prefetch) {
    conn = amqp_new_connection();
    amqp_socket_t* sock = amqp_tcp_socket_new(conn);
    if (amqp_socket_open(sock, u.host.c_str(), u.port) != AMQP_STATUS_OK) return;
    if (amqp_login(conn, u.vhost.c_str(), 0, 131072, 0, AMQP_SASL_METHOD_PLAIN, u.user.c_str(),
                   u.password.c_str())
            .reply_type != AMQP_RESPONSE_NORMAL) {
      return;
    }
    amqp_channel_open(conn, 1);
    amqp_basic_qos(conn, 1, 0, static_cast<std::uint16_t>(prefetch), 0);
    amqp_confirm_select(conn, 1);
    amqp_exchange_declare(conn, 1, amqp_cstring_bytes("sdss_exchange"), amqp_cstring_bytes("topic"),
                          0, 0, 1, 0, amqp_empty_table);
    ok = amqp_get_rpc_reply(conn).reply_type == AMQP_RESPONSE_NORMAL;
  }
  ~RawConn() {
    amqp_channel_close(conn, 1, AMQP_REPLY_SUCCESS);
    amqp_connection_close(conn, AMQP_REPLY_SUCCESS);
    amqp_destroy_connection(conn);
  }
  bool consume(const char* queue, const char* key) {
    amqp_queue_declare(conn, 1, amqp_cstring_bytes(queue), 0, 0, 1, 1, amqp_empty_table);
    amqp_queue_bind(conn, 1, amqp_cstring_bytes(queue), amqp_cstring_bytes("sdss_exchange"),
                    amqp_cstring_bytes(key), amqp_empty_table);
    amqp_basic_consume(conn, 1, amqp_cstring_bytes(queue), amqp_empty_bytes, 0, 0, 1,
                       amqp_empty_table);
    return amqp_get_rpc_reply(conn).reply_type == AMQP_RESPONSE_NORMAL;
  }
  // One event: 1 a delivery (acked, its correlation id in *cid), 2 a confirm, 0 time-out,
  // -1 an error.
  int next(timeval* timeout, std::string* cid) {
    amqp_maybe_release_buffers(conn);
    amqp_envelope_t env;
    amqp_rpc_reply_t r = amqp_consume_message(conn, &env, timeout, 0);
    if (r.reply_type == AMQP_RESPONSE_NORMAL) {
      if (cid != nullptr) {
        const amqp_bytes_t& c = env.message.properties.correlation_id;
        cid->assign(static_cast<const char*>(c.bytes), c.len);
      }
      amqp_basic_ack(conn, 1, env.delivery_tag, 0);
      amqp_destroy_envelope(&env);
      return 1;
    }
    if (r.reply_type == AMQP_RESPONSE_LIBRARY_EXCEPTION && r.library_error == AMQP_STATUS_TIMEOUT) {
      return 0;
    }
    if (r.reply_type == AMQP_RESPONSE_LIBRARY_EXCEPTION &&
        r.library_error == AMQP_STATUS_UNEXPECTED_STATE) {
      amqp_frame_t f;
      if (amqp_simple_wait_frame(conn, &f) != AMQP_STATUS_OK) return -1;
      if (f.frame_type == AMQP_FRAME_METHOD && f.payload.method.id == AMQP_BASIC_ACK_METHOD) {
        return 2;
      }
      return 0;  // basic.return or another method: not expected here
    }
    return -1;
  }
};

void BM_RawRabbitmqC_CluPingRoundTrip(benchmark::State& state) {
  const std::string* url = broker_url_or_skip(state);
  if (url == nullptr) return;
  auto parsed = parse_amqp_url(*url);
  const int prefetch = static_cast<int>(state.range(0));
  RawConn client(*parsed, prefetch);
  std::atomic<bool> stop{false};
  std::atomic<int> actor_ready{0};
  std::thread actor([&] {
    RawConn a(*parsed, prefetch);
    if (!a.ok || !a.consume("bench.rawping_commands", "command.bench.rawping")) {
      actor_ready = -1;
      actor_ready.notify_one();
      return;
    }
    actor_ready = 1;
    actor_ready.notify_one();
    amqp_table_entry_t h[5];
    auto text = [](amqp_table_entry_t& e, const char* k, amqp_bytes_t v) {
      e.key = amqp_cstring_bytes(k);
      e.value.kind = AMQP_FIELD_KIND_UTF8;
      e.value.value.bytes = v;
    };
    std::string cid;
    while (!stop.load()) {
      timeval tv{0, 100000};
      const int ev = a.next(&tv, &cid);
      if (ev < 0) break;
      if (ev != 1) continue;
      for (const char* code : {">", ":"}) {
        text(h[0], "message_code", amqp_cstring_bytes(code));
        text(h[1], "commander_id", amqp_cstring_bytes("bench.rawclient.bench.rawping"));
        text(h[2], "command_id", amqp_bytes_t{cid.size(), cid.data()});
        text(h[3], "sender", amqp_cstring_bytes("bench.rawping"));
        h[4].key = amqp_cstring_bytes("internal");
        h[4].value.kind = AMQP_FIELD_KIND_BOOLEAN;
        h[4].value.value.boolean = code[0] == '>';
        amqp_basic_properties_t props;
        std::memset(&props, 0, sizeof(props));
        props._flags = AMQP_BASIC_CONTENT_TYPE_FLAG | AMQP_BASIC_CORRELATION_ID_FLAG |
                       AMQP_BASIC_HEADERS_FLAG | AMQP_BASIC_TIMESTAMP_FLAG;
        props.content_type = amqp_cstring_bytes("text/json");
        props.correlation_id = amqp_bytes_t{cid.size(), cid.data()};
        props.timestamp = 1765620000;
        props.headers = amqp_table_t{5, h};
        amqp_basic_publish(a.conn, 1, amqp_cstring_bytes("sdss_exchange"),
                           amqp_cstring_bytes("reply.bench.rawclient.bench.rawping"), 0, 0, &props,
                           amqp_cstring_bytes(code[0] == '>' ? "{}" : R"({"text": "Pong."})"));
      }
    }
  });
  actor_ready.wait(0);
  if (!client.ok || actor_ready.load() != 1 ||
      !client.consume("bench.rawclient_replies", "reply.bench.rawclient.#")) {
    stop = true;
    actor.join();
    state.SkipWithError("raw setup failed");
    return;
  }
  const std::string body = R"({"command_string": "ping"})";
  bool ok = true;
  std::uint64_t n = 0;
  LatencyLog latency;
  for (auto _ : state) {
    latency.start();
    const std::string cid = std::to_string(++n);
    const RawCommandProps command(cid, "bench.rawclient.bench.rawping", "bench.rawclient_replies");
    amqp_basic_publish(client.conn, 1, amqp_cstring_bytes("sdss_exchange"),
                       amqp_cstring_bytes("command.bench.rawping"), 1, 0, &command.props,
                       amqp_cstring_bytes(body.c_str()));
    int replies = 0;
    bool confirmed = false;
    std::string got;
    while (ok && !(confirmed && replies == 2)) {
      timeval tv{10, 0};
      const int ev = client.next(&tv, &got);
      if (ev == 1 && got == cid) ++replies;
      if (ev == 2) confirmed = true;
      if (ev <= 0) ok = false;
    }
    latency.stop();
  }
  stop = true;
  actor.join();
  if (!ok) state.SkipWithError("raw ping failed");
  latency.report(state);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
// Argument: basic.qos prefetch_count of both connections, 1 as CLU (and AmqpOptions' default), 0
// unlimited; compare with BM_ActorPing_Amqp_RoundTrip of the same argument.
BENCHMARK(BM_RawRabbitmqC_CluPingRoundTrip)->Arg(1)->Arg(0)->UseRealTime();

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

// The pings of one iteration of a throughput benchmark.
struct PingBatch {
  int sent = 0;    // counted before each send
  int done = 0;    // counted as each ends
  int failed = 0;  // the ones that did not end with `:`
};

// kBatch pings per iteration, with kInFlight of them in flight, on one thread. start(w, batch)
// begins the kInFlight senders and returns what must live until the batch is done.
constexpr int kBatch = 1000, kInFlight = 64;
template <class StartSenders>
void run_inprocess_throughput(benchmark::State& state, StartSenders start) {
  PingWorld w;
  if (!w.start()) {
    state.SkipWithError("start failed");
    return;
  }
  int failed = 0;
  for (auto _ : state) {
    PingBatch batch;
    [[maybe_unused]] auto keep = start(w, batch);
    while (batch.done < kBatch) w.ex.poll();
    failed += batch.failed;
  }
  if (failed != 0) state.SkipWithError("a ping failed");
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kBatch);
}

// Throughput: 1000 pings per iteration with 64 in flight, one thread (goal >= 200,000/s); each
// ping's callback sends the next one.
void BM_ActorPing_InProcess_Throughput(benchmark::State& state) {
  run_inprocess_throughput(state, [](PingWorld& w, PingBatch& b) {
    auto send_one = std::make_unique<std::function<void()>>();
    *send_one = [&w, &b, self = send_one.get()] {
      ++b.sent;
      w.client->send_command("bench.actor", "ping", {}, [&b, self](CommandResult r) {
        ++b.done;
        if (!r.ok()) ++b.failed;
        if (b.sent < kBatch) (*self)();
      });
    };
    for (int i = 0; i < kInFlight; ++i) (*send_one)();
    return send_one;
  });
}
BENCHMARK(BM_ActorPing_InProcess_Throughput);

// The same throughput through the awaitable send_command (as the device proxies call it): 64
// coroutines, each awaiting its pings one after the other, 1000 pings per iteration.
void BM_ActorPing_InProcess_AwaitThroughput(benchmark::State& state) {
  run_inprocess_throughput(state, [](PingWorld& w, PingBatch& b) {
    for (int i = 0; i < kInFlight; ++i) {
      asio::co_spawn(
          w.ex.io(),
          [&w, &b]() -> asio::awaitable<void> {
            while (b.sent < kBatch) {
              ++b.sent;
              auto op = w.client->send_command("bench.actor", "ping");
              CommandResult r = co_await std::move(op);
              ++b.done;
              if (!r.ok()) ++b.failed;
            }
          },
          asio::detached);
    }
    return 0;  // nothing to keep: the coroutines end with the batch
  });
}
BENCHMARK(BM_ActorPing_InProcess_AwaitThroughput);

// Latency: one ping at a time; p50/p99 of the round trip in microseconds as counters.
void BM_ActorPing_InProcess_RoundTrip(benchmark::State& state) {
  PingWorld w;
  if (!w.start()) {
    state.SkipWithError("start failed");
    return;
  }
  LatencyLog latency;
  for (auto _ : state) {
    latency.start();
    bool done = false;
    w.client->send_command("bench.actor", "ping", {}, [&](CommandResult) { done = true; });
    while (!done) w.ex.poll();
    latency.stop();
  }
  latency.report(state);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_ActorPing_InProcess_RoundTrip);

// The same ping over RabbitMQ on loopback: actor and client each with their own AmqpTransport
// (as separate CLU processes would), one executor thread; compare with
// BM_RawRabbitmqC_CluPingRoundTrip (the same messages with rabbitmq-c alone) in the same run.
struct AmqpPingWorld {
  core::RealClock clock;
  std::unique_ptr<AmqpTransport> ta, tc;
  Executor ex{clock};
  std::unique_ptr<Actor> actor;
  std::unique_ptr<Client> client;
  std::thread io;
  std::string error;

  // prefetch: AmqpOptions::prefetch_count of both transports (default 1, as CLU).
  explicit AmqpPingWorld(const std::string& url, int prefetch = 1) {
    AmqpOptions o;
    o.clock = &clock;
    o.url = url;
    o.prefetch_count = prefetch;
    o.connection_name = "bench.ping.actor";
    auto a_t = AmqpTransport::create(o);
    o.connection_name = "bench.ping.client";
    auto c_t = AmqpTransport::create(o);
    if (!a_t || !c_t) {
      error = "transport";
      return;
    }
    ta = std::move(*a_t);
    tc = std::move(*c_t);
    ActorOptions ao;
    ao.name = "bench.ping.actor";
    ClientOptions co;
    co.name = "bench.ping.client";
    co.track_models = false;
    auto a = Actor::create(ao, *ta, ex);
    auto c = Client::create(co, *tc, ex);
    if (!a || !c) {
      error = "create";
      return;
    }
    actor = std::move(*a);
    client = std::move(*c);
    std::atomic<int> ready{0};
    auto count = [&](core::Status s) {
      ready.fetch_add(s ? 1 : 100);
      ready.notify_all();
    };
    actor->start(count);
    client->start(count);
    io = std::thread([this] { ex.run(); });
    for (int v = ready.load(); v < 2; v = ready.load()) ready.wait(v);
    if (ready.load() != 2) error = "start";
  }
  ~AmqpPingWorld() {
    if (io.joinable()) {
      std::atomic<bool> cleaned{false};
      ex.post([&] {
        actor.reset();
        client.reset();
        cleaned = true;
        cleaned.notify_one();
      });
      cleaned.wait(false);
      ex.stop();
      io.join();
    }
    if (ta) ta->close();
    if (tc) tc->close();
  }
};

void BM_ActorPing_Amqp_RoundTrip(benchmark::State& state) {
  const std::string* url = broker_url_or_skip(state);
  if (url == nullptr) return;
  AmqpPingWorld w(*url, static_cast<int>(state.range(0)));
  if (!w.error.empty()) {
    state.SkipWithError(w.error.c_str());
    return;
  }
  // Each iteration is a chain of kChain pings, one at a time, sent and timed on the executor
  // thread (the client's own thread, as the raw floor sends and times on its client thread); the
  // benchmark thread only starts the chain and waits for its end, so its two wake-ups are not in
  // the per-ping round trips (p50_us, p99_us). Time per iteration is kChain round trips.
  constexpr int kChain = 10;
  LatencyLog latency;        // executor thread; reported after the last chain ended
  int failed = 0;            // executor thread; read after the chain ended
  std::atomic<int> done{0};  // outlives the loop: the last callback may still be notifying
  std::function<void(int)> ping = [&](int left) {
    latency.start();
    SendOptions so;
    so.time_limit_s = 10;
    w.client->send_command("bench.ping.actor", "ping", so, [&, left](CommandResult r) {
      latency.stop();
      if (!r.ok()) ++failed;
      if (left > 1) {
        ping(left - 1);
        return;
      }
      done.store(1);
      done.notify_one();
    });
  };
  for (auto _ : state) {
    done = 0;
    w.ex.post([&] { ping(kChain); });
    done.wait(0);
  }
  if (failed != 0) state.SkipWithError("a ping failed");
  latency.report(state);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kChain);
}
// Argument: prefetch_count, as for BM_RawRabbitmqC_CluPingRoundTrip.
BENCHMARK(BM_ActorPing_Amqp_RoundTrip)->Arg(1)->Arg(0)->UseRealTime();

// Throughput over RabbitMQ: 1000 pings per iteration with 64 in flight.
void BM_ActorPing_Amqp_Throughput(benchmark::State& state) {
  const std::string* url = broker_url_or_skip(state);
  if (url == nullptr) return;
  AmqpPingWorld w(*url);
  if (!w.error.empty()) {
    state.SkipWithError(w.error.c_str());
    return;
  }
  constexpr int kBatch = 1000, kInFlight = 64;
  std::atomic<int> failed{0};
  std::atomic<int> done{0};  // outlives the loop: the last callback may still be notifying
  for (auto _ : state) {
    done = 0;
    int sent = 0;  // on the executor thread only
    std::function<void()> send_one = [&] {
      ++sent;
      SendOptions so;
      so.time_limit_s = 30;
      w.client->send_command("bench.ping.actor", "ping", so, [&](CommandResult r) {
        if (!r.ok()) failed.fetch_add(1);
        if (sent < kBatch) send_one();
        done.fetch_add(1);
        done.notify_one();
      });
    };
    w.ex.post([&] {
      for (int i = 0; i < kInFlight; ++i) send_one();
    });
    for (int v = done.load(); v < kBatch; v = done.load()) done.wait(v);
  }
  if (failed.load() != 0) state.SkipWithError("a ping failed");
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kBatch);
}
BENCHMARK(BM_ActorPing_Amqp_Throughput)->UseRealTime();

// ===== end of actor runtime (runtime) ==========================================================

}  // namespace

BENCHMARK_MAIN();
