#include "actor/actor.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <utility>

#include <spdlog/spdlog.h>
#include <asio/bind_cancellation_slot.hpp>
#include <asio/cancellation_signal.hpp>
#include <asio/co_spawn.hpp>
#include <asio/detached.hpp>

#include "actor/codec.hpp"
#include "actor/dispatch.hpp"

namespace lvmagp::actor {

namespace {

struct Behaviour {
  CommandHandler async;
  SyncCommandHandler sync;
  CommandOptions options;
};
using BehaviourPtr = std::shared_ptr<const Behaviour>;

CommandDef make_def(std::string name, std::string help, std::vector<Param> params,
                    std::shared_ptr<Behaviour> b) {
  CommandDef def;
  def.name = std::move(name);
  def.help = std::move(help);
  def.params = std::move(params);
  if (b->options.cancellable) {
    def.params.push_back(flag({"--stop"}, {.help = "Cancels the command."}));
  }
  def.handler = BehaviourPtr(std::move(b));
  return def;
}

std::string join(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) {
    if (!out.empty()) out += ' ';
    out += w;
  }
  return out;
}

std::string seconds_text(double s) {
  if (std::isfinite(s) && std::floor(s) == s && std::fabs(s) < 1e15) {
    return std::to_string(static_cast<long long>(s));
  }
  return python_float_repr(s);
}

std::int64_t unix_seconds(core::TimePoint t) {
  return std::chrono::duration_cast<std::chrono::seconds>(t.time_since_epoch()).count();
}

const BehaviourPtr* behaviour_of(const CommandDef& def) {
  return std::any_cast<BehaviourPtr>(&def.handler);
}

// Every command (recursively) must carry a handler, groups excepted.
core::Status check_handlers(const CommandDef& def, const std::string& where) {
  if (def.is_group) {
    for (const CommandDef& sub : def.commands) {
      if (auto st = check_handlers(sub, where + " " + sub.name); !st) return st;
    }
    return core::ok();
  }
  const BehaviourPtr* b = behaviour_of(def);
  if (b == nullptr || !*b || (!(*b)->async && !(*b)->sync)) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "command '" + where + "' has no handler (use make_command)");
  }
  return core::ok();
}

}  // namespace

CommandDef make_command(std::string name, std::string help, std::vector<Param> params,
                        CommandHandler handler, CommandOptions options) {
  auto b = std::make_shared<Behaviour>();
  b->async = std::move(handler);
  b->options = options;
  return make_def(std::move(name), std::move(help), std::move(params), std::move(b));
}

CommandDef make_sync_command(std::string name, std::string help, std::vector<Param> params,
                             SyncCommandHandler handler, CommandOptions options) {
  auto b = std::make_shared<Behaviour>();
  b->sync = std::move(handler);
  b->options = options;
  return make_def(std::move(name), std::move(help), std::move(params), std::move(b));
}

core::Status ActorOptions::validate() const {
  if (name.empty()) {
    return core::fail(core::ErrorCode::kInvalidArgument, "ActorOptions.name is empty; required");
  }
  if (name.size() > 240) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "ActorOptions.name has " + std::to_string(name.size()) +
                          " bytes; at most 240 (queue names are AMQP short strings)");
  }
  if (max_command_bytes == 0) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "ActorOptions.max_command_bytes is 0; must be > 0");
  }
  if (!schema.is_null() && !schema.is_object()) {
    return core::fail(core::ErrorCode::kInvalidArgument, "ActorOptions.schema is a JSON " +
                                                             std::string(schema.type_name()) +
                                                             "; must be an object or null");
  }
  return core::ok();
}

// ---------------------------------------------------------------------------------------------

struct CommandState {
  std::unique_ptr<CommandContext> ctx;
  BehaviourPtr behaviour;
  std::string name;  // the path, joined with spaces
  asio::cancellation_signal signal;
  Event finished;
  core::TimerId timeout_timer = 0;
  bool timed_out = false;
  bool stop_requested = false;
};

struct Actor::Impl {
  ActorOptions options;
  Transport& transport;
  Executor& executor;
  Actor* self = nullptr;
  std::optional<Schema> schema;
  CommandDef root = CommandDef::group("command-parser");
  std::optional<CommandParser> parser;
  std::unique_ptr<Client> client;
  std::optional<SubscriptionId> subscription;
  std::vector<std::shared_ptr<CommandState>> running;
  std::size_t received = 0;
  std::size_t dropped = 0;
  // Lets posted callbacks find out that the actor is gone.
  std::shared_ptr<Impl*> alive = std::make_shared<Impl*>(this);

  Impl(ActorOptions o, Transport& t, Executor& e)
      : options(std::move(o)), transport(t), executor(e) {}

  // Sends `r` (moved from: the envelope takes its strings).
  void publish(Reply& r) {
    // The outcome is only logged at debug level: without it, no callback (and no copy of the
    // name) per reply.
    if (!spdlog::should_log(spdlog::level::debug)) {
      transport.publish(encode_reply(std::move(r)));
      return;
    }
    transport.publish(encode_reply(std::move(r)), [name = options.name](core::Status s) {
      if (!s) spdlog::debug("actor {}: a reply was not delivered: {}", name, s.error().message);
    });
  }

  // Validates, then sends one reply of a command.
  void emit(CommandContext& ctx, MessageCode code, Json keywords) {
    if (ctx.done()) {
      spdlog::warn("actor {}: command {} ({}) is already done; dropped a '{}' reply", options.name,
                   ctx.command().command_id, join(ctx.path()), to_char(code));
      return;
    }
    if (!keywords.is_object()) keywords = Json{{"text", dump_json(keywords)}};
    if (schema && code != MessageCode::kRunning) {
      if (auto v = schema->validate(keywords); !v) {
        spdlog::warn("actor {}: reply of {} does not match the schema: {}", options.name,
                     ctx.command().command_id, v.error().message);
        keywords = Json{{"error", "Failed validating the reply: message " + dump_json(keywords) +
                                      " does not match the schema (" + v.error().message + ")."}};
        // CLU downgrades to `e`; a final reply must still end the command, so it becomes `f`.
        code = is_terminal(code) ? MessageCode::kFailed : MessageCode::kError;
      }
    }
    Reply r = make_reply(ctx.command(), options.name, code, std::move(keywords));
    r.internal = code == MessageCode::kRunning || ctx.internal_replies();
    r.timestamp_s = unix_seconds(executor.now());
    if (is_terminal(code)) {
      detail::ContextAccess::set_status(
          ctx, code == MessageCode::kDone ? CommandStatus::kDone : CommandStatus::kFailed);
    }
    if (ctx.command().write_to_log && spdlog::should_log(spdlog::level::debug)) {
      spdlog::debug("actor {}: {} {} {}", options.name, r.command_id.value_or(""), to_char(code),
                    dump_json(r.keywords));
    }
    publish(r);
  }

  // A reply for a command that has no context (decode and parse failures).
  void reply_raw(const Command& cmd, MessageCode code, Json keywords, bool internal = false) {
    Reply r = make_reply(cmd, options.name, code, std::move(keywords));
    r.internal = internal || cmd.internal;
    r.timestamp_s = unix_seconds(executor.now());
    publish(r);
  }

  void on_command(const Envelope& env) {
    ++received;
    auto decoded = decode_command(env, options.name);
    if (!decoded) {
      Reply r = command_decode_failure(env, options.name, decoded.error());
      if (!r.command_id && !r.commander_id) {
        ++dropped;
        spdlog::warn("actor {}: dropped a message on {} with no command ids: {}", options.name,
                     env.routing_key, decoded.error().message);
        return;
      }
      spdlog::warn("actor {}: bad command on {}: {}", options.name, env.routing_key,
                   decoded.error().message);
      r.timestamp_s = unix_seconds(executor.now());
      publish(r);
      return;
    }
    Command cmd = std::move(*decoded);
    if (cmd.command_id.empty() && cmd.commander_id.empty()) {
      // Nobody could match a reply: CLU would answer on reply.broadcast; we do the same.
      spdlog::warn("actor {}: command {:?} has neither command_id nor commander_id", options.name,
                   cmd.command_string.substr(0, 80));
    }
    reply_raw(cmd, MessageCode::kRunning, Json::object(), true);
    if (cmd.command_string.size() > options.max_command_bytes) {
      reply_raw(cmd, MessageCode::kFailed,
                Json{{"error", "Command string of " + std::to_string(cmd.command_string.size()) +
                                   " bytes exceeds the limit of " +
                                   std::to_string(options.max_command_bytes) + " bytes."}});
      return;
    }
    ParseResult parsed = parser->parse(cmd.command_string);
    if (!parsed) {
      if (!parsed.error().help.empty()) {
        reply_raw(cmd, MessageCode::kWarning, Json{{"help", parsed.error().help}});
      }
      reply_raw(cmd, MessageCode::kFailed, Json{{"error", parsed.error().error}});
      return;
    }
    const BehaviourPtr* bp = behaviour_of(*parsed->command);
    if (bp == nullptr || !*bp) {
      reply_raw(cmd, MessageCode::kFailed,
                Json{{"error", "Command " + python_str_repr(cmd.command_string) +
                                   " does not exist or cannot be parsed."}});
      return;
    }
    if ((*bp)->sync && !(*bp)->options.unique && !(*bp)->options.cancellable) {
      // The fast path of plain synchronous commands (the built-ins): the context lives on the
      // stack for the call, with no CommandState (cancellation signal, event, timer) around it.
      const BehaviourPtr behaviour = *bp;
      CommandContext ctx(*self, std::move(cmd), std::move(parsed->path), std::move(parsed->values),
                         behaviour->options.internal);
      run_sync(ctx, *behaviour);
      return;
    }
    auto st = std::make_shared<CommandState>();
    st->behaviour = *bp;
    st->name = join(parsed->path);
    detail::CommandRuntime& runtime = *self;
    st->ctx = std::make_unique<CommandContext>(runtime, std::move(cmd), std::move(parsed->path),
                                               std::move(parsed->values),
                                               st->behaviour->options.internal);
    const CommandOptions& o = st->behaviour->options;
    if (o.cancellable && st->ctx->param("stop", false) == true) {
      stop_command(st);
      return;
    }
    if (o.unique || o.cancellable) {
      for (const auto& other : running) {
        if (other->name == st->name) {
          st->ctx->fail("Another command with name " + st->name + " is already running.");
          return;
        }
      }
    }
    if (st->behaviour->sync) {
      run_sync(*st->ctx, *st->behaviour);
      return;
    }
    start_async(st);
  }

  void run_sync(CommandContext& ctx, const Behaviour& behaviour) {
    try {
      behaviour.sync(ctx);
    } catch (const std::exception& e) {
      uncaught(ctx, e);
    } catch (...) {
      uncaught(ctx, std::runtime_error("unknown exception"));
    }
    if (!ctx.done()) ctx.finish();
  }

  void uncaught(CommandContext& ctx, const std::exception& e) {
    if (ctx.done()) return;
    const ExceptionInfo info = exception_info(e);
    spdlog::error("actor {}: command {} ({}) failed with an uncaught {}: {}", options.name,
                  ctx.command().command_id, join(ctx.path()), info.type, info.message);
    ctx.error(Json{{"exception", exception_keyword(info)}});
    ctx.fail("Command " + python_str_repr(ctx.command().command_string) +
             " failed because of an uncaught error '" + info.type + ": " + info.message +
             "'. See traceback in the log for more information.");
  }

  void start_async(const std::shared_ptr<CommandState>& st) {
    running.push_back(st);
    const double timeout_s = st->behaviour->options.timeout_s;
    if (timeout_s > 0) {
      std::weak_ptr<CommandState> weak = st;
      auto guard = executor.guard();
      st->timeout_timer = executor.clock().schedule_after(seconds(timeout_s), [weak, guard] {
        guard->post([weak] {
          auto s = weak.lock();
          if (!s || s->ctx->done()) return;
          s->timed_out = true;
          detail::ContextAccess::set_cancel_requested(*s->ctx);
          s->signal.emit(asio::cancellation_type::terminal);
        });
      });
    }
    asio::co_spawn(executor.io(), run_async(st),
                   asio::bind_cancellation_slot(st->signal.slot(), asio::detached));
  }

  asio::awaitable<void> run_async(std::shared_ptr<CommandState> st) {
    std::weak_ptr<Impl*> alive_weak = alive;
    std::exception_ptr error;
    try {
      co_await st->behaviour->async(*st->ctx);
    } catch (const std::system_error& e) {
      // asio's cancellation surfaces as operation_aborted at the handler's next co_await.
      if (e.code() != std::errc::operation_canceled &&
          e.code() != std::error_code(asio::error::operation_aborted)) {
        error = std::current_exception();
      }
    } catch (...) {
      error = std::current_exception();
    }
    if (alive_weak.expired()) co_return;  // the actor is gone
    end_async(*st, error);
  }

  void end_async(CommandState& st, std::exception_ptr error) {
    if (!st.ctx->done()) {
      if (st.timed_out) {
        st.ctx->fail("Command timed out after " + seconds_text(st.behaviour->options.timeout_s) +
                     " seconds.");
      } else if (st.stop_requested) {
        st.ctx->fail("This command has been cancelled.");
      } else if (error) {
        try {
          std::rethrow_exception(error);
        } catch (const std::exception& e) {
          uncaught(*st.ctx, e);
        } catch (...) {
          uncaught(*st.ctx, std::runtime_error("unknown exception"));
        }
      } else {
        st.ctx->finish();
      }
    }
    if (st.timeout_timer != 0) executor.clock().cancel(st.timeout_timer);
    running.erase(std::remove_if(running.begin(), running.end(),
                                 [&](const auto& p) { return p.get() == &st; }),
                  running.end());
    st.finished.set();
  }

  // CLU's cancellable(): "<cmd> --stop" cancels the oldest running one.
  void stop_command(const std::shared_ptr<CommandState>& st) {
    std::shared_ptr<CommandState> target;
    for (const auto& other : running) {
      if (other->name == st->name && !other->stop_requested) {
        target = other;
        break;
      }
    }
    if (!target) {
      st->ctx->fail("Cannot find a running command " + st->name + ".");
      return;
    }
    target->stop_requested = true;
    detail::ContextAccess::set_cancel_requested(*target->ctx);
    target->signal.emit(asio::cancellation_type::terminal);
    asio::co_spawn(
        executor.io(),
        [&ex = executor, st, target,
         alive_weak = std::weak_ptr<Impl*>(alive)]() -> asio::awaitable<void> {
          co_await target->finished.wait(ex);
          if (alive_weak.expired()) co_return;
          st->ctx->finish("Command has been stopped.");
        },
        asio::detached);
  }

  void add_builtins();
};

// ---------------------------------------------------------------------------------------------
// Built-ins (parsers/click.py; reference/lvm-software.md §1.6)

void Actor::Impl::add_builtins() {
  root.add(make_sync_command("ping", "Pings the actor.", {}, [](CommandContext& c) {
    c.finish("Pong.");  // {"text": "Pong."}, without an initializer-list Json
  }));
  root.add(make_sync_command("version", "Reports the version.", {}, [this](CommandContext& c) {
    c.finish(Json{{"version", options.version.empty() ? "?" : options.version}});
  }));
  root.add(make_sync_command(
      "help", "Shows the help.", {argument("PARSER-COMMAND", {.required = false})},
      [this](CommandContext& c) {
        Json arg = c.param("parser_command", "");
        auto lines = parser->help_lines(help_path(arg.is_string() ? arg.get<std::string>() : ""));
        if (!lines) {
          c.fail(lines.error().message);
          return;
        }
        c.finish(Json{{"help", *lines}});
      }));
  root.add(make_sync_command("get_schema", "Returns the schema of the actor as a JSON schema.", {},
                             [this](CommandContext& c) {
                               if (!schema) {
                                 c.fail("The actor does not know its own schema.");
                                 return;
                               }
                               c.finish(Json{{"schema", dump_json(schema->json())}});
                             }));
  root.add(make_sync_command(
      "get-command-model", "Returns a dictionary representation of the command parser.",
      {argument("COMMAND-NAME", {.required = false})},
      [this](CommandContext& c) {
        Json arg = c.param("command_name", "");
        std::vector<std::string> path = help_path(arg.is_string() ? arg.get<std::string>() : "");
        auto model = parser->command_model(path);
        if (!model) {
          c.fail(model.error().message);
          return;
        }
        c.finish(Json{{"command_model", *model}});
      },
      {.internal = true}));
  root.add(make_sync_command("keyword", "Prints human-readable information about a keyword.",
                             {argument("KEYWORD")}, [this](CommandContext& c) {
                               if (!schema) {
                                 c.fail("Actor does not have a data model.");
                                 return;
                               }
                               const std::string kw = c.param("keyword", "").get<std::string>();
                               const Json& props = schema->json()["properties"];
                               auto it = props.find(kw);
                               if (it == props.end()) {
                                 c.fail("Keyword " + python_str_repr(kw) +
                                        " is not part of the data model.");
                                 return;
                               }
                               // CLU: json.dumps(schema, indent=2) without its first line and
                               // without quotes, every line padded to the longest one.
                               std::vector<std::string> lines;
                               std::istringstream in(dump_json_indented(*it, 2));
                               std::string line;
                               std::getline(in, line);  // the opening "{"
                               while (std::getline(in, line)) {
                                 line.erase(std::remove(line.begin(), line.end(), '"'), line.end());
                                 lines.push_back(line);
                               }
                               std::size_t width = 0;
                               for (const std::string& l : lines) width = std::max(width, l.size());
                               auto pad = [width](std::string s) {
                                 if (s.size() < width) s.append(width - s.size(), ' ');
                                 return s;
                               };
                               c.info(Json{{"text", pad(kw + " = {")}});
                               for (const std::string& l : lines) c.info(Json{{"text", pad(l)}});
                               c.finish();
                             }));
  CommandDef commands = make_sync_command("__commands", "Returns the list of commands.", {},
                                          [this](CommandContext& c) {
                                            c.finish(Json{{"help", parser->verbs()}});
                                          });
  commands.hidden = true;
  root.add(std::move(commands));
}

// ---------------------------------------------------------------------------------------------

core::Result<std::unique_ptr<Actor>> Actor::create(ActorOptions options, Transport& transport,
                                                   Executor& executor) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  auto impl = std::make_unique<Impl>(std::move(options), transport, executor);
  if (!impl->options.schema.is_null()) {
    auto prepared = make_actor_schema(impl->options.schema, impl->options.additional_properties);
    if (!prepared) return tl::unexpected(prepared.error());
    auto s = Schema::create(*prepared);
    if (!s) return tl::unexpected(s.error());
    impl->schema = std::move(*s);
  }
  ClientOptions co;
  co.name = impl->options.name;
  co.track_models = false;
  co.own_replies_only = true;  // nothing reads other actors' replies here
  co.watch_connection = false;
  auto client = Client::create(co, transport, executor);
  if (!client) return tl::unexpected(client.error());
  impl->client = std::move(*client);
  impl->add_builtins();
  std::unique_ptr<Actor> actor(new Actor(std::move(impl)));
  return actor;
}

Actor::Actor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {
  impl_->self = this;
  std::weak_ptr<Impl*> alive = impl_->alive;
  auto guard = impl_->executor.guard();
  const std::string name = impl_->options.name;
  impl_->transport.set_state_handler(
      [alive, guard, name](ConnectionState s, const std::string& reason) {
        spdlog::info("actor {}: connection {}: {}", name, to_string(s), reason);
        guard->post([alive, s, reason] {
          if (auto p = alive.lock()) (*p)->client->on_connection_state(s, reason);
        });
      });
}

Actor::~Actor() {
  impl_->transport.set_state_handler({});
  if (impl_->subscription) impl_->transport.unbind(*impl_->subscription);
  impl_->alive.reset();
  // Suspended handlers wake up cancelled; their replies are dropped from now on.
  for (auto& st : impl_->running) {
    if (st->timeout_timer != 0) impl_->executor.clock().cancel(st->timeout_timer);
    detail::ContextAccess::set_orphaned(*st->ctx);
    st->signal.emit(asio::cancellation_type::terminal);
  }
}

core::Status Actor::add_command(CommandDef command) {
  if (impl_->parser) {
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        "actor " + impl_->options.name + ": add_command('" + command.name + "') after start()");
  }
  for (const CommandDef& c : impl_->root.commands) {
    if (c.name == command.name) {
      return core::fail(
          core::ErrorCode::kInvalidArgument,
          "actor " + impl_->options.name + ": command '" + command.name + "' is already defined");
    }
  }
  if (auto st = check_handlers(command, command.name); !st) return st;
  impl_->root.add(std::move(command));
  return core::ok();
}

void Actor::start(std::function<void(core::Status)> done) {
  if (!impl_->parser) impl_->parser.emplace(impl_->options.name, impl_->root);
  std::weak_ptr<Impl*> alive = impl_->alive;
  auto shared_done = std::make_shared<std::function<void(core::Status)>>(std::move(done));
  impl_->client->start([this, alive, shared_done](core::Status s) {
    if (alive.expired()) return;
    if (!s) {
      if (*shared_done) (*shared_done)(s);
      return;
    }
    auto id = bind_on_executor(
        impl_->transport, impl_->executor,
        commands_queue(impl_->options.name, impl_->options.binding),
        [alive](const Envelope& env) {
          if (auto p = alive.lock()) (*p)->on_command(env);
        },
        [shared_done](core::Status bs) {
          if (*shared_done) (*shared_done)(bs);
        });
    if (!id) {
      if (*shared_done) (*shared_done)(tl::unexpected(id.error()));
      return;
    }
    impl_->subscription = *id;
  });
}

asio::awaitable<core::Status> Actor::start(double time_limit_s) {
  auto op = await_started(
      impl_->executor, [this](std::function<void(core::Status)> done) { start(std::move(done)); },
      time_limit_s, "actor " + impl_->options.name + ": queues not bound");
  core::Status s = co_await std::move(op);
  co_return s;
}

void Actor::broadcast(MessageCode code, Json keywords) {
  if (!keywords.is_object()) keywords = Json{{"text", dump_json(keywords)}};
  if (impl_->schema) {
    if (auto v = impl_->schema->validate(keywords); !v) {
      keywords = Json{{"error", "Failed validating the reply: message " + dump_json(keywords) +
                                    " does not match the schema (" + v.error().message + ")."}};
      code = MessageCode::kError;
    }
  }
  Reply r;
  r.code = code;
  r.keywords = std::move(keywords);
  r.sender = impl_->options.name;
  r.broadcast = true;
  r.timestamp_s = unix_seconds(impl_->executor.now());
  impl_->publish(r);
}

void Actor::emit(CommandContext& ctx, MessageCode code, Json keywords) {
  impl_->emit(ctx, code, std::move(keywords));
}

const std::string& Actor::name() const {
  return impl_->options.name;
}
const std::string& Actor::version() const {
  return impl_->options.version;
}
const Json& Actor::schema() const {
  static const Json null_json = nullptr;
  return impl_->schema ? impl_->schema->json() : null_json;
}
const CommandParser& Actor::parser() const {
  return *impl_->parser;
}
Client& Actor::client() {
  return *impl_->client;
}
Executor& Actor::executor() {
  return impl_->executor;
}
std::size_t Actor::commands_received() const {
  return impl_->received;
}
std::size_t Actor::running() const {
  return impl_->running.size();
}
std::size_t Actor::dropped() const {
  return impl_->dropped;
}

}  // namespace lvmagp::actor
