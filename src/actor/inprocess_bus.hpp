// actor/inprocess_bus.hpp: a topic exchange inside the process, for embedded mode and tests.
//
// InProcessBus plays the broker: connect() gives each participant a Transport. Routing follows
// AMQP topic exchanges exactly (topic_matches: '*' one word, '#' zero or more), a message goes
// once to each queue with a matching binding, and a mandatory publish no queue takes fails with
// the same kNotFound unroutable_message() text as AmqpTransport's basic.return. Zero-copy: every
// receiving queue gets the same std::shared_ptr<const Envelope>. Delivery: publish() routes at
// once (so on_done runs before publish returns) and appends to one bus-wide FIFO; the thread that
// finds the bus idle delivers until the FIFO is empty, so handlers run one at a time, in publish
// order, on a publishing thread; a publish from inside a handler is queued, never recursive.
// Exclusive queues are owned by their connection and deleted when it closes. Thread-safe.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "actor/transport.hpp"

namespace lvmagp::actor {

namespace detail {
class BusCore;
}

class InProcessBus {
 public:
  InProcessBus();
  ~InProcessBus();
  InProcessBus(const InProcessBus&) = delete;
  InProcessBus& operator=(const InProcessBus&) = delete;

  // A new connection to this bus. It stays usable after the bus object is destroyed (they share
  // the routing state), so destruction order does not matter. `name` appears in error messages.
  std::unique_ptr<Transport> connect(std::string name = {});

  // Queues currently declared (for tests and diagnostics).
  std::size_t queue_count() const;
  // Exceptions thrown by handlers; they are caught, counted and dropped so one faulty handler
  // cannot stop delivery to everybody else.
  std::size_t handler_exceptions() const;

 private:
  std::shared_ptr<detail::BusCore> core_;
};

}  // namespace lvmagp::actor
