#include "core/clock.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace lvmagp::core {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// Any start will do; 2024-01-01T00:00:00Z.
constexpr TimePoint kStart{std::chrono::sys_days{std::chrono::year{2024} / 1 / 1}};

// A record of which timer ran and what now() said while it ran.
struct Fired {
  std::string name;
  TimePoint at;
  bool operator==(const Fired&) const = default;
};

TEST(VirtualClock, StartsAtItsStartAndStandsStill) {
  VirtualClock clock(kStart);
  EXPECT_EQ(clock.now(), kStart);
  EXPECT_EQ(clock.now(), kStart);
  EXPECT_EQ(clock.pending(), 0u);
  EXPECT_FALSE(clock.next_due().has_value());
  EXPECT_FALSE(clock.step());
  EXPECT_EQ(clock.now(), kStart);
}

TEST(VirtualClock, FiresInTimeOrderAtTheirOwnTimes) {
  VirtualClock clock(kStart);
  std::vector<Fired> fired;
  // Scheduled out of order on purpose.
  for (auto [name, delay] :
       {std::pair{"c", seconds(30)}, std::pair{"a", seconds(10)}, std::pair{"b", seconds(20)}}) {
    clock.schedule_at(kStart + delay, [&, name = std::string(name)] {
      fired.push_back({name, clock.now()});
    });
  }
  EXPECT_EQ(clock.pending(), 3u);
  EXPECT_EQ(clock.next_due(), kStart + seconds(10));

  // Up to 25 s: a and b, each seeing now() at its own time; then now() is the target.
  EXPECT_EQ(clock.advance_to(kStart + seconds(25)), 2u);
  EXPECT_EQ(fired, (std::vector<Fired>{{"a", kStart + seconds(10)}, {"b", kStart + seconds(20)}}));
  EXPECT_EQ(clock.now(), kStart + seconds(25));
  EXPECT_EQ(clock.pending(), 1u);

  // A timer due exactly at the target fires.
  EXPECT_EQ(clock.advance_by(seconds(5)), 1u);
  EXPECT_EQ(fired.back(), (Fired{"c", kStart + seconds(30)}));
  EXPECT_EQ(clock.now(), kStart + seconds(30));
}

TEST(VirtualClock, TiesFireInSchedulingOrder) {
  VirtualClock clock(kStart);
  std::vector<std::string> order;
  const TimePoint t = kStart + milliseconds(500);
  for (const char* name : {"first", "second", "third", "fourth"}) {
    clock.schedule_at(t, [&order, name] { order.emplace_back(name); });
  }
  EXPECT_EQ(clock.advance_to(t), 4u);
  EXPECT_EQ(order, (std::vector<std::string>{"first", "second", "third", "fourth"}));
}

TEST(VirtualClock, StepJumpsToTheNextTimerOnly) {
  VirtualClock clock(kStart);
  int a = 0, b = 0;
  clock.schedule_at(kStart + seconds(100), [&] { ++b; });
  clock.schedule_at(kStart + seconds(40), [&] { ++a; });
  ASSERT_TRUE(clock.step());
  EXPECT_EQ(clock.now(), kStart + seconds(40));
  EXPECT_EQ(a, 1);
  EXPECT_EQ(b, 0);
  ASSERT_TRUE(clock.step());
  EXPECT_EQ(clock.now(), kStart + seconds(100));
  EXPECT_EQ(b, 1);
  EXPECT_FALSE(clock.step());
  EXPECT_EQ(clock.now(), kStart + seconds(100));
}

TEST(VirtualClock, CallbacksScheduleReentrantlyIncludingAtTheCurrentTime) {
  VirtualClock clock(kStart);
  std::vector<Fired> fired;
  const TimePoint t1 = kStart + seconds(1);
  // "tick" at t1 schedules "now" at the current time (t1), "later" at t1 + 2 s and
  // "beyond" past the advance target; another timer "peer" already waits at t1.
  clock.schedule_at(t1, [&] {
    fired.push_back({"tick", clock.now()});
    clock.schedule_at(clock.now(), [&] { fired.push_back({"now", clock.now()}); });
    clock.schedule_after(seconds(2), [&] { fired.push_back({"later", clock.now()}); });
    clock.schedule_after(seconds(60), [&] { fired.push_back({"beyond", clock.now()}); });
  });
  clock.schedule_at(t1, [&] { fired.push_back({"peer", clock.now()}); });

  EXPECT_EQ(clock.advance_to(kStart + seconds(10)), 4u);
  // "now" ties with "peer" at t1 but was scheduled after it, so it runs after it.
  EXPECT_EQ(fired, (std::vector<Fired>{
                       {"tick", t1}, {"peer", t1}, {"now", t1}, {"later", t1 + seconds(2)}}));
  EXPECT_EQ(clock.pending(), 1u);
  EXPECT_EQ(clock.next_due(), t1 + seconds(60));
}

TEST(VirtualClock, PeriodicTimerRescheduledFromItsCallback) {
  VirtualClock clock(kStart);
  std::vector<TimePoint> ticks;
  std::function<void()> tick = [&] {
    ticks.push_back(clock.now());
    clock.schedule_after(seconds(2), tick);
  };
  clock.schedule_after(seconds(2), tick);
  EXPECT_EQ(clock.advance_by(seconds(7)), 3u);  // at 2, 4, 6 s
  ASSERT_EQ(ticks.size(), 3u);
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    EXPECT_EQ(ticks[i], kStart + seconds(2 * static_cast<int>(i + 1)));
  }
  EXPECT_EQ(clock.now(), kStart + seconds(7));
}

TEST(VirtualClock, CancelRemovesOnlyPendingTimers) {
  VirtualClock clock(kStart);
  std::vector<std::string> fired;
  const TimerId a = clock.schedule_after(seconds(1), [&] { fired.emplace_back("a"); });
  const TimerId b = clock.schedule_after(seconds(2), [&] { fired.emplace_back("b"); });
  EXPECT_NE(a, b);
  EXPECT_NE(a, TimerId{0});
  EXPECT_TRUE(clock.cancel(b));
  EXPECT_FALSE(clock.cancel(b));     // already cancelled
  EXPECT_FALSE(clock.cancel(9999));  // never scheduled
  EXPECT_EQ(clock.pending(), 1u);
  clock.advance_by(seconds(5));
  EXPECT_EQ(fired, std::vector<std::string>{"a"});
  EXPECT_FALSE(clock.cancel(a));  // already ran
}

TEST(VirtualClock, CallbackCancelsALaterTimerInTheSameAdvance) {
  VirtualClock clock(kStart);
  std::vector<std::string> fired;
  TimerId victim = 0;
  clock.schedule_after(seconds(1), [&] {
    fired.emplace_back("killer");
    EXPECT_TRUE(clock.cancel(victim));
  });
  victim = clock.schedule_after(seconds(2), [&] { fired.emplace_back("victim"); });
  EXPECT_EQ(clock.advance_by(seconds(3)), 1u);
  EXPECT_EQ(fired, std::vector<std::string>{"killer"});
  EXPECT_EQ(clock.pending(), 0u);
}

TEST(VirtualClock, PastTimesFireAtTheCurrentTimeAndTimeNeverGoesBack) {
  VirtualClock clock(kStart + seconds(100));
  TimePoint seen{};
  clock.schedule_at(kStart, [&] { seen = clock.now(); });  // 100 s in the past
  EXPECT_EQ(clock.next_due(), kStart + seconds(100));
  // A target before now() fires past-due timers but leaves now() where it is.
  EXPECT_EQ(clock.advance_to(kStart), 1u);
  EXPECT_EQ(seen, kStart + seconds(100));
  EXPECT_EQ(clock.now(), kStart + seconds(100));
}

TEST(VirtualClock, ScheduleFromAnotherThreadIsSeen) {
  VirtualClock clock(kStart);
  int fired = 0;
  std::thread other([&] { clock.schedule_after(seconds(1), [&] { ++fired; }); });
  other.join();
  EXPECT_EQ(clock.pending(), 1u);
  EXPECT_TRUE(clock.step());
  EXPECT_EQ(fired, 1);
}

// RealClock: only that a timer fires, after its due time, on another thread. No timing
// precision is asserted; the 30 s bound only stops a broken clock from hanging the suite.
TEST(RealClock, FiresAShortTimerOnItsThread) {
  RealClock clock;
  std::promise<std::pair<TimePoint, std::thread::id>> fired;
  auto result = fired.get_future();
  const TimePoint due = clock.now() + milliseconds(20);
  clock.schedule_at(due, [&] { fired.set_value({clock.now(), std::this_thread::get_id()}); });
  ASSERT_EQ(result.wait_for(seconds(30)), std::future_status::ready);
  const auto [at, thread] = result.get();
  EXPECT_GE(at, due);
  EXPECT_NE(thread, std::this_thread::get_id());
}

TEST(RealClock, FiresInTimeOrderAndCancels) {
  RealClock clock;
  std::mutex mutex;
  std::vector<int> order;
  std::promise<void> done;
  const TimePoint base = clock.now();
  // Scheduled in reverse; the last to fire (30 ms) signals completion.
  clock.schedule_at(base + milliseconds(30), [&] {
    std::lock_guard lock(mutex);
    order.push_back(3);
    done.set_value();
  });
  const TimerId cancelled = clock.schedule_at(base + milliseconds(20), [&] {
    std::lock_guard lock(mutex);
    order.push_back(2);
  });
  clock.schedule_at(base + milliseconds(10), [&] {
    std::lock_guard lock(mutex);
    order.push_back(1);
  });
  EXPECT_TRUE(clock.cancel(cancelled));
  ASSERT_EQ(done.get_future().wait_for(seconds(30)), std::future_status::ready);
  std::lock_guard lock(mutex);
  EXPECT_EQ(order, (std::vector<int>{1, 3}));
}

TEST(RealClock, DestructorDiscardsPendingTimers) {
  bool fired = false;
  {
    RealClock clock;
    clock.schedule_after(std::chrono::hours(1), [&] { fired = true; });
    EXPECT_EQ(clock.pending(), 1u);
  }  // must return promptly, not after an hour
  EXPECT_FALSE(fired);
}

// Many threads schedule and cancel while the timer thread fires: every timer that was not
// cancelled runs exactly once (checked by count), none that was cancelled runs.
TEST(RealClock, ConcurrentScheduleAndCancel) {
  RealClock clock;
  constexpr int kThreads = 4, kPerThread = 200;
  std::mutex mutex;
  std::condition_variable all_done;
  int fired = 0, cancelled = 0, cancelled_fired = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < kPerThread; ++i) {
        // Odd timers are cancelled right away; they are due far enough ahead (1 s) that the
        // cancel always wins, so each cancel must succeed.
        const bool to_cancel = i % 2 == 1;
        const auto delay = to_cancel ? seconds(1) : std::chrono::microseconds(100 * (i % 7));
        const TimerId id = clock.schedule_after(delay, [&, to_cancel] {
          std::lock_guard lock(mutex);
          ++fired;
          if (to_cancel) ++cancelled_fired;
          all_done.notify_all();
        });
        if (to_cancel) {
          const bool ok = clock.cancel(id);
          std::lock_guard lock(mutex);
          cancelled += ok ? 1 : 0;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  std::unique_lock lock(mutex);
  EXPECT_EQ(cancelled, kThreads * kPerThread / 2);
  const int want = kThreads * kPerThread - cancelled;
  ASSERT_TRUE(all_done.wait_for(lock, seconds(30), [&] { return fired >= want; }));
  EXPECT_EQ(fired, want);
  EXPECT_EQ(cancelled_fired, 0);
}

TEST(RealClock, CallbackCancellingItselfGetsFalse) {
  RealClock clock;
  std::promise<bool> result;
  TimerId self = 0;
  std::mutex mutex;
  {
    std::lock_guard lock(mutex);  // self is set before the callback may read it
    self = clock.schedule_after(milliseconds(1), [&] {
      std::lock_guard inner(mutex);
      result.set_value(clock.cancel(self));
    });
  }
  auto f = result.get_future();
  ASSERT_EQ(f.wait_for(seconds(30)), std::future_status::ready);
  EXPECT_FALSE(f.get());  // already running: not pending any more
}

// ScaledClock: at speed 1000 a 5 s (clock time) timer fires after ~5 ms of real time. Only
// the ordering is asserted: it fires, and the scaled now() has passed its due time.
TEST(ScaledClock, RunsFasterThanRealTime) {
  ScaledClock clock(kStart, 1000.0);
  EXPECT_EQ(clock.speed(), 1000.0);
  EXPECT_GE(clock.now(), kStart);
  std::promise<TimePoint> fired;
  auto result = fired.get_future();
  clock.schedule_at(kStart + seconds(5), [&] { fired.set_value(clock.now()); });
  ASSERT_EQ(result.wait_for(seconds(30)), std::future_status::ready);
  EXPECT_GE(result.get(), kStart + seconds(5));
}

}  // namespace
}  // namespace lvmagp::core
