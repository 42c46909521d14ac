// tests/support/run_on_thread.hpp: runs a coroutine on an Executor that another thread drives in
// real time (Executor::run() on a std::thread: the PWI4 and Aravis driver tests) and waits for
// its result from the test's thread. Test-only.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <exception>
#include <future>
#include <memory>

#include <asio/awaitable.hpp>
#include <asio/co_spawn.hpp>

#include "actor/executor.hpp"

namespace lvmagp::actor::testing {

// The result of `op`, started on `ex`'s thread; a test that waits longer than `limit` fails and
// aborts, since the coroutine may still refer to the caller's objects.
template <typename T>
T run_on_thread(Executor& ex, asio::awaitable<T> op, std::chrono::seconds limit) {
  auto promise = std::make_shared<std::promise<T>>();
  auto future = promise->get_future();
  auto holder = std::make_shared<asio::awaitable<T>>(std::move(op));
  ex.post([&ex, holder, promise] {
    asio::co_spawn(ex.io(), std::move(*holder),
                   [promise](std::exception_ptr, T v) { promise->set_value(std::move(v)); });
  });
  if (future.wait_for(limit) != std::future_status::ready) {
    ADD_FAILURE() << "no result within " << limit.count() << " s";
    std::abort();
  }
  return future.get();
}

}  // namespace lvmagp::actor::testing
