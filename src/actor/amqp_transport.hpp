// actor/amqp_transport.hpp: the Transport over RabbitMQ (AMQP 0-9-1, rabbitmq-c), as CLU does it.
//
// Broker objects exactly as CLU declares them (reference/lvm-software.md §1.1, §1.10): exchange
// `sdss_exchange`, topic, durable=false, auto_delete=true, internal=false; queues durable=false,
// exclusive as QueueSpec says (CLU: true), auto_delete=false; basic.qos prefetch (CLU: 1); manual
// ack after the handler returns; publisher confirms on; every publish mandatory=1, so a message no
// queue takes comes back as basic.return and its StatusHandler gets kNotFound with
// unroutable_message() ("Failed routing message to consumer '<name>'."). Header types on the wire:
// see FieldValue (str -> 'S', bool -> 't', void -> 'V', int64 -> 'l', double -> 'd').
// Threads: one I/O thread owns the rabbitmq-c connection (it is not thread-safe); every public
// call is posted to it through a locked queue and an eventfd, and every handler runs on it.
// Time: only the injected core::Clock: backoff between reconnection attempts and the heartbeat
// service ticks are clock timers (use a real-time clock; rabbitmq-c itself times the socket
// connect, the handshake and missing heartbeats on CLOCK_MONOTONIC). After a lost connection
// it reconnects with backoff, re-declares the exchange, queues, bindings and consumers, and goes
// on; what was pending at the loss fails with kUnavailable. Nothing throws.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "actor/transport.hpp"
#include "core/clock.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

// amqp://user:password@host:port/vhost, split; defaults are CLU's (guest/guest@localhost:5672/).
struct AmqpUrl {
  std::string user = "guest";
  std::string password = "guest";
  std::string host = "localhost";
  int port = 5672;
  std::string vhost = "/";

  // "amqp://guest:***@localhost:5672/": the password never appears in messages or logs.
  std::string redacted() const;
};

// Parses "amqp://[user[:password]@]host[:port][/vhost]" with %XX escapes (RFC 3986). An empty
// or missing vhost is "/" (as aio-pika reads CLU's "amqp://guest:guest@10.8.38.21:5672/");
// "/%2F" is also "/". amqps:// (TLS) is not supported: kInvalidArgument naming the URL.
core::Result<AmqpUrl> parse_amqp_url(std::string_view url);

// The broker to use: `url` when not empty, else the environment variable LVMAGP_AMQP_URL when set
// and not empty, else CLU's defaults.
core::Result<AmqpUrl> resolve_amqp_url(std::string_view url);

// Seconds to wait before reconnection attempt `attempt` (1 = the first retry after a loss).
using BackoffFunction = std::function<double(int attempt)>;
// 0.1 s * 2^(attempt-1), at most 5 s.
double default_backoff_s(int attempt);

struct AmqpOptions {
  // The clock for backoff and heartbeat ticks. Required; not owned; must outlive the transport.
  core::Clock* clock = nullptr;
  // Broker URL; empty: LVMAGP_AMQP_URL, then CLU's defaults (resolve_amqp_url).
  std::string url;
  // Shown by the broker as the connection's name (client property "connection_name"); CLU
  // actors are usually named after the actor. Empty: not sent.
  std::string connection_name;
  // Heartbeat interval asked of the broker, in seconds; 0 disables heartbeats. A dead peer is
  // noticed after about twice this. Default 10 (RabbitMQ's own default is 60).
  int heartbeat_s = 10;
  // Time limit of the TCP connect and of the AMQP handshake (login), seconds. Default 5.
  double connect_timeout_s = 5.0;
  // Time limit of each synchronous AMQP method (declare, bind, consume, close), seconds.
  // Default 10.
  double rpc_timeout_s = 10.0;
  // basic.qos prefetch_count: unacknowledged deliveries in flight per consumer. CLU: 1.
  int prefetch_count = 1;
  // Largest AMQP frame, bytes; larger bodies are split by rabbitmq-c. Default 131072 (RabbitMQ's).
  int frame_max = 131072;
  // Delay before each reconnection attempt. Default default_backoff_s.
  BackoffFunction backoff = default_backoff_s;
  // Installed before the first connection attempt, so no transition is missed (optional).
  StateHandler on_state;

  core::Status validate() const;
};

class AmqpTransport final : public Transport {
 public:
  // Validates the options, resolves the URL and starts the I/O thread, which connects in the
  // background (state kConnecting until the first success or failure). Fails only for bad
  // options or a bad URL, never because the broker is down.
  static core::Result<std::unique_ptr<AmqpTransport>> create(AmqpOptions options);
  ~AmqpTransport() override;  // close(), then joins the I/O thread

  core::Result<SubscriptionId> bind(QueueSpec spec, DeliveryHandler on_delivery,
                                    StatusHandler on_bound = {}) override;
  void unbind(SubscriptionId id, StatusHandler on_done = {}) override;
  void publish(Envelope envelope, StatusHandler on_done = {}) override;
  ConnectionState state() const override;
  void set_state_handler(StateHandler handler) override;
  void close() override;

  const AmqpUrl& url() const;
  // Connection attempts so far (successful or not) and successful connections.
  std::uint64_t connection_attempts() const;
  std::uint64_t connections() const;

 private:
  struct Impl;
  explicit AmqpTransport(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

}  // namespace lvmagp::actor
