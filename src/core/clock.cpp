#include "core/clock.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

namespace lvmagp::core {

namespace detail {

// ---------------------------------------------------------------------------------------------
// TimerQueue

TimerId TimerQueue::add(TimePoint when, std::function<void()> callback) {
  const TimerId id = next_id_++;
  by_time_.emplace(std::pair{when, id}, std::move(callback));
  when_.emplace(id, when);
  return id;
}

bool TimerQueue::remove(TimerId id) {
  auto it = when_.find(id);
  if (it == when_.end()) return false;
  by_time_.erase(std::pair{it->second, id});
  when_.erase(it);
  return true;
}

std::optional<TimePoint> TimerQueue::next_due() const {
  if (by_time_.empty()) return std::nullopt;
  return by_time_.begin()->first.first;
}

std::optional<TimerQueue::Due> TimerQueue::pop_due(TimePoint limit) {
  if (by_time_.empty() || by_time_.begin()->first.first > limit) return std::nullopt;
  auto node = by_time_.extract(by_time_.begin());
  when_.erase(node.key().second);
  return Due{node.key().first, std::move(node.mapped())};
}

void TimerQueue::clear() {
  by_time_.clear();
  when_.clear();
}

// ---------------------------------------------------------------------------------------------
// TimerThread

namespace {

// Longest single wait: after a wall-clock step (RealClock) a timer is late by at most this.
constexpr auto kMaxWait = std::chrono::seconds(1);

}  // namespace

TimerThread::TimerThread(bool use_system_clock, TimePoint origin_time, double speed)
    : use_system_clock_(use_system_clock),
      origin_time_(origin_time),
      origin_steady_(std::chrono::steady_clock::now()),
      speed_(speed),
      thread_([this] { run(); }) {}

TimerThread::~TimerThread() {
  // Joining from a callback would wait for itself.
  assert(std::this_thread::get_id() != thread_.get_id());
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
    queue_.clear();
  }
  wake_.notify_all();
  thread_.join();
}

TimePoint TimerThread::now() const {
  if (use_system_clock_) {
    return std::chrono::time_point_cast<Duration>(std::chrono::system_clock::now());
  }
  const auto elapsed =
      std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - origin_steady_);
  return origin_time_ + std::chrono::duration_cast<Duration>(elapsed * speed_);
}

TimerId TimerThread::schedule_at(TimePoint when, std::function<void()> callback) {
  TimerId id = 0;
  bool earliest = false;
  {
    std::lock_guard lock(mutex_);
    id = queue_.add(when, std::move(callback));
    earliest = queue_.next_due() == when;
  }
  // Only a new earliest timer shortens the thread's wait.
  if (earliest) wake_.notify_all();
  return id;
}

bool TimerThread::cancel(TimerId id) {
  std::lock_guard lock(mutex_);
  return queue_.remove(id);
}

std::size_t TimerThread::pending() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

void TimerThread::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    if (auto due = queue_.pop_due(now())) {
      lock.unlock();
      due->callback();
      lock.lock();
      continue;
    }
    if (auto next = queue_.next_due()) {
      // Clock time to real time: divide by the speed.
      const auto ahead = std::chrono::duration<double, std::nano>(*next - now()) / speed_;
      const auto wait = std::min<std::chrono::duration<double, std::nano>>(ahead, kMaxWait);
      wake_.wait_for(lock, std::chrono::duration_cast<std::chrono::nanoseconds>(wait) +
                               std::chrono::nanoseconds(1));
    } else {
      wake_.wait(lock);
    }
  }
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// RealClock and ScaledClock

RealClock::RealClock() : timers_(true, TimePoint{}, 1.0) {}
TimePoint RealClock::now() const {
  return timers_.now();
}
TimerId RealClock::schedule_at(TimePoint when, std::function<void()> callback) {
  return timers_.schedule_at(when, std::move(callback));
}
bool RealClock::cancel(TimerId id) {
  return timers_.cancel(id);
}
std::size_t RealClock::pending() const {
  return timers_.pending();
}

namespace {
double checked_speed(double speed) {
  // A zero, negative or non-finite speed is a caller bug (the CLI validates --speed).
  assert(std::isfinite(speed) && speed > 0);
  return speed;
}
}  // namespace

ScaledClock::ScaledClock(TimePoint start, double speed)
    : speed_(checked_speed(speed)), timers_(false, start, speed_) {}
TimePoint ScaledClock::now() const {
  return timers_.now();
}
TimerId ScaledClock::schedule_at(TimePoint when, std::function<void()> callback) {
  return timers_.schedule_at(when, std::move(callback));
}
bool ScaledClock::cancel(TimerId id) {
  return timers_.cancel(id);
}
std::size_t ScaledClock::pending() const {
  return timers_.pending();
}

// ---------------------------------------------------------------------------------------------
// VirtualClock

VirtualClock::VirtualClock(TimePoint start) : now_(start) {}

TimePoint VirtualClock::now() const {
  std::lock_guard lock(mutex_);
  return now_;
}

TimerId VirtualClock::schedule_at(TimePoint when, std::function<void()> callback) {
  std::lock_guard lock(mutex_);
  // A time in the past is due at once; it fires at the current now(), never earlier.
  return queue_.add(std::max(when, now_), std::move(callback));
}

bool VirtualClock::cancel(TimerId id) {
  std::lock_guard lock(mutex_);
  return queue_.remove(id);
}

bool VirtualClock::fire_one(TimePoint limit) {
  std::unique_lock lock(mutex_);
  auto due = queue_.pop_due(limit);
  if (!due) return false;
  now_ = std::max(now_, due->when);
  lock.unlock();
  due->callback();
  return true;
}

std::size_t VirtualClock::advance_to(TimePoint target) {
  {
    std::lock_guard lock(mutex_);
    assert(!firing_ && "VirtualClock advanced from inside a callback or from two threads");
    firing_ = true;
    // Time never goes back: a target in the past still fires what is due now.
    target = std::max(target, now_);
  }
  std::size_t fired = 0;
  while (fire_one(target)) ++fired;
  std::lock_guard lock(mutex_);
  now_ = std::max(now_, target);
  firing_ = false;
  return fired;
}

std::size_t VirtualClock::advance_by(Duration delta) {
  assert(delta >= Duration::zero());
  return advance_to(now() + delta);
}

bool VirtualClock::step() {
  {
    std::lock_guard lock(mutex_);
    assert(!firing_ && "VirtualClock stepped from inside a callback or from two threads");
    if (queue_.empty()) return false;
    firing_ = true;
  }
  // Another thread may cancel the timer between the check and the pop; then the next pending
  // timer fires instead, or none.
  const bool fired = fire_one(TimePoint::max());
  std::lock_guard lock(mutex_);
  firing_ = false;
  return fired;
}

std::optional<TimePoint> VirtualClock::next_due() const {
  std::lock_guard lock(mutex_);
  return queue_.next_due();
}

std::size_t VirtualClock::pending() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

}  // namespace lvmagp::core
