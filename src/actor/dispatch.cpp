#include "actor/dispatch.hpp"

#include <memory>
#include <utility>

namespace lvmagp::actor {

core::Result<SubscriptionId> bind_on_executor(Transport& transport, Executor& executor,
                                              QueueSpec spec,
                                              std::function<void(const Envelope&)> on_envelope,
                                              std::function<void(core::Status)> on_bound) {
  return bind_on_executor(transport, executor, std::move(spec), {}, std::move(on_envelope),
                          std::move(on_bound));
}

core::Result<SubscriptionId> bind_on_executor(Transport& transport, Executor& executor,
                                              QueueSpec spec,
                                              std::function<bool(const Envelope&)> wanted,
                                              std::function<void(const Envelope&)> on_envelope,
                                              std::function<void(core::Status)> on_bound) {
  auto guard = executor.guard();
  auto on_env = std::make_shared<std::function<void(const Envelope&)>>(std::move(on_envelope));
  auto done = std::make_shared<std::function<void(core::Status)>>(std::move(on_bound));
  return transport.bind(
      std::move(spec),
      [guard, on_env, wanted = std::move(wanted)](const Delivery& d) {
        if (wanted && !wanted(*d)) return;
        guard->post_callable([on_env, env = d.envelope] { (*on_env)(*env); });
      },
      [guard, done](core::Status s) {
        guard->post([done, s] {
          if (*done) (*done)(s);
        });
      });
}

asio::awaitable<core::Status> await_started(
    Executor& executor, std::function<void(std::function<void(core::Status)>)> start,
    double time_limit_s, std::string what) {
  auto ev = std::make_shared<Event>();
  auto result = std::make_shared<core::Status>(core::ok());
  start([ev, result](core::Status s) {
    *result = std::move(s);
    ev->set();
  });
  const core::TimePoint deadline = executor.now() + seconds(time_limit_s);
  auto op = ev->wait(executor, deadline);
  core::Status w = co_await std::move(op);
  if (!w) co_return core::fail(w.error().code, what + ": " + w.error().message);
  co_return *result;
}

}  // namespace lvmagp::actor
