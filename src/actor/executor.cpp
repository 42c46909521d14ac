#include "actor/executor.hpp"

#include <chrono>
#include <cmath>
#include <tuple>

#include <asio/executor_work_guard.hpp>
#include <asio/experimental/as_tuple.hpp>
#include <asio/steady_timer.hpp>
#include <asio/this_coro.hpp>
#include <asio/use_awaitable.hpp>

namespace lvmagp::actor {

namespace detail {

bool PostGuard::post(std::function<void()> fn) {
  std::lock_guard lock(mutex_);
  if (io_ == nullptr) return false;
  asio::post(*io_, std::move(fn));
  return true;
}

void PostGuard::close() {
  std::lock_guard lock(mutex_);
  io_ = nullptr;
}

}  // namespace detail

Executor::Executor(core::Clock& clock)
    : clock_(clock), guard_(std::make_shared<detail::PostGuard>(&io_)) {}

Executor::~Executor() {
  guard_->close();
}

void Executor::run() {
  auto work = asio::make_work_guard(io_);
  io_.restart();
  io_.run();
}

void Executor::stop() {
  io_.stop();
}

std::size_t Executor::poll() {
  if (io_.stopped()) io_.restart();
  std::size_t n = io_.poll();
  if (io_.stopped()) io_.restart();
  return n;
}

std::size_t Executor::run_virtual(core::VirtualClock& clock, std::optional<core::TimePoint> until) {
  std::size_t count = 0;
  for (;;) {
    std::size_t n = poll();
    count += n;
    if (n > 0) continue;
    std::optional<core::TimePoint> next = clock.next_due();
    if (!next) break;
    if (until && *next > *until) {
      clock.advance_to(*until);
      // advance_to may fire past-due timers only; they were accounted for by next_due.
      count += poll();
      break;
    }
    if (clock.step()) ++count;
  }
  return count;
}

// ------------------------------------------------------------------------------------------

struct Event::State {
  asio::steady_timer* timer = nullptr;  // the waiter's timer while it waits (executor thread)
  bool set = false;
  bool timed_out = false;
};

Event::Event() : state_(std::make_shared<State>()) {}

void Event::set() {
  state_->set = true;
  if (state_->timer != nullptr) state_->timer->cancel();
}

bool Event::is_set() const {
  return state_->set;
}

asio::awaitable<core::Status> Event::wait(Executor& executor,
                                          std::optional<core::TimePoint> deadline) {
  std::shared_ptr<State> st = state_;
  if (st->set) co_return core::ok();
  // The timer never expires by itself: set(), the clock deadline or a cancellation wakes it.
  asio::steady_timer timer(co_await asio::this_coro::executor,
                           asio::steady_timer::time_point::max());
  st->timer = &timer;
  st->timed_out = false;
  core::TimerId clock_timer = 0;
  if (deadline) {
    std::weak_ptr<State> weak = st;
    auto guard = executor.guard();
    clock_timer = executor.clock().schedule_at(*deadline, [weak, guard] {
      guard->post([weak] {
        auto s = weak.lock();
        if (!s || s->set || s->timer == nullptr) return;
        s->timed_out = true;
        s->timer->cancel();
      });
    });
  }
  co_await timer.async_wait(asio::experimental::as_tuple(asio::use_awaitable));
  st->timer = nullptr;
  if (clock_timer != 0) executor.clock().cancel(clock_timer);
  if (st->set) co_return core::ok();
  if (st->timed_out) co_return core::fail(core::ErrorCode::kTimeout, "deadline passed");
  co_return core::fail(core::ErrorCode::kCancelled, "wait cancelled");
}

asio::awaitable<core::Status> sleep_until(Executor& executor, core::TimePoint when) {
  Event never;
  core::Status s = co_await never.wait(executor, when);
  if (!s && s.error().code == core::ErrorCode::kTimeout) co_return core::ok();
  co_return s;
}

asio::awaitable<core::Status> sleep_for(Executor& executor, core::Duration delay) {
  if (delay < core::Duration::zero()) delay = core::Duration::zero();
  return sleep_until(executor, executor.now() + delay);
}

core::Duration seconds(double s) {
  if (!(s > 0)) return core::Duration::zero();
  if (s > 1e9) s = 1e9;  // ~31 years: far enough, and safe from overflow
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}

}  // namespace lvmagp::actor
