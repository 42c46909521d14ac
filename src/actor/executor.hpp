// actor/executor.hpp: where asio, C++20 coroutines and the injected core::Clock meet.
//
// An Executor owns one asio::io_context (run by one thread at a time) and borrows a core::Clock.
// Every wait goes through the clock, never through asio's own timers: sleep_until() schedules a
// clock timer whose callback posts the wake-up into the io_context. Two ways to drive it:
//   * real time (RealClock, ScaledClock): run() on one thread until stop();
//   * discrete-event (VirtualClock): run_virtual() runs every ready handler, and when none is
//     left advances the VirtualClock to its next timer (which posts more handlers), until nothing
//     is pending or a time limit is reached; deterministic for a given input.
// Thread safety: post() may be called from any thread (also after the Executor is gone: the call
// is then dropped); everything else belongs to the thread running the io_context. Waits report
// cancellation and time-outs as core::Status (kCancelled, kTimeout); nothing here throws.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>

#include <asio/awaitable.hpp>
#include <asio/io_context.hpp>
#include <asio/post.hpp>

#include "core/clock.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

namespace detail {
// Lets other threads (clock callbacks, transport I/O threads) post into an io_context that may
// already be gone: post() is a no-op once close() has run.
class PostGuard {
 public:
  explicit PostGuard(asio::io_context* io) : io_(io) {}
  bool post(std::function<void()> fn);
  // The same for any callable, handed to asio as it is (no std::function allocation).
  template <class F>
  bool post_callable(F&& fn) {
    std::lock_guard lock(mutex_);
    if (io_ == nullptr) return false;
    asio::post(*io_, std::forward<F>(fn));
    return true;
  }
  void close();

 private:
  std::mutex mutex_;
  asio::io_context* io_;
};
}  // namespace detail

class Executor {
 public:
  // `clock` is not owned and must outlive the Executor.
  explicit Executor(core::Clock& clock);
  ~Executor();  // drops later post() calls, then destroys pending handlers and coroutine frames
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  asio::io_context& io() { return io_; }
  asio::io_context::executor_type get_executor() { return io_.get_executor(); }
  core::Clock& clock() const { return clock_; }
  core::TimePoint now() const { return clock_.now(); }

  // Runs `fn` on the io_context thread; safe from any thread. False when the Executor is gone.
  bool post(std::function<void()> fn) { return guard_->post(std::move(fn)); }
  // A handle other threads may keep to post into this executor after it is destroyed (no-op).
  std::shared_ptr<detail::PostGuard> guard() const { return guard_; }

  // Real time: runs handlers on the calling thread until stop() (keeps running while idle).
  void run();
  // Makes run() return as soon as possible; thread-safe.
  void stop();
  // Runs the handlers that are ready now, without waiting; returns how many ran.
  std::size_t poll();

  // Discrete-event time: `clock` must be the VirtualClock this Executor was built with. Runs
  // ready handlers until none is left, then advances `clock` to its next timer, and so on, until
  // no handler and no timer is pending (the clock stays at the last timer), or the next timer
  // lies after `until` (the clock is then left at `until`). Returns the number of handlers and
  // timers run. Call from one thread only.
  std::size_t run_virtual(core::VirtualClock& clock, std::optional<core::TimePoint> until = {});

 private:
  core::Clock& clock_;
  asio::io_context io_;
  std::shared_ptr<detail::PostGuard> guard_;
  bool stop_requested_ = false;
};

// A one-shot event for coroutines on one Executor: wait() returns once set() was called (also
// before the wait), or when the deadline passes, or when the awaiting coroutine is cancelled
// (asio cancellation slot, e.g. a command's --stop or time-out). set() and wait() must run on
// the executor's thread; one waiter at a time.
class Event {
 public:
  Event();
  void set();
  bool is_set() const;
  // ok: set; kTimeout: `deadline` (a clock time) passed first; kCancelled: cancelled first.
  asio::awaitable<core::Status> wait(Executor& executor,
                                     std::optional<core::TimePoint> deadline = {});

 private:
  struct State;
  std::shared_ptr<State> state_;
};

// Waits until the clock reads `when` (at once if it is past). ok when the time came,
// kCancelled when the coroutine was cancelled first (the clock timer is then removed).
asio::awaitable<core::Status> sleep_until(Executor& executor, core::TimePoint when);
// sleep_until(now + delay); a negative delay is zero.
asio::awaitable<core::Status> sleep_for(Executor& executor, core::Duration delay);

// Seconds as a core::Duration (rounded to the nanosecond); negative or NaN values give zero.
core::Duration seconds(double s);

}  // namespace lvmagp::actor
