// The Executor: discrete-event runs on a VirtualClock, sleeps and events on the injected clock,
// cancellation that removes the clock timer, and real-time runs with a fast ScaledClock.
#include "actor/executor.hpp"

#include "actor/deadline.hpp"

#include <gtest/gtest.h>

#include <thread>

#include <asio/bind_cancellation_slot.hpp>
#include <asio/cancellation_signal.hpp>
#include <asio/co_spawn.hpp>
#include <asio/detached.hpp>

#include "runtime_fixture.hpp"

namespace lvmagp::actor {
namespace {

using namespace std::chrono_literals;
using testing::kT0;

TEST(Executor, SleepsWakeInClockOrderAtTheirVirtualTimes) {
  core::VirtualClock clock(kT0);
  Executor ex(clock);
  std::vector<std::pair<int, double>> woke;
  for (int s : {5, 1, 3}) {
    asio::co_spawn(
        ex.io(),
        [&, s]() -> asio::awaitable<void> {
          core::Status st = co_await sleep_for(ex, std::chrono::seconds(s));
          EXPECT_TRUE(st);
          woke.emplace_back(s, std::chrono::duration<double>(clock.now() - kT0).count());
        },
        asio::detached);
  }
  ex.run_virtual(clock);
  EXPECT_EQ(woke, (std::vector<std::pair<int, double>>{{1, 1.0}, {3, 3.0}, {5, 5.0}}));
  EXPECT_EQ(clock.pending(), 0u);
}

TEST(Executor, RunVirtualStopsAtTheLimitAndResumes) {
  core::VirtualClock clock(kT0);
  Executor ex(clock);
  bool woke = false;
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        co_await sleep_for(ex, 10s);
        woke = true;
      },
      asio::detached);
  ex.run_virtual(clock, kT0 + 4s);
  EXPECT_FALSE(woke);
  EXPECT_EQ(clock.now(), kT0 + 4s);
  ex.run_virtual(clock);
  EXPECT_TRUE(woke);
  EXPECT_EQ(clock.now(), kT0 + 10s);
}

TEST(Executor, EventSetBeforeOrDuringWaitAndDeadline) {
  core::VirtualClock clock(kT0);
  Executor ex(clock);
  Event early, late, never;
  early.set();
  std::vector<std::string> out;
  auto waiter = [&](Event& e, std::string tag) -> asio::awaitable<void> {
    core::Status s = co_await e.wait(ex, kT0 + 5s);
    out.push_back(tag + (s ? " ok" : " " + std::string(core::to_string(s.error().code))) + " " +
                  std::to_string(
                      std::chrono::duration_cast<std::chrono::seconds>(clock.now() - kT0).count()));
  };
  asio::co_spawn(ex.io(), waiter(early, "early"), asio::detached);
  asio::co_spawn(ex.io(), waiter(late, "late"), asio::detached);
  asio::co_spawn(ex.io(), waiter(never, "never"), asio::detached);
  clock.schedule_at(kT0 + 2s, [&] { ex.post([&] { late.set(); }); });
  ex.run_virtual(clock);
  EXPECT_EQ(out, (std::vector<std::string>{"early ok 0", "late ok 2", "never timeout 5"}));
}

// An operation that takes `s` seconds of the clock (or is cancelled first), then answers 42.
asio::awaitable<core::Result<int>> takes(Executor& ex, double s, bool* cancelled) {
  core::Status st = co_await sleep_for(ex, seconds(s));
  if (!st) {
    *cancelled = true;
    co_return tl::unexpected(st.error());
  }
  co_return 42;
}

TEST(Executor, WithDeadlineAnswersInTimeOrTimesOutAndCancelsTheLateOne) {
  core::VirtualClock clock(kT0);
  Executor ex(clock);
  bool quick_cancelled = false, slow_cancelled = false;
  std::optional<core::Result<int>> quick, slow;
  double slow_at = -1.0;
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        quick = co_await with_deadline(ex, takes(ex, 2.0, &quick_cancelled), kT0 + 5s, "quick");
        slow = co_await with_deadline(ex, takes(ex, 60.0, &slow_cancelled), clock.now() + 5s,
                                      "camera sci.east");
        slow_at = std::chrono::duration<double>(clock.now() - kT0).count();
      },
      asio::detached);
  ex.run_virtual(clock);
  ASSERT_TRUE(quick && *quick);
  EXPECT_EQ(**quick, 42);
  EXPECT_FALSE(quick_cancelled);
  ASSERT_TRUE(slow);
  ASSERT_FALSE(*slow);
  EXPECT_EQ(slow->error().code, core::ErrorCode::kTimeout);
  EXPECT_EQ(slow->error().message, "camera sci.east did not answer within 5 s");
  EXPECT_DOUBLE_EQ(slow_at, 7.0);  // 2 s, then the 5 s deadline, not the 60 s operation
  EXPECT_TRUE(slow_cancelled);     // the late operation was told to stop
  EXPECT_EQ(clock.pending(), 0u);
}

TEST(Executor, CancellationEndsASleepAndRemovesItsClockTimer) {
  core::VirtualClock clock(kT0);
  Executor ex(clock);
  asio::cancellation_signal signal;
  std::optional<core::Status> result;
  asio::co_spawn(
      ex.io(), [&]() -> asio::awaitable<void> { result = co_await sleep_for(ex, 3600s); },
      asio::bind_cancellation_slot(signal.slot(), asio::detached));
  ex.poll();
  EXPECT_EQ(clock.pending(), 1u);
  signal.emit(asio::cancellation_type::terminal);
  ex.poll();
  ASSERT_TRUE(result.has_value());
  ASSERT_FALSE(*result);
  EXPECT_EQ(result->error().code, core::ErrorCode::kCancelled);
  EXPECT_EQ(clock.pending(), 0u);
  EXPECT_EQ(clock.now(), kT0);
}

TEST(Executor, RealTimeRunWithAScaledClockAndPostsFromOtherThreads) {
  // 1000x: a 2 s sleep takes ~2 ms of wall time; nothing is timed, only the order is checked.
  core::ScaledClock clock(kT0, 1000.0);
  Executor ex(clock);
  std::vector<int> order;
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        co_await sleep_for(ex, 2s);
        order.push_back(2);
        ex.stop();
      },
      asio::detached);
  std::thread poster([&] { ex.post([&] { order.push_back(1); }); });
  poster.join();
  ex.run();
  EXPECT_EQ(order, (std::vector<int>{1, 2}));
  EXPECT_GE(clock.now(), kT0 + 2s);
}

TEST(Executor, PostAfterDestructionIsDroppedAndSecondsClamps) {
  core::VirtualClock clock(kT0);
  std::shared_ptr<detail::PostGuard> guard;
  {
    Executor ex(clock);
    guard = ex.guard();
    EXPECT_TRUE(guard->post([] {}));
  }
  EXPECT_FALSE(guard->post([] {}));
  EXPECT_EQ(seconds(-1), core::Duration::zero());
  EXPECT_EQ(seconds(std::nan("")), core::Duration::zero());
  EXPECT_EQ(seconds(1.5), std::chrono::milliseconds(1500));
}

}  // namespace
}  // namespace lvmagp::actor
