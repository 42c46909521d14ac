// core/clock.hpp: the one source of "now" and of waiting for every layer that is not pure.
//
// Who may read time: only through an injected Clock. RealClock is the only code in the project
// that reads std::chrono::system_clock; pure layers take times as arguments. A timer is a
// callback run once at or after a TimePoint (POSIX time, core/time.hpp); callbacks must be short
// (post work to an executor and return), because they run on the clock's own thread (RealClock,
// ScaledClock) or on the thread that advances a VirtualClock.
// Determinism: a VirtualClock fires timers in time order, ties in scheduling order, and its
// now() moves only when it is advanced, so a simulation is a pure function of its inputs.
// Thread safety: every member of every clock may be called from any thread, including from a
// callback (schedule, cancel, now); callbacks run with no clock lock held. No exceptions.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <unordered_map>

#include "core/time.hpp"

namespace lvmagp::core {

// Identifies a scheduled timer; ids are unique per clock and never 0.
using TimerId = std::uint64_t;
using Duration = std::chrono::nanoseconds;

class Clock {
 public:
  virtual ~Clock() = default;

  // The current time.
  virtual TimePoint now() const = 0;
  // Runs `callback` once, at or after `when` (a time already past is due at once). Returns an id
  // for cancel(). The clock owns the callback until it has run or been cancelled.
  virtual TimerId schedule_at(TimePoint when, std::function<void()> callback) = 0;
  // Stops a timer that has not started to run: true if it was pending and now never runs;
  // false if it already ran, is running now, was cancelled or is unknown. It does not wait for a
  // running callback.
  virtual bool cancel(TimerId id) = 0;

  // schedule_at(now() + delay, callback).
  TimerId schedule_after(Duration delay, std::function<void()> callback) {
    return schedule_at(now() + delay, std::move(callback));
  }
};

namespace detail {

// Pending timers in firing order: by time, then by id (= scheduling order). Not thread-safe;
// the clocks guard it with their mutex.
class TimerQueue {
 public:
  TimerId add(TimePoint when, std::function<void()> callback);
  bool remove(TimerId id);
  bool empty() const { return by_time_.empty(); }
  std::size_t size() const { return by_time_.size(); }
  std::optional<TimePoint> next_due() const;
  // Removes and returns the first timer if it is due at or before `limit`.
  struct Due {
    TimePoint when;
    std::function<void()> callback;
  };
  std::optional<Due> pop_due(TimePoint limit);
  void clear();

 private:
  TimerId next_id_ = 1;
  std::map<std::pair<TimePoint, TimerId>, std::function<void()>> by_time_;
  std::unordered_map<TimerId, TimePoint> when_;
};

// One thread that fires a TimerQueue's timers as a clock's time reaches them. The clock's time
// is `origin_time + (steady_clock::now() - origin_steady) * speed` (ScaledClock), or the system
// clock itself when `use_system_clock` (RealClock).
class TimerThread {
 public:
  TimerThread(bool use_system_clock, TimePoint origin_time, double speed);
  ~TimerThread();  // discards pending timers; waits for a running callback to return
  TimerThread(const TimerThread&) = delete;
  TimerThread& operator=(const TimerThread&) = delete;

  TimePoint now() const;
  TimerId schedule_at(TimePoint when, std::function<void()> callback);
  bool cancel(TimerId id);
  std::size_t pending() const;

 private:
  void run();

  const bool use_system_clock_;
  const TimePoint origin_time_;
  const std::chrono::steady_clock::time_point origin_steady_;
  const double speed_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  TimerQueue queue_;
  bool stop_ = false;
  std::thread thread_;  // last: starts after every other member is ready
};

}  // namespace detail

// Wall-clock time from std::chrono::system_clock; timers fire on one internal thread, in time
// order, stopped (pending timers discarded) by the destructor. Do not destroy a RealClock from
// one of its own callbacks.
class RealClock final : public Clock {
 public:
  RealClock();
  TimePoint now() const override;
  TimerId schedule_at(TimePoint when, std::function<void()> callback) override;
  bool cancel(TimerId id) override;
  std::size_t pending() const;

 private:
  detail::TimerThread timers_;
};

// Real time sped up by `speed` (> 0) from `start`: now() = start + elapsed_real * speed, on the
// monotonic steady_clock, so the scaled time never jumps with the wall clock. For
// `lvmagp sim --speed X`. Timers as in RealClock.
class ScaledClock final : public Clock {
 public:
  ScaledClock(TimePoint start, double speed);
  TimePoint now() const override;
  TimerId schedule_at(TimePoint when, std::function<void()> callback) override;
  bool cancel(TimerId id) override;
  std::size_t pending() const;
  double speed() const { return speed_; }

 private:
  double speed_;
  detail::TimerThread timers_;
};

// Deterministic discrete-event time. now() starts at `start` and moves only forward, and only
// when the owner advances it (advance_to, advance_by, step); timers fire inside those calls, on
// the calling thread, in time order with ties in scheduling order, and now() equals each
// timer's time while it runs (a timer scheduled in the past runs at the current now()).
// Callbacks may schedule and cancel timers, also at the current time: those fire within the
// same advance. One thread drives the clock; calling advance_to/advance_by/step from inside a
// callback is a caller bug (asserted). schedule_at/cancel/now are safe from any thread.
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(TimePoint start);

  TimePoint now() const override;
  TimerId schedule_at(TimePoint when, std::function<void()> callback) override;
  bool cancel(TimerId id) override;

  // Fires every timer due at or before `target`, then sets now() to `target` (if later than
  // now). Returns the number of timers fired. A target before now() only fires past-due timers.
  std::size_t advance_to(TimePoint target);
  // advance_to(now() + delta); delta >= 0.
  std::size_t advance_by(Duration delta);
  // Jumps to the earliest pending timer (if it is in the future) and fires it alone. False, and
  // nothing changes, when no timer is pending.
  bool step();
  // The time of the earliest pending timer, if any.
  std::optional<TimePoint> next_due() const;
  // Number of pending timers.
  std::size_t pending() const;

 private:
  // Fires the first timer due at or before `limit`; false if there is none.
  bool fire_one(TimePoint limit);

  mutable std::mutex mutex_;
  TimePoint now_;
  detail::TimerQueue queue_;
  bool firing_ = false;  // inside advance_to/step (re-entrant advance is a caller bug)
};

}  // namespace lvmagp::core
