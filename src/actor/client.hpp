// actor/client.hpp: a CLU client: send a command to an actor and await its replies with a time
// limit; keep keyword models of other actors up to date (client.py, command.py, model.py;
// reference/lvm-software.md §1.2, 1.3, 1.7, 1.8).
//
// A Client declares "{name}_replies" bound to "reply.#", so like every CLU client it sees every
// reply of every actor: replies to its own commands are matched by correlation id, and any valid
// reply updates the sender's KeywordModel. A command ends with the first `:`, `f` or `!`; a
// command no actor takes ends at once with CLU's fake `f` reply "Failed routing message to
// consumer '<name>'."; a lost broker connection ends every running command with `f`; a time limit
// ends it as kTimedOut. So send_command() always returns, never hangs without a time limit
// being the only way out. Threads: a Client lives on one Executor; call it on that thread (the
// transport's deliveries are posted there). Nothing throws.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <asio/awaitable.hpp>

#include "actor/executor.hpp"
#include "actor/keyword_model.hpp"
#include "actor/message.hpp"
#include "actor/transport.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

struct ClientOptions {
  // The client's name: its replies queue is "{name}_replies" and commander ids are
  // "{name}.{consumer}". Required.
  std::string name;
  // Keep keyword models from every reply. false: only replies to this client's own commands
  // are decoded (cheaper; an actor's own client uses this). Default true.
  bool track_models = true;
  // Bind the replies queue to the replies to this client's own commands ("reply.#.{name}.#")
  // instead of to every reply (CLU's "reply.#"). On one broker every reply is copied to every
  // queue bound to "reply.#", so N actors, each with its own client, cost the broker N copies of
  // every reply: a client that keeps no models should not take them. Needs track_models false; a
  // reply listener then hears this client's own replies only. Default false (CLU's).
  bool own_replies_only = false;
  // Actors whose models are kept (CLU's models=[...]); empty: every sender. Default empty.
  std::vector<std::string> models;
  // Install a state handler on the transport, so a lost connection fails the running commands.
  // Set false when someone else owns the transport's state handler and forwards states to
  // on_connection_state() (the Actor does). Default true.
  bool watch_connection = true;
  // Seed of the uuid4 generator for command ids; 0: std::random_device. Default 0.
  std::uint64_t seed = 0;

  core::Status validate() const;
};

struct SendOptions {
  // Client-side time limit in seconds (CLU's time_limit) on the executor's clock; unset or <= 0:
  // none. Default unset.
  std::optional<double> time_limit_s;
  bool internal = false;     // the command's internal flag
  bool write_to_log = true;  // the command's write_to_log flag
  std::string command_id;    // empty: a new uuid4
  std::string commander_id;  // empty: "{client name}.{consumer}"
  // Called for each reply of this command, in order, on the executor thread.
  std::function<void(const Reply&)> on_reply;
};

// The outcome of one command as the client saw it.
struct CommandResult {
  Command command;
  CommandStatus status = CommandStatus::kReady;  // kDone, kFailed, kTimedOut or kCancelled
  std::vector<Reply> replies;                    // in arrival order
  bool timed_out = false;                        // the client's time limit ended it

  bool ok() const { return status == CommandStatus::kDone; }
  // The code of the last reply, if any.
  std::optional<MessageCode> last_code() const;
  // The value of `name` in the first reply carrying it (CLU's replies.get), or nullptr.
  const Json* keyword(std::string_view name) const;
  // The last "error" keyword as text (strings as they are, objects as their "message" or JSON),
  // or "" when there is none.
  std::string error_text() const;
};

class Client {
 public:
  // Fails only for bad options. `transport` and `executor` are not owned and must outlive it.
  static core::Result<std::unique_ptr<Client>> create(ClientOptions options, Transport& transport,
                                                      Executor& executor);
  ~Client();  // unbinds; running commands end as kCancelled
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Declares and consumes the replies queue. ok once the broker confirmed; kBusy if another
  // client of this name runs; kTimeout after `time_limit_s`. Call once, before sending.
  asio::awaitable<core::Status> start(double time_limit_s = 10.0);
  // The same without a coroutine: `done` runs on the executor thread.
  void start(std::function<void(core::Status)> done);

  // Sends `command_string` to `consumer` and returns when the command ends (see the header).
  asio::awaitable<CommandResult> send_command(std::string consumer, std::string command_string,
                                              SendOptions options = {});
  // The same with a callback run on the executor thread.
  void send_command(std::string consumer, std::string command_string, SendOptions options,
                    std::function<void(CommandResult)> done);

  // Sends `get_schema` (internal) and installs the schema in the actor's model.
  asio::awaitable<core::Status> load_schema(std::string actor, double time_limit_s = 10.0);

  ModelSet& models();
  // Called with every valid reply received (any actor, any commander), after the models.
  void set_reply_listener(std::function<void(const Reply&)> listener);
  // Forwarded transport state (see ClientOptions::watch_connection).
  void on_connection_state(ConnectionState state, const std::string& reason);

  const std::string& name() const;
  // Messages on the replies queue that were not valid CLU replies (logged and dropped).
  std::size_t dropped() const;
  // Commands sent and not yet ended.
  std::size_t running() const;

  struct Impl;

 private:
  explicit Client(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<Impl> impl_;
};

// A random uuid4 in its canonical text form, from `rng_state` (a 64-bit generator state that
// this function advances).
std::string make_uuid4(std::uint64_t& rng_state);

}  // namespace lvmagp::actor
