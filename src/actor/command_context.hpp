// actor/command_context.hpp: what a command handler gets from the actor runtime (CLU's Command:
// command.py, base.py; reference/lvm-software.md §1.4).
//
// A CommandContext is one running command: its ids and parsed parameters, the reply helpers
// (info/warning/error/debug write `i w e d`; finish writes `:`, fail writes `f`; a command ends
// exactly once, later writes are logged and dropped, as CLU warns and drops them), the injected
// clock through the actor's Executor (sleep_for/sleep_until), and child commands to other actors
// through the actor's own client. A plain message becomes {"text": ...} ({"error": ...} for
// `e` and `f`). Every reply is validated against the actor's schema before it is sent (see
// actor/actor.hpp). Threads: use it only on the actor's executor thread, from the handler or
// coroutines it awaits; it lives until the handler returns. Nothing throws.
#pragma once

#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include <asio/awaitable.hpp>

#include "actor/client.hpp"
#include "actor/executor.hpp"
#include "actor/json.hpp"
#include "actor/message.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

class Actor;
class CommandContext;

namespace detail {
// What the runtime provides to a context (implemented by the Actor).
class CommandRuntime {
 public:
  virtual ~CommandRuntime() = default;
  // Sends one reply of `ctx` (after schema validation) and updates its status.
  virtual void emit(CommandContext& ctx, MessageCode code, Json keywords) = 0;
  virtual Executor& executor() = 0;
  virtual Client& client() = 0;
  virtual Actor& actor() = 0;
};
struct ContextAccess;
}  // namespace detail

class CommandContext {
 public:
  CommandContext(detail::CommandRuntime& runtime, Command command, std::vector<std::string> path,
                 Json params, bool internal_replies);
  CommandContext(const CommandContext&) = delete;
  CommandContext& operator=(const CommandContext&) = delete;

  const Command& command() const { return command_; }
  // The command's canonical path from the root ({"echo"}, {"dome", "open"}).
  const std::vector<std::string>& path() const { return path_; }
  // click's ctx.params: parameter name -> converted value (see actor/parser.hpp).
  const Json& params() const { return params_; }
  // params()[name], or `fallback` when absent or null.
  Json param(std::string_view name, Json fallback = nullptr) const;

  CommandStatus status() const { return status_; }
  bool done() const { return is_done(status_); }
  // Whether every reply of this command is marked internal (command flag or internal command).
  bool internal_replies() const { return internal_replies_; }
  // --stop was received for this command, or its time-out passed: the handler should return.
  bool cancel_requested() const { return cancel_requested_; }

  // `i w e d` with keywords (an object). A terminal code is routed to finish()/fail(); `>` is
  // sent by the runtime alone and is dropped here with a log line.
  void write(MessageCode code, Json keywords = Json::object());
  void info(std::string_view text) {
    write(MessageCode::kInfo, message_keywords(MessageCode::kInfo, text));
  }
  void info(Json keywords) { write(MessageCode::kInfo, std::move(keywords)); }
  void info(const char* text) { info(std::string_view(text)); }
  void info(const std::string& text) { info(std::string_view(text)); }
  void warning(std::string_view text) {
    write(MessageCode::kWarning, message_keywords(MessageCode::kWarning, text));
  }
  void warning(Json keywords) { write(MessageCode::kWarning, std::move(keywords)); }
  void warning(const char* text) { warning(std::string_view(text)); }
  void warning(const std::string& text) { warning(std::string_view(text)); }
  void error(std::string_view text) {
    write(MessageCode::kError, message_keywords(MessageCode::kError, text));
  }
  void error(Json keywords) { write(MessageCode::kError, std::move(keywords)); }
  void error(const char* text) { error(std::string_view(text)); }
  void error(const std::string& text) { error(std::string_view(text)); }
  void debug(std::string_view text) {
    write(MessageCode::kDebug, message_keywords(MessageCode::kDebug, text));
  }
  void debug(Json keywords) { write(MessageCode::kDebug, std::move(keywords)); }
  void debug(const char* text) { debug(std::string_view(text)); }
  void debug(const std::string& text) { debug(std::string_view(text)); }

  // `:` with keywords / {"text": text}. Ends the command.
  void finish(Json keywords = Json::object());
  void finish(std::string_view text);
  void finish(const char* text) { finish(std::string_view(text)); }
  void finish(const std::string& text) { finish(std::string_view(text)); }
  // `f` with keywords / {"error": text}. Ends the command.
  void fail(Json keywords);
  void fail(std::string_view error);
  void fail(const char* error) { fail(std::string_view(error)); }
  void fail(const std::string& error) { fail(std::string_view(error)); }
  // `f` with {"error": <CLU exception object>} (command.fail(error=e)).
  void fail(const std::exception& e);

  Executor& executor();
  core::Clock& clock();
  core::TimePoint now();
  // Waits on the injected clock; kCancelled when the command is stopped or times out meanwhile.
  asio::awaitable<core::Status> sleep_for(core::Duration delay);
  asio::awaitable<core::Status> sleep_until(core::TimePoint when);

  // Sends a command to another actor on behalf of this one and awaits it. The commander id is
  // "{this command's commander}.{consumer}" unless options say otherwise (CLU's sub-commands).
  asio::awaitable<CommandResult> send_command(std::string consumer, std::string command_string,
                                              SendOptions options = {});

  Actor& actor();

 private:
  friend struct detail::ContextAccess;
  void end(MessageCode code, Json keywords);

  detail::CommandRuntime& runtime_;
  Executor& executor_;
  bool orphaned_ = false;  // the actor is gone: replies are dropped, waits end at once
  Command command_;
  std::vector<std::string> path_;
  Json params_;
  bool internal_replies_ = false;
  CommandStatus status_ = CommandStatus::kRunning;
  bool cancel_requested_ = false;
};

// CLU's exception object for a C++ exception: type (demangled), message (what()), module
// "lvmagp", filename "", lineno 0, empty traceback.
ExceptionInfo exception_info(const std::exception& e);

namespace detail {
struct ContextAccess {
  static void set_status(CommandContext& c, CommandStatus s) { c.status_ = s; }
  static void set_cancel_requested(CommandContext& c) { c.cancel_requested_ = true; }
  static void set_orphaned(CommandContext& c) {
    c.orphaned_ = true;
    c.cancel_requested_ = true;
  }
};
}  // namespace detail

}  // namespace lvmagp::actor
