// devices/async.hpp: the one coroutine type every device method returns.
//
// Device calls are asio coroutines run on an actor::Executor (so every wait goes through the
// injected core::Clock). They report failure as core::Error in the result, never by throwing;
// a cancelled call (the awaiting coroutine's cancellation slot) ends with kCancelled and leaves
// the device in a defined state (a motion may continue; status() says where it is).
#pragma once

#include <asio/awaitable.hpp>

#include "core/result.hpp"

namespace lvmagp::devices {

template <typename T>
using Async = asio::awaitable<core::Result<T>>;
using AsyncStatus = asio::awaitable<core::Status>;

}  // namespace lvmagp::devices
