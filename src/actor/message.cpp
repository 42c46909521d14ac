#include "actor/message.hpp"

#include <utility>

namespace lvmagp::actor {

char to_char(MessageCode code) {
  return static_cast<char>(code);
}

std::string_view to_string(MessageCode code) {
  switch (code) {
    case MessageCode::kRunning:
      return ">";
    case MessageCode::kInfo:
      return "i";
    case MessageCode::kWarning:
      return "w";
    case MessageCode::kError:
      return "e";
    case MessageCode::kDebug:
      return "d";
    case MessageCode::kDone:
      return ":";
    case MessageCode::kFailed:
      return "f";
    case MessageCode::kCritical:
      return "!";
  }
  return "?";
}

std::optional<MessageCode> message_code_from_string(std::string_view text) {
  if (text.size() != 1) return std::nullopt;
  switch (text[0]) {
    case '>':
      return MessageCode::kRunning;
    case 'i':
      return MessageCode::kInfo;
    case 'w':
      return MessageCode::kWarning;
    case 'e':
      return MessageCode::kError;
    case 'd':
      return MessageCode::kDebug;
    case ':':
      return MessageCode::kDone;
    case 'f':
      return MessageCode::kFailed;
    case '!':
      return MessageCode::kCritical;
    default:
      return std::nullopt;
  }
}

bool is_terminal(MessageCode code) {
  return code == MessageCode::kDone || code == MessageCode::kFailed ||
         code == MessageCode::kCritical;
}

bool is_failure(MessageCode code) {
  return code == MessageCode::kFailed || code == MessageCode::kCritical;
}

MessageCode code_for_status(CommandStatus status) {
  switch (status) {
    case CommandStatus::kDone:
      return MessageCode::kDone;
    case CommandStatus::kCancelled:
    case CommandStatus::kFailed:
    case CommandStatus::kTimedOut:
      return MessageCode::kFailed;
    case CommandStatus::kReady:
      return MessageCode::kInfo;
    case CommandStatus::kRunning:
      return MessageCode::kRunning;
    case CommandStatus::kCancelling:
    case CommandStatus::kFailing:
      return MessageCode::kWarning;
    case CommandStatus::kDebug:
      return MessageCode::kDebug;
  }
  return MessageCode::kInfo;
}

std::optional<CommandStatus> status_for_code(MessageCode code) {
  switch (code) {
    case MessageCode::kDone:
      return CommandStatus::kDone;
    case MessageCode::kFailed:
    case MessageCode::kCritical:
      return CommandStatus::kFailed;
    case MessageCode::kRunning:
      return CommandStatus::kRunning;
    default:
      return std::nullopt;
  }
}

bool is_done(CommandStatus status) {
  return status == CommandStatus::kDone || status == CommandStatus::kCancelled ||
         status == CommandStatus::kFailed || status == CommandStatus::kTimedOut;
}

std::string Reply::routing_key() const {
  if (broadcast || !commander_id.has_value()) return "reply.broadcast";
  return "reply." + *commander_id;
}

const Json* Reply::keyword(std::string_view name) const {
  if (!keywords.is_object()) return nullptr;
  const auto it = keywords.find(std::string(name));
  return it == keywords.end() ? nullptr : &*it;
}

Json message_keywords(MessageCode code, std::string_view message) {
  Json kw = Json::object();
  const bool is_error = code == MessageCode::kFailed || code == MessageCode::kError;
  kw[is_error ? "error" : "text"] = std::string(message);
  return kw;
}

Reply make_reply(const Command& command, std::string_view sender, MessageCode code, Json keywords) {
  // Designated initialisers: keywords is not first default-built as an empty object.
  // CLU sends None (void) ids for a command that arrived without them.
  return Reply{.code = code,
               .keywords = std::move(keywords),
               .sender = std::string(sender),
               .command_id = command.command_id.empty()
                                 ? std::nullopt
                                 : std::optional<std::string>(command.command_id),
               .commander_id = command.commander_id.empty()
                                   ? std::nullopt
                                   : std::optional<std::string>(command.commander_id),
               .internal = command.internal,
               .broadcast = false,
               .timestamp_s = std::nullopt};
}

Json exception_keyword(const ExceptionInfo& info) {
  Json e = Json::object();
  e["message"] = info.message;
  e["module"] = info.module;
  e["type"] = info.type;
  e["filename"] = info.filename;
  e["lineno"] = info.lineno;
  e["traceback"] = info.traceback;
  return e;
}

std::optional<Reply> as_child_reply(const Reply& child, const Command& parent) {
  Reply r = child;
  r.command_id = parent.command_id;
  r.commander_id = parent.commander_id;
  switch (child.code) {
    case MessageCode::kRunning:
      return std::nullopt;
    case MessageCode::kDone:
      if (child.keywords.empty()) return std::nullopt;
      r.code = MessageCode::kInfo;
      break;
    case MessageCode::kFailed:
      r.code = MessageCode::kError;
      break;
    default:
      break;
  }
  return r;
}

}  // namespace lvmagp::actor
