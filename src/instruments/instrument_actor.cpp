#include "instruments/instrument_actor.hpp"

#include <exception>
#include <utility>

#include <asio/bind_cancellation_slot.hpp>
#include <asio/co_spawn.hpp>

namespace lvmagp::instruments {

InstrumentActor::InstrumentActor(std::unique_ptr<actor::Actor> actor, std::shared_ptr<void> state,
                                 Background background)
    : actor_(std::move(actor)), state_(std::move(state)), background_(std::move(background)) {}

InstrumentActor::~InstrumentActor() {
  *stopped_ = true;
  if (background_running_) cancel_->emit(asio::cancellation_type::all);
  actor_.reset();
}

asio::awaitable<core::Status> InstrumentActor::start(double time_limit_s) {
  auto op = actor_->start(time_limit_s);
  core::Status st = co_await std::move(op);
  if (!st) co_return st;
  if (background_ && !background_running_) {
    background_running_ = true;
    asio::co_spawn(
        actor_->executor().io(), background_(stopped_),
        asio::bind_cancellation_slot(cancel_->slot(), [keep = cancel_](std::exception_ptr) {}));
  }
  co_return core::ok();
}

core::Result<std::unique_ptr<actor::Actor>> make_actor(const std::string& name,
                                                       const std::string& version,
                                                       actor::Json schema,
                                                       std::vector<actor::CommandDef> commands,
                                                       actor::Transport& transport,
                                                       actor::Executor& executor) {
  actor::ActorOptions o;
  o.name = name;
  o.version = version;
  o.schema = std::move(schema);
  auto a = actor::Actor::create(std::move(o), transport, executor);
  if (!a) return tl::unexpected(a.error());
  for (auto& c : commands) {
    if (auto st = (*a)->add_command(std::move(c)); !st) return tl::unexpected(st.error());
  }
  return std::move(*a);
}

std::string error_text(const core::Error& error) {
  return error.message;
}

}  // namespace lvmagp::instruments

namespace lvmagp::instruments {

asio::awaitable<void> tick_loop(actor::Executor& executor, double period_s,
                                std::function<asio::awaitable<void>()> tick) {
  co_await asio::this_coro::throw_if_cancelled(false);
  for (;;) {
    auto wait = actor::sleep_for(executor, actor::seconds(period_s));
    core::Status st = co_await std::move(wait);
    if (!st) co_return;
    auto cs = co_await asio::this_coro::cancellation_state;
    if (cs.cancelled() != asio::cancellation_type::none) co_return;
    auto t = tick();
    co_await std::move(t);
    cs = co_await asio::this_coro::cancellation_state;
    if (cs.cancelled() != asio::cancellation_type::none) co_return;
  }
}

}  // namespace lvmagp::instruments
