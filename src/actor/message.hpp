// actor/message.hpp: CLU commands, replies and message codes as values (sdss/clu base.py,
// command.py, tools.py; reference/lvm-software.md §1.2-1.4).
//
// A Command is what a client sends an actor; a Reply is what an actor publishes for a command (or
// as a broadcast). Keywords are a JSON object (actor/json.hpp). Times are arguments: the pure
// layer never reads a clock (Reply::timestamp_s is set by whoever publishes). Plain values, no
// shared state; every function here is pure and thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "actor/json.hpp"

namespace lvmagp::actor {

// CLU's MessageCode (base.py). There is no `x` code; the legacy upper-case Tron codes are not
// accepted.
enum class MessageCode : char {
  kRunning = '>',   // STARTED: the first reply of every command, body {} and internal
  kInfo = 'i',      // INFO
  kWarning = 'w',   // WARNING
  kError = 'e',     // ERROR: an error report, NOT terminal (the command goes on)
  kDebug = 'd',     // DEBUG
  kDone = ':',      // DONE: terminal, success
  kFailed = 'f',    // FAILED: terminal, failure
  kCritical = '!',  // CRITICAL: terminal, failure
};

// The one-character wire form (message_code header).
char to_char(MessageCode code);
std::string_view to_string(MessageCode code);

// Parses a message_code header: exactly one of `> i w e d : f !`, else std::nullopt.
std::optional<MessageCode> message_code_from_string(std::string_view text);

// `:`, `f` and `!` end a command (CommandStatus.code_to_status: DONE or FAILED); the client-side
// future resolves on them. `e` does not.
bool is_terminal(MessageCode code);
// `f` and `!`: terminal failures. `e` is an error report but not a failure of the command.
bool is_failure(MessageCode code);

// CLU's CommandStatus as seen by a client or set by an actor.
enum class CommandStatus {
  kReady,       // created, not yet running
  kRunning,     // `>` seen / sent
  kCancelling,  // being cancelled (actor side)
  kFailing,     // failing (actor side)
  kCancelled,   // terminal
  kFailed,      // terminal
  kTimedOut,    // terminal
  kDone,        // terminal
  kDebug,       // debug message (actor side)
};

// COMMAND_STATUS_TO_CODE (actor side): DONE `:`; CANCELLED/FAILED/TIMEDOUT `f`; READY `i`;
// RUNNING `>`; CANCELLING/FAILING `w`; DEBUG `d`.
MessageCode code_for_status(CommandStatus status);
// CommandStatus.code_to_status (client side): `:` DONE, `f` and `!` FAILED, `>` RUNNING;
// std::nullopt for `i w e d` (the status does not change).
std::optional<CommandStatus> status_for_code(MessageCode code);
bool is_done(CommandStatus status);  // DONE, CANCELLED, FAILED, TIMEDOUT

// A command as an actor receives it (AMQPBaseActor.new_command) or a client sends it.
struct Command {
  std::string command_id;      // uuid4 string; the correlation id of every reply
  std::string commander_id;    // "{client}.{consumer}"; the replies' routing key is reply.{this}
  std::string consumer_id;     // the actor the command is for ("lvm.sci.pwi")
  std::string command_string;  // verb and arguments, without the actor name ("status")
  bool internal = false;       // marks replies as internal (clients may hide them)
  bool write_to_log = true;    // whether the actor logs the replies
};

// One reply (AMQPBaseActor._write_internal). A reply without command (command_id and
// commander_id empty) or with broadcast=true is published to reply.broadcast.
struct Reply {
  MessageCode code = MessageCode::kInfo;
  Json keywords = Json::object();           // flat keyword -> value map; {} is legal
  std::string sender;                       // the actor's name
  std::optional<std::string> command_id;    // std::nullopt: no command (void header)
  std::optional<std::string> commander_id;  // std::nullopt: no command (void header)
  bool internal = false;
  bool broadcast = false;                   // route to reply.broadcast even with a command
  std::optional<std::int64_t> timestamp_s;  // AMQP timestamp, UTC seconds since 1970

  // "reply.{commander_id}" or "reply.broadcast".
  std::string routing_key() const;
  // The value of a keyword, or nullptr when the body lacks it.
  const Json* keyword(std::string_view name) const;
};

// BaseCommand helpers: a plain message becomes {"text": msg}, or {"error": msg} for `f` and `e`.
Json message_keywords(MessageCode code, std::string_view message);

// A reply for `command` from `sender` with the given code and keywords (ids copied).
Reply make_reply(const Command& command, std::string_view sender, MessageCode code,
                 Json keywords = Json::object());

// CLU's exception object (EXCEPTION_SCHEMA in model.py), what write() makes of an exception
// value: {"message", "module", "type", "filename", "lineno", "traceback": [lines]}.
struct ExceptionInfo {
  std::string type;      // "ValueError"
  std::string message;   // str(exception)
  std::string module;    // "builtins" for Python's own
  std::string filename;  // source file, "" when unknown
  std::int64_t lineno = 0;
  std::vector<std::string> traceback;
};
Json exception_keyword(const ExceptionInfo& info);

// How a child command's reply shows up on the parent (Command.child_command): `>` suppressed,
// `:` becomes `i` (dropped when its body is empty), `f` becomes `e`; everything else passes with
// the parent's ids. std::nullopt: nothing is sent.
std::optional<Reply> as_child_reply(const Reply& child, const Command& parent);

}  // namespace lvmagp::actor
