// actor/actor.hpp: a CLU actor in C++ (actor.py, parsers/click.py; reference/lvm-software.md §1).
//
// An Actor consumes "{name}_commands" (bound to command.{name}), parses each command with the
// click-style CommandParser and runs its handler: commands run concurrently as C++20 coroutines
// on the actor's Executor. Each command gets `>` {} (internal) first, then any number of
// `i w e d`, then exactly one `:` or `f` -- also when the handler throws (CLU's "failed because
// of an uncaught error" text, plus an `e` with the exception object), returns without finishing
// (`:` {}), is stopped with --stop ("This command has been cancelled.") or passes its time-out
// ("Command timed out after N seconds."). Built-ins on every actor: ping, version, help,
// get_schema, get-command-model, keyword, __commands (§1.6). Replies are validated against the
// actor's draft-07 keyword schema (actor/schema.hpp); a failing reply is replaced by
// {"error": "Failed validating the reply: ..."} with code `e`, or `f` when it was the final
// reply, so a client never hangs (CLU would leave it at `e`). Bad input on the wire (no JSON,
// wrong header types, oversized command strings, unknown commands, bad arguments) gets an `f`;
// a message without any usable id is logged (spdlog) and dropped; the actor keeps serving.
// Threads: create, configure and start on any thread before the executor runs; afterwards call
// it only on the executor thread. Nothing throws.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <asio/awaitable.hpp>

#include "actor/client.hpp"
#include "actor/command_context.hpp"
#include "actor/executor.hpp"
#include "actor/json.hpp"
#include "actor/parser.hpp"
#include "actor/schema.hpp"
#include "actor/transport.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

// A command handler: a coroutine on the actor's executor.
using CommandHandler = std::function<asio::awaitable<void>(CommandContext&)>;
// A handler that never waits (runs to completion without a coroutine frame; the fast path of
// the built-ins).
using SyncCommandHandler = std::function<void(CommandContext&)>;

struct CommandOptions {
  // Only one instance at a time (CLU's @unique()): a second one fails with "Another command
  // with name <name> is already running." Default false.
  bool unique = false;
  // Adds a --stop flag (CLU's @cancellable(); implies unique): "<cmd> --stop" cancels the
  // running one and finishes with "Command has been stopped.". Default false.
  bool cancellable = false;
  // Time-out in seconds on the executor's clock (CLU's @timeout(s)); 0: none. Default 0.
  double timeout_s = 0.0;
  // Every reply of the command is internal (CLU: internal=True, e.g. get-command-model).
  bool internal = false;
};

// A command for Actor::add_command(): click declarations plus the handler (stored in
// CommandDef::handler). A group is a CommandDef::group() whose sub-commands are made with these.
CommandDef make_command(std::string name, std::string help, std::vector<Param> params,
                        CommandHandler handler, CommandOptions options = {});
CommandDef make_sync_command(std::string name, std::string help, std::vector<Param> params,
                             SyncCommandHandler handler, CommandOptions options = {});

struct ActorOptions {
  // The actor's name ("lvm.sci.guider"): queues, routing keys, sender header. Required.
  std::string name;
  // Reported by `version`; CLU's "?" when unset. Default "?".
  std::string version = "?";
  // The keyword schema (draft-07, root {"type": "object", "properties": ...}); null: the actor
  // has no model (get_schema and keyword then fail as in CLU, and nothing is validated).
  // Prepared as CLU does (make_actor_schema). Default null.
  Json schema = nullptr;
  // additionalProperties when the schema does not set it (CLU's default False).
  bool additional_properties = false;
  // How the commands queue is bound (transport.hpp). Default exact "command.{name}".
  CommandBinding binding = CommandBinding::kExact;
  // Longest command string accepted, bytes; longer ones fail with `f` (the text is not echoed).
  // Default 65536.
  std::size_t max_command_bytes = 65536;

  core::Status validate() const;
};

class Actor : private detail::CommandRuntime {
 public:
  // Validates the options and the schema. `transport` and `executor` are not owned and must
  // outlive the actor. The actor installs the transport's state handler.
  static core::Result<std::unique_ptr<Actor>> create(ActorOptions options, Transport& transport,
                                                     Executor& executor);
  ~Actor() override;  // unbinds; running commands are abandoned without a reply
  Actor(const Actor&) = delete;
  Actor& operator=(const Actor&) = delete;

  // Adds a top-level command or group (before start()). kInvalidArgument when the name is taken
  // (built-ins included) or a command has no handler.
  core::Status add_command(CommandDef command);

  // Builds the parser, binds the replies queue (its own client, for child commands) and the
  // commands queue. ok once both are consumed; kBusy when another instance runs.
  asio::awaitable<core::Status> start(double time_limit_s = 10.0);
  void start(std::function<void(core::Status)> done);

  // An unsolicited reply to everybody (reply.broadcast, no command ids), validated.
  void broadcast(MessageCode code, Json keywords);

  const std::string& name() const;
  const std::string& version() const;
  // The prepared schema (null without a model).
  const Json& schema() const;
  // Valid after start().
  const CommandParser& parser() const;
  Client& client() override;
  Executor& executor() override;

  // Counters for tests and diagnostics.
  std::size_t commands_received() const;  // messages on the commands queue
  std::size_t running() const;            // commands started and not ended
  std::size_t dropped() const;            // messages answered by nobody (no ids at all)

  struct Impl;

 private:
  explicit Actor(std::unique_ptr<Impl> impl);
  void emit(CommandContext& ctx, MessageCode code, Json keywords) override;
  Actor& actor() override { return *this; }

  std::unique_ptr<Impl> impl_;
};

}  // namespace lvmagp::actor
