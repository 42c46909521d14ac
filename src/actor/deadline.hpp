// actor/deadline.hpp: a device call bounded by a clock deadline, for the callers that must not
// hang with the device (a camera that stops answering, a K-mirror stuck mid-move).
#pragma once

#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <optional>
#include <string>

#include <asio/awaitable.hpp>
#include <asio/bind_cancellation_slot.hpp>
#include <asio/cancellation_signal.hpp>
#include <asio/co_spawn.hpp>

#include "actor/executor.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

// Runs `op` (a coroutine returning core::Result<T>) and waits for it until the clock reads
// `deadline`: its result, or kTimeout "WHAT did not answer within S s" (S counted from the call)
// once the deadline passes, when `op` is sent terminal cancellation and left to end on its own
// (a device that hangs is not waited for; its late result is dropped). A cancellation of the
// caller is passed on to `op` the same way (kCancelled). Executor thread only.
template <typename T>
asio::awaitable<core::Result<T>> with_deadline(Executor& executor,
                                               asio::awaitable<core::Result<T>> op,
                                               core::TimePoint deadline, std::string what) {
  struct Shared {
    std::optional<core::Result<T>> result;
    Event done;
  };
  auto shared = std::make_shared<Shared>();
  auto signal = std::make_shared<asio::cancellation_signal>();
  const core::TimePoint t0 = executor.now();
  asio::co_spawn(executor.get_executor(), std::move(op),
                 asio::bind_cancellation_slot(
                     signal->slot(), [shared, signal](std::exception_ptr e, core::Result<T> r) {
                       shared->result = e ? core::Result<T>(tl::unexpected(core::Error{
                                                core::ErrorCode::kInternal, "the operation threw"}))
                                          : std::move(r);
                       shared->done.set();
                     }));
  auto w = shared->done.wait(executor, deadline);
  core::Status st = co_await std::move(w);
  if (st) co_return std::move(*shared->result);
  signal->emit(asio::cancellation_type::terminal);
  if (st.error().code == core::ErrorCode::kTimeout)
    co_return tl::unexpected(core::Error{
        core::ErrorCode::kTimeout, what + " did not answer within " +
                                       std::to_string(static_cast<long long>(std::llround(
                                           std::chrono::duration<double>(deadline - t0).count()))) +
                                       " s"});
  co_return tl::unexpected(st.error());
}

}  // namespace lvmagp::actor
