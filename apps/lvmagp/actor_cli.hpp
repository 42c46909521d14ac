// apps/lvmagp/actor_cli.hpp: what `lvmagp send`, `lvmagp shell` and `lvmagp actor` share: the
// broker URL rule, connecting with a time limit, and printing replies.
#pragma once

#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <memory>
#include <mutex>
#include <ostream>
#include <string>

#include <asio/co_spawn.hpp>
#include <asio/signal_set.hpp>

#include "actor/amqp_transport.hpp"
#include "actor/client.hpp"
#include "actor/codec.hpp"
#include "actor/executor.hpp"
#include "actor/message.hpp"
#include "core/clock.hpp"

namespace lvmagp::app::actor_cli {

inline constexpr int kExitCannotConnect = 4;

// --amqp, else LVMAGP_AMQP_URL; empty when neither is given.
inline std::string broker_url(const std::string& option) {
  if (!option.empty()) return option;
  const char* env = std::getenv("LVMAGP_AMQP_URL");
  return env != nullptr ? std::string(env) : std::string();
}

inline std::string no_broker_message(const std::string& command) {
  return "lvmagp " + command +
         ": no broker given: pass --amqp amqp://user:password@host:port/vhost or set "
         "LVMAGP_AMQP_URL (without a broker there is nobody to talk to)";
}

// Creates the transport and waits up to `timeout_s` for its first connection. nullptr and
// `error` set when the URL is bad or the broker cannot be reached.
inline std::unique_ptr<actor::AmqpTransport> connect(core::Clock& clock, const std::string& url,
                                                     const std::string& name, double timeout_s,
                                                     std::string* error) {
  struct Wait {
    std::mutex m;
    std::condition_variable cv;
    bool decided = false;
    bool connected = false;
    std::string reason;
  };
  auto wait = std::make_shared<Wait>();
  actor::AmqpOptions o;
  o.clock = &clock;
  o.url = url;
  o.connection_name = name;
  o.connect_timeout_s = timeout_s;
  o.on_state = [wait](actor::ConnectionState s, const std::string& reason) {
    std::lock_guard lock(wait->m);
    if (wait->decided) return;
    if (s == actor::ConnectionState::kConnected) {
      wait->decided = wait->connected = true;
    } else if (s == actor::ConnectionState::kDisconnected || s == actor::ConnectionState::kClosed) {
      wait->decided = true;
      wait->reason = reason;
    }
    wait->cv.notify_all();
  };
  auto t = actor::AmqpTransport::create(o);
  if (!t) {
    *error = t.error().message;
    return nullptr;
  }
  std::unique_lock lock(wait->m);
  wait->cv.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return wait->decided; });
  if (!wait->connected) {
    *error = "cannot connect to " + (*t)->url().redacted() + ": " +
             (wait->reason.empty() ? "no answer in time" : wait->reason);
    return nullptr;
  }
  return std::move(*t);
}

// The transport of `lvmagp <command>`: the URL from --amqp (`amqp_option`) or LVMAGP_AMQP_URL,
// connected as `name` within `timeout_s`. nullptr after writing "lvmagp <command>: <why>" to
// `err` (exit with kExitCannotConnect then).
inline std::unique_ptr<actor::AmqpTransport> open_transport(core::Clock& clock,
                                                            const std::string& amqp_option,
                                                            const std::string& command,
                                                            const std::string& name,
                                                            double timeout_s, std::ostream& err) {
  const std::string url = broker_url(amqp_option);
  if (url.empty()) {
    err << no_broker_message(command) << "\n";
    return nullptr;
  }
  std::string error;
  auto transport = connect(clock, url, name, timeout_s, &error);
  if (!transport) err << "lvmagp " << command << ": " << error << "\n";
  return transport;
}

// A client named `name` without keyword models (a CLI only prints replies). nullptr after
// writing "lvmagp <command>: <why>" to `err`.
inline std::unique_ptr<actor::Client> make_client(actor::Transport& transport, actor::Executor& ex,
                                                  const std::string& name,
                                                  const std::string& command, std::ostream& err) {
  actor::ClientOptions co;
  co.name = name;
  co.track_models = false;
  auto client = actor::Client::create(co, transport, ex);
  if (!client) {
    err << "lvmagp " << command << ": " << client.error().message << "\n";
    return nullptr;
  }
  return std::move(*client);
}

inline bool is_terminal_stream(const std::ostream& out) {
  return &out == &std::cout && isatty(STDOUT_FILENO) == 1;
}

// One line per reply: "sender code keywords" (coloured when `colour`), or a JSON object.
inline void print_reply(std::ostream& out, const actor::Reply& r, bool json, bool colour) {
  if (json) {
    actor::Json j = actor::Json::object();
    j["code"] = std::string(1, actor::to_char(r.code));
    j["sender"] = r.sender;
    j["command_id"] = r.command_id ? actor::Json(*r.command_id) : actor::Json(nullptr);
    j["internal"] = r.internal;
    j["keywords"] = r.keywords;
    out << actor::dump_json(j) << "\n" << std::flush;
    return;
  }
  const char* on = "";
  if (colour) {
    switch (r.code) {
      case actor::MessageCode::kDone:
        on = "\033[32m";
        break;
      case actor::MessageCode::kFailed:
      case actor::MessageCode::kCritical:
      case actor::MessageCode::kError:
        on = "\033[31m";
        break;
      case actor::MessageCode::kWarning:
        on = "\033[33m";
        break;
      case actor::MessageCode::kDebug:
      case actor::MessageCode::kRunning:
        on = "\033[2m";
        break;
      default:
        break;
    }
  }
  out << on << r.sender << " " << actor::to_char(r.code) << " " << actor::dump_json(r.keywords)
      << (colour ? "\033[0m" : "") << "\n"
      << std::flush;
}

// SendOptions with a time limit that print every reply to `out` as it arrives.
inline actor::SendOptions printing_send_options(double time_limit_s, std::ostream& out, bool json,
                                                bool colour) {
  actor::SendOptions so;
  so.time_limit_s = time_limit_s;
  so.on_reply = [&out, json, colour](const actor::Reply& r) { print_reply(out, r, json, colour); };
  return so;
}

// What `lvmagp actor KIND` does once its actor is built: runs `start` (binding the actor) on `ex`,
// then `on_started`, then `ex` until SIGINT or SIGTERM. Returns the exit status: 0 after a signal,
// 1 when `start` fails with kBusy (that actor already runs on the broker), kExitCannotConnect
// for any other failure of `start`, after writing "lvmagp <command>: <why>" to `err`.
inline int serve_until_signal(actor::Executor& ex, const std::string& command,
                              std::function<asio::awaitable<core::Status>()> start,
                              std::function<void()> on_started, std::ostream& err) {
  int exit_code = 0;
  asio::signal_set signals(ex.io(), SIGINT, SIGTERM);
  signals.async_wait([&](const std::error_code& e, int) {
    if (!e) ex.stop();
  });
  asio::co_spawn(
      ex.io(),
      [&]() -> asio::awaitable<void> {
        core::Status st = co_await start();
        if (!st) {
          err << "lvmagp " << command << ": " << st.error().message << "\n";
          exit_code = st.error().code == core::ErrorCode::kBusy ? 1 : kExitCannotConnect;
          ex.stop();
          co_return;
        }
        on_started();
      },
      [](std::exception_ptr) {});
  ex.run();
  signals.cancel();
  return exit_code;
}

}  // namespace lvmagp::app::actor_cli
