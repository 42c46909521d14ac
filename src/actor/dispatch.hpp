// actor/dispatch.hpp: the hand-off between a transport's I/O thread and an Executor, shared by
// Actor and Client.
//
// bind_on_executor() binds a queue and runs the delivery handler and the bind's outcome on the
// executor's thread (deliveries arrive on the transport's I/O thread); a delivery posted after
// the executor is gone is dropped. await_started() turns a callback-style start(done) into a
// coroutine (lazy: it starts when awaited; arguments are kept by value) with a time limit on the
// executor's clock. Both must be called on the executor's
// thread; nothing throws.
#pragma once

#include <functional>
#include <string>

#include <asio/awaitable.hpp>

#include "actor/executor.hpp"
#include "actor/transport.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

// transport.bind(spec, ...) with `on_envelope` and `on_bound` posted to `executor`. A bind
// refused at once (kInvalidArgument, kBusy) is returned and `on_bound` is not called.
core::Result<SubscriptionId> bind_on_executor(Transport& transport, Executor& executor,
                                              QueueSpec spec,
                                              std::function<void(const Envelope&)> on_envelope,
                                              std::function<void(core::Status)> on_bound);

// The same, with `wanted` run first on the delivering thread (it must be thread-safe and cheap):
// an envelope it refuses is dropped there, without a hop to the executor.
core::Result<SubscriptionId> bind_on_executor(Transport& transport, Executor& executor,
                                              QueueSpec spec,
                                              std::function<bool(const Envelope&)> wanted,
                                              std::function<void(const Envelope&)> on_envelope,
                                              std::function<void(core::Status)> on_bound);

// Calls start(done) and waits for done's status, at most time_limit_s on the executor's clock.
// A time-out is kTimeout "<what>: <the wait's message>"; otherwise done's status.
asio::awaitable<core::Status> await_started(
    Executor& executor, std::function<void(std::function<void(core::Status)>)> start,
    double time_limit_s, std::string what);

}  // namespace lvmagp::actor
