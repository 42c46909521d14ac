// The Executor: discrete-event runs on a VirtualClock, sleeps and events on the injected clock,
// cancellation that removes the clock timer, and real-time runs with a fast ScaledClock.
#include "actor/executor.hpp"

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
