#include "actor/command_context.hpp"

#include <cxxabi.h>

#include <cstdlib>
#include <memory>
#include <typeinfo>

#include <spdlog/spdlog.h>

namespace lvmagp::actor {

CommandContext::CommandContext(detail::CommandRuntime& runtime, Command command,
                               std::vector<std::string> path, Json params, bool internal_replies)
    : runtime_(runtime),
      executor_(runtime.executor()),
      command_(std::move(command)),
      path_(std::move(path)),
      params_(std::move(params)),
      internal_replies_(internal_replies || command_.internal) {}

Json CommandContext::param(std::string_view name, Json fallback) const {
  auto it = params_.find(name);
  if (it == params_.end() || it->is_null()) return fallback;
  return *it;
}

void CommandContext::write(MessageCode code, Json keywords) {
  if (orphaned_) return;
  if (code == MessageCode::kRunning) {
    spdlog::warn("{}: command {} tried to write '>'; the runtime sends it alone",
                 command_.consumer_id, command_.command_id);
    return;
  }
  if (is_terminal(code)) {
    end(code, std::move(keywords));
    return;
  }
  runtime_.emit(*this, code, std::move(keywords));
}

void CommandContext::end(MessageCode code, Json keywords) {
  if (orphaned_) return;
  runtime_.emit(*this, code, std::move(keywords));
}

void CommandContext::finish(Json keywords) {
  end(MessageCode::kDone, std::move(keywords));
}
void CommandContext::finish(std::string_view text) {
  end(MessageCode::kDone, message_keywords(MessageCode::kDone, text));
}
void CommandContext::fail(Json keywords) {
  end(MessageCode::kFailed, std::move(keywords));
}
void CommandContext::fail(std::string_view error) {
  end(MessageCode::kFailed, message_keywords(MessageCode::kFailed, error));
}
void CommandContext::fail(const std::exception& e) {
  end(MessageCode::kFailed, Json{{"error", exception_keyword(exception_info(e))}});
}

Executor& CommandContext::executor() {
  return executor_;
}
core::Clock& CommandContext::clock() {
  return executor_.clock();
}
core::TimePoint CommandContext::now() {
  return executor_.now();
}

asio::awaitable<core::Status> CommandContext::sleep_for(core::Duration delay) {
  return actor::sleep_for(executor_, delay);
}
asio::awaitable<core::Status> CommandContext::sleep_until(core::TimePoint when) {
  return actor::sleep_until(executor_, when);
}

asio::awaitable<CommandResult> CommandContext::send_command(std::string consumer,
                                                            std::string command_string,
                                                            SendOptions options) {
  if (orphaned_) {
    CommandResult gone;
    gone.status = CommandStatus::kCancelled;
    co_return gone;
  }
  if (options.commander_id.empty()) {
    options.commander_id = command_.commander_id + "." + consumer;
  }
  // Two steps: GCC 12 mishandles by-value temporaries inside a co_await full-expression.
  auto op = runtime_.client().send_command(std::move(consumer), std::move(command_string),
                                           std::move(options));
  CommandResult r = co_await std::move(op);
  co_return r;
}

Actor& CommandContext::actor() {
  return runtime_.actor();
}

ExceptionInfo exception_info(const std::exception& e) {
  ExceptionInfo info;
  const char* mangled = typeid(e).name();
  int status = 0;
  std::unique_ptr<char, void (*)(void*)> demangled(
      abi::__cxa_demangle(mangled, nullptr, nullptr, &status), std::free);
  info.type = (status == 0 && demangled) ? demangled.get() : mangled;
  info.message = e.what();
  info.module = "lvmagp";
  return info;
}

}  // namespace lvmagp::actor
