// actor/transport.hpp: how envelopes move between actors and clients, whatever carries them.
//
// A Transport is one participant's connection to a topic exchange (CLU's `sdss_exchange`):
// bind() declares a queue with its binding keys and consumes from it, publish() sends an
// envelope with mandatory routing, so a message no queue takes is reported back as a failure
// (AMQP basic.return; CLU's "Failed routing message to consumer '<name>'."). Implementations:
// InProcessBus connections (embedded mode, tests) and AmqpTransport (RabbitMQ via rabbitmq-c).
// Thread safety: every member function may be called from any thread, also from inside a
// handler. Handlers run on the transport's delivery thread (see each implementation), one at a
// time per transport; they must return quickly (hand work to an executor) and must not block
// waiting for another delivery. Nothing throws; failures arrive as core::Status in handlers.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "actor/envelope.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

// What a consumer receives. The envelope is shared, not copied: keep the pointer to keep it.
struct Delivery {
  std::shared_ptr<const Envelope> envelope;
  std::string_view queue;    // the queue it was consumed from (valid during the handler)
  bool redelivered = false;  // AMQP redelivered flag (always false in process)
  const Envelope& operator*() const { return *envelope; }
  const Envelope* operator->() const { return envelope.get(); }
};

// A queue to declare, bind to the exchange and consume from. CLU's flags: not durable,
// exclusive, not auto-delete (reference/lvm-software.md §1.1).
struct QueueSpec {
  // Queue name, e.g. "lvm.sci.guider_commands". Required, at most 255 bytes.
  std::string name;
  // Topic binding keys on the exchange ("command.lvm.sci.guider", "reply.#"). At least one;
  // each at most 255 bytes; words separated by '.', '*' one word, '#' zero or more words.
  std::vector<std::string> binding_keys;
  // Exclusive to this connection (CLU: true). A second connection binding an exclusive queue
  // of the same name fails with kBusy ("another instance ... is running").
  bool exclusive = true;

  core::Status validate() const;
};

// How an actor's command queue is bound.
enum class CommandBinding {
  kExact,    // "command.{name}": only commands for this actor (default; compatible with CLU
             // senders, which always publish exactly "command.{consumer}")
  kCluWide,  // "command.{name}.#": CLU's own binding; also takes "command.{name}.x" commands
};

// "{name}_commands" bound to "command.{name}" (or "command.{name}.#").
QueueSpec commands_queue(std::string_view actor_name,
                         CommandBinding binding = CommandBinding::kExact);
// "{name}_replies" bound to "reply.#": every reply of every actor, as in CLU. With `own_only`,
// bound to "reply.#.{name}.#" instead: the replies to this client's commands (an actor replies on
// "reply.{commander_id}", and this client's commander ids are "{name}.{consumer}", or, sent
// while an actor runs a command, "{that command's commander id}.{consumer}").
QueueSpec replies_queue(std::string_view client_name, bool own_only = false);

// True when the AMQP topic pattern (words split at '.', '*' = exactly one word, '#' = zero or
// more words) matches the routing key. Empty words are words: "reply..x" has three.
bool topic_matches(std::string_view pattern, std::string_view routing_key);

enum class ConnectionState {
  kConnecting,    // first connection attempt in progress
  kConnected,     // exchange, queues and consumers are declared; publishing works
  kDisconnected,  // the connection was lost or refused; retrying with backoff
  kClosed,        // close() was called; terminal
};
std::string_view to_string(ConnectionState state);

using SubscriptionId = std::uint64_t;
using DeliveryHandler = std::function<void(const Delivery&)>;
// Called exactly once per publish / bind / unbind with the outcome.
using StatusHandler = std::function<void(core::Status)>;
// Called on every state change, with a reason ("connected to 127.0.0.1:5672 vhost /",
// "connection lost: ...").
using StateHandler = std::function<void(ConnectionState, const std::string& reason)>;

class Transport {
 public:
  virtual ~Transport() = default;

  // Declares the queue, binds it and starts consuming; `on_delivery` gets every message routed
  // to it, acknowledged when the handler returns. Returns at once with the subscription id, or
  // kInvalidArgument for a bad spec, or kBusy when this transport already consumes a queue of
  // that name. `on_bound` (optional) reports the broker's answer: ok once the queue is consumed,
  // kBusy if another connection holds the exclusive queue (the subscription is then dropped),
  // kCancelled if the transport closes first. While disconnected the binding is remembered and
  // declared on (re)connection.
  virtual core::Result<SubscriptionId> bind(QueueSpec spec, DeliveryHandler on_delivery,
                                            StatusHandler on_bound = {}) = 0;
  // Stops consuming and deletes the queue, so nothing more is routed to it (a mandatory publish
  // that only it matched now fails as unroutable). Unknown ids: kNotFound.
  virtual void unbind(SubscriptionId id, StatusHandler on_done = {}) = 0;

  // Publishes with mandatory routing. `on_done` (optional) gets ok once the message is routed to
  // at least one queue (AMQP: confirmed by the broker), kNotFound with unroutable_message() when
  // no queue takes it, kUnavailable when not connected or the connection dropped before the
  // broker confirmed (the message may or may not have been delivered then).
  virtual void publish(Envelope envelope, StatusHandler on_done = {}) = 0;

  virtual ConnectionState state() const = 0;
  // Replaces the state handler; it is called once with the current state, then on each change.
  virtual void set_state_handler(StateHandler handler) = 0;

  // Stops consuming, fails what is pending with kCancelled, closes the connection. Idempotent;
  // after close() publish fails with kUnavailable. Must not be called from inside a handler of
  // this transport when the implementation joins a thread (AmqpTransport: it returns at once
  // then and the I/O thread finishes the close on its own).
  virtual void close() = 0;
};

}  // namespace lvmagp::actor
