// instruments/instrument_actor.hpp: what every instrument actor (lvm.<tel>.pwi, .foc, .km,
// lvm.spec.fibsel, .agcam) shares: an actor::Actor serving one device driver through the
// devices/ interfaces, plus background tasks (the 1 s status broadcast of lvmpwi) that run on the
// actor's executor and the injected clock.
//
// Drivers are any implementation of the interfaces (simulator, PWI4 HTTP, proxies), so the same
// actor serves hardware and simulation. Threads: create on any thread before the executor runs,
// then use only on the executor's thread; destroy it before the Executor and the Transport.
// Failures are core::Result values; nothing throws.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include <asio/awaitable.hpp>
#include <asio/cancellation_signal.hpp>

#include "actor/actor.hpp"
#include "actor/executor.hpp"
#include "core/result.hpp"

namespace lvmagp::instruments {

class InstrumentActor {
 public:
  // A background task: runs until *stopped becomes true or the coroutine is cancelled.
  using Background = std::function<asio::awaitable<void>(std::shared_ptr<bool> stopped)>;

  // `state` is whatever the command handlers share (kept alive as long as this object).
  InstrumentActor(std::unique_ptr<actor::Actor> actor, std::shared_ptr<void> state,
                  Background background = {});
  ~InstrumentActor();  // stops the background task, then destroys the actor
  InstrumentActor(const InstrumentActor&) = delete;
  InstrumentActor& operator=(const InstrumentActor&) = delete;

  // Binds the actor's queues, then starts the background task. kBusy when another instance of
  // the actor runs (AMQP).
  asio::awaitable<core::Status> start(double time_limit_s = 10.0);

  actor::Actor& actor() { return *actor_; }
  const std::string& name() const { return actor_->name(); }

 private:
  std::unique_ptr<actor::Actor> actor_;
  std::shared_ptr<void> state_;
  Background background_;
  std::shared_ptr<bool> stopped_ = std::make_shared<bool>(false);
  // Shared with the background task's completion handler: a task suspended in a device call
  // (an INDI or PWI4 request) resumes after this object is gone and still touches its slot.
  std::shared_ptr<asio::cancellation_signal> cancel_ =
      std::make_shared<asio::cancellation_signal>();
  bool background_running_ = false;
};

// Creates an actor with `schema` (draft-07, root properties) and the given commands.
core::Result<std::unique_ptr<actor::Actor>> make_actor(const std::string& name,
                                                       const std::string& version,
                                                       actor::Json schema,
                                                       std::vector<actor::CommandDef> commands,
                                                       actor::Transport& transport,
                                                       actor::Executor& executor);

// "<code>: <message>" as an f/e reply text: the driver's message, unchanged.
std::string error_text(const core::Error& error);

// The lvmagp version reported by every instrument actor.
inline constexpr const char* kInstrumentsVersion = "0.1.0";

}  // namespace lvmagp::instruments

#include <variant>

#include <asio/experimental/awaitable_operators.hpp>
#include <asio/this_coro.hpp>

namespace lvmagp::instruments {

// Calls `tick` every `period_s` on the executor's clock until cancelled (never throws: the
// cancellation ends the loop).
asio::awaitable<void> tick_loop(actor::Executor& executor, double period_s,
                                std::function<asio::awaitable<void>()> tick);

// Awaits `op` while `tick` streams status every `period_s` (lvmpwi's and lvmtan's `i` status
// while a motion runs); the ticking stops when `op` completes. T is a core::Result.
template <class T>
asio::awaitable<T> with_status_stream(asio::awaitable<T> op, actor::Executor& executor,
                                      double period_s,
                                      std::function<asio::awaitable<void>()> tick) {
  using namespace asio::experimental::awaitable_operators;
  auto streamer = tick_loop(executor, period_s, std::move(tick));
  auto both = std::move(op) || std::move(streamer);
  auto v = co_await std::move(both);
  if (v.index() == 0) co_return std::get<0>(std::move(v));
  co_return T(tl::unexpected(core::Error{core::ErrorCode::kCancelled, "cancelled"}));
}

}  // namespace lvmagp::instruments
