// devices/proxy_common.hpp: what the proxies share (internal to devices/): sending one command to
// an instrument actor and turning its outcome into a core::Result, and reading keyword values.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include <asio/awaitable.hpp>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "devices/proxy_devices.hpp"

namespace lvmagp::devices::detail {

struct ProxyLink {
  actor::Client& client;
  actor::Executor& ex;
  std::string actor;
  ProxyOptions options;
};

// Sends `command` to link.actor with a time limit; ok when the command finished with `:`.
// A failed command becomes an Error "<actor> <verb>: <the actor's error text>".
asio::awaitable<core::Result<actor::CommandResult>> send(ProxyLink& link, std::string command,
                                                         double time_limit_s);

// The value of `name` in the LAST reply carrying it (the final full status), or nullptr.
const actor::Json* last_keyword(const actor::CommandResult& r, std::string_view name);
// A number (int or float; NaN for the strings "NaN"/"Unknown"), or nullopt when not a number.
std::optional<double> as_number(const actor::Json* v);
// A bool (also 0/1 and "true"/"false"), or `fallback`.
bool as_bool(const actor::Json* v, bool fallback = false);
// A member of an object, or nullptr.
const actor::Json* member(const actor::Json* object, std::string_view key);

// Mount::wait_settled() for drivers that only see status: asks `status` every `poll_s` (on the
// executor's clock) until the mount is not slewing and both axes' rms error is below
// `axis_error_arcsec`; kTimeout after `timeout_s` (naming `who`), kInvalidArgument for bad
// arguments.
asio::awaitable<core::Status> poll_settled(actor::Executor& ex,
                                           std::function<Async<MountState>()> status,
                                           double axis_error_arcsec, double timeout_s,
                                           double poll_s, std::string who);

// The code an actor's error text suggests (see proxy_devices.hpp).
core::ErrorCode guess_code(std::string_view text);
// A number as a command-line token (shortest round trip, never locale-dependent).
std::string token(double v);

}  // namespace lvmagp::devices::detail
