#include "actor/client.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <random>
#include <unordered_map>
#include <utility>

#include <spdlog/spdlog.h>
#include <asio/associated_cancellation_slot.hpp>
#include <asio/associated_executor.hpp>
#include <asio/async_result.hpp>
#include <asio/post.hpp>
#include <asio/use_awaitable.hpp>

#include "actor/codec.hpp"
#include "actor/dispatch.hpp"
#include "core/rng.hpp"

namespace lvmagp::actor {

namespace {

std::int64_t unix_seconds(core::TimePoint t) {
  return std::chrono::duration_cast<std::chrono::seconds>(t.time_since_epoch()).count();
}

}  // namespace

std::string make_uuid4(std::uint64_t& rng_state) {
  std::uint64_t hi = core::splitmix64(rng_state), lo = core::splitmix64(rng_state);
  hi = (hi & 0xFFFFFFFFFFFF0FFFull) | 0x0000000000004000ull;  // version 4
  lo = (lo & 0x3FFFFFFFFFFFFFFFull) | 0x8000000000000000ull;  // variant 10
  // 8-4-4-4-12 lower-case hex digits of hi then lo (what "%08x-%04x-%04x-%04x-%012llx" gives).
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out(36, '-');
  std::size_t pos = 0;
  auto put = [&](std::uint64_t v, int digits) {
    for (int d = digits - 1; d >= 0; --d) out[pos++] = kHex[(v >> (4 * d)) & 0xF];
  };
  put(hi >> 32, 8);
  ++pos;
  put(hi >> 16, 4);
  ++pos;
  put(hi, 4);
  ++pos;
  put(lo >> 48, 4);
  ++pos;
  put(lo, 12);
  return out;
}

core::Status ClientOptions::validate() const {
  if (name.empty()) {
    return core::fail(core::ErrorCode::kInvalidArgument, "ClientOptions.name is empty; required");
  }
  if (own_replies_only && track_models) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "ClientOptions.own_replies_only needs track_models false: the models are "
                      "kept from every actor's replies");
  }
  if (name.size() > 240) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "ClientOptions.name has " + std::to_string(name.size()) +
                          " bytes; at most 240 (queue names are AMQP short strings)");
  }
  return core::ok();
}

std::optional<MessageCode> CommandResult::last_code() const {
  if (replies.empty()) return std::nullopt;
  return replies.back().code;
}

const Json* CommandResult::keyword(std::string_view name) const {
  for (const Reply& r : replies) {
    if (const Json* v = r.keyword(name)) return v;
  }
  return nullptr;
}

std::string CommandResult::error_text() const {
  for (auto it = replies.rbegin(); it != replies.rend(); ++it) {
    const Json* e = it->keyword("error");
    if (e == nullptr) continue;
    if (e->is_string()) return e->get<std::string>();
    if (e->is_object() && e->contains("message") && (*e)["message"].is_string()) {
      return (*e)["message"].get<std::string>();
    }
    return dump_json(*e);
  }
  return {};
}

// What a publish's failure handler needs to reach the client from the delivering thread: one
// per client, shared by its pending commands (so the handler captures one pointer-sized weak
// reference and std::function needs no allocation).
struct ClientLink {
  std::weak_ptr<Client::Impl> impl;
  std::shared_ptr<detail::PostGuard> guard;
};

// One command awaiting its replies; `callback` gets the result when it ends (the awaitable API
// wraps its coroutine's completion handler in one): no coroutine frame, event or asio timer per
// command, and a clock timer only with a time limit.
struct Pending {
  CommandResult result;
  std::function<void(CommandResult)> callback;
  core::TimerId timer = 0;  // the time limit on the clock, 0 without one
  std::function<void(const Reply&)> on_reply;
  std::shared_ptr<ClientLink> link;  // set at creation, then only read (also off-thread)
};

// What the delivering thread may read to drop replies nobody here waits for (without a hop to
// the executor): the executor thread updates it.
struct DeliveryGate {
  std::atomic<bool> wants_all{false};   // models are tracked or a reply listener is set
  std::atomic<std::size_t> pending{0};  // commands awaiting replies
};

struct Client::Impl : std::enable_shared_from_this<Client::Impl> {
  ClientOptions options;
  std::shared_ptr<DeliveryGate> gate = std::make_shared<DeliveryGate>();
  Transport& transport;
  Executor& executor;
  std::shared_ptr<ClientLink> link;  // set by create()
  ModelSet models;
  std::uint64_t rng = 0;
  std::unordered_map<std::string, std::shared_ptr<Pending>> pending;
  std::function<void(const Reply&)> listener;
  std::optional<SubscriptionId> subscription;
  std::size_t dropped = 0;

  Impl(ClientOptions o, Transport& t, Executor& e)
      : options(std::move(o)), transport(t), executor(e), models(options.models) {
    rng = options.seed != 0
              ? options.seed
              : (static_cast<std::uint64_t>(std::random_device{}()) << 32) ^ std::random_device{}();
  }

  void handle_envelope(const Envelope& env) {
    if (!options.track_models && !listener) {
      // Cheap path: only replies to our own commands matter.
      if (!env.correlation_id || pending.find(*env.correlation_id) == pending.end()) return;
    }
    auto reply = decode_reply(env);
    if (!reply) {
      ++dropped;
      spdlog::debug("client {}: dropped an invalid reply on {}: {}", options.name, env.routing_key,
                    reply.error().message);
      return;
    }
    handle_reply(std::move(*reply));
  }

  void handle_reply(Reply reply) {
    if (options.track_models) models.update(reply, executor.now());
    if (listener) listener(reply);
    if (!reply.command_id) return;
    auto it = pending.find(*reply.command_id);
    if (it == pending.end()) return;
    std::shared_ptr<Pending> p = it->second;
    const MessageCode code = reply.code;
    p->result.replies.push_back(std::move(reply));
    if (p->on_reply) p->on_reply(p->result.replies.back());
    if (auto st = status_for_code(code)) p->result.status = *st;
    if (is_terminal(code)) end(*p);
  }

  // Ends a command: forgets it, then calls its callback with the result.
  void end(Pending& p) {
    if (p.timer != 0) executor.clock().cancel(p.timer);
    std::function<void(CommandResult)> callback = std::move(p.callback);
    CommandResult result = std::move(p.result);
    pending.erase(result.command.command_id);
    gate->pending.store(pending.size());
    if (callback) callback(std::move(result));
  }

  // The time limit passed (timed_out) or the awaiting coroutine was cancelled.
  void abandon(const std::string& command_id, bool timed_out) {
    auto it = pending.find(command_id);
    if (it == pending.end()) return;
    std::shared_ptr<Pending> p = it->second;
    if (timed_out) p->timer = 0;
    p->result.status = timed_out ? CommandStatus::kTimedOut : CommandStatus::kCancelled;
    p->result.timed_out = timed_out;
    end(*p);
  }

  // CLU's fake reply for a command that could not be delivered (client.py _publish_message).
  void fail_locally(const std::string& command_id, const std::string& error) {
    auto it = pending.find(command_id);
    if (it == pending.end()) return;
    Reply fake = make_reply(it->second->result.command, it->second->result.command.consumer_id,
                            MessageCode::kFailed, Json{{"error", error}});
    fake.timestamp_s = unix_seconds(executor.now());
    handle_reply(std::move(fake));
  }

  void connection_state(ConnectionState state, const std::string& reason) {
    if (state != ConnectionState::kDisconnected && state != ConnectionState::kClosed) return;
    std::vector<std::string> ids;
    for (const auto& [id, p] : pending) ids.push_back(id);
    for (const std::string& id : ids) {
      fail_locally(
          id, "Lost the connection to the broker while the command was running (" + reason + ").");
    }
  }

  // Registers a command (its callback is set by the caller).
  std::shared_ptr<Pending> begin(std::string consumer, std::string command_string, SendOptions o) {
    auto p = std::make_shared<Pending>();
    p->link = link;
    Command& c = p->result.command;
    c.command_id = o.command_id.empty() ? make_uuid4(rng) : std::move(o.command_id);
    if (o.commander_id.empty()) {
      c.commander_id.reserve(options.name.size() + 1 + consumer.size());
      c.commander_id = options.name;
      c.commander_id += '.';
      c.commander_id += consumer;
    } else {
      c.commander_id = std::move(o.commander_id);
    }
    c.consumer_id = std::move(consumer);
    c.command_string = std::move(command_string);
    c.internal = o.internal;
    c.write_to_log = o.write_to_log;
    p->result.status = CommandStatus::kRunning;
    p->on_reply = std::move(o.on_reply);
    pending.insert_or_assign(c.command_id, p);
    gate->pending.store(pending.size());
    return p;
  }

  // Publishes p's command; a failure (on whatever thread the transport reports it) comes back to
  // the executor as CLU's fake `f` reply. The handler holds one weak reference (no allocation)
  // and reads only p's link off the executor thread (set before, never changed); the command
  // id is read on the executor thread, where the command may meanwhile have ended.
  void publish(const std::shared_ptr<Pending>& p) {
    transport.publish(
        encode_command(p->result.command, options.name),
        [weak = std::weak_ptr<Pending>(p)](core::Status s) {
          if (s) return;
          auto pending = weak.lock();
          if (!pending) return;
          pending->link->guard->post([weak, err = s.error()] {
            auto p = weak.lock();
            if (!p) return;  // already ended
            auto impl = p->link->impl.lock();
            if (!impl) return;
            const std::string text = err.code == core::ErrorCode::kNotFound
                                         ? err.message
                                         : "Failed sending the command: " + err.message;
            const std::string id = p->result.command.command_id;  // end() moves the result
            impl->fail_locally(id, text);
          });
        });
  }

  // Sends a command; `done` runs on the executor thread when it ends, from the handler of its
  // final reply (or of the time limit, a routing failure, a lost connection).
  std::shared_ptr<Pending> send(std::string consumer, std::string command_string, SendOptions o,
                                std::function<void(CommandResult)> done) {
    const std::optional<double> time_limit_s = o.time_limit_s;
    std::shared_ptr<Pending> p =
        begin(std::move(consumer), std::move(command_string), std::move(o));
    p->callback = std::move(done);
    if (time_limit_s && *time_limit_s > 0) {
      p->timer = executor.clock().schedule_after(
          seconds(*time_limit_s),
          [impl_weak = link->impl, guard = link->guard, id = p->result.command.command_id] {
            guard->post([impl_weak, id] {
              if (auto impl = impl_weak.lock()) impl->abandon(id, true);
            });
          });
    }
    publish(p);
    return p;
  }
};

namespace {

// The awaitable send_command's initiation: the coroutine's completion handler becomes the
// pending command's callback, posted (never resumed inside a reply handler); a cancellation of
// the awaiting coroutine (a command's --stop or time-out) ends the command as kCancelled.
struct SendInitiation {
  std::shared_ptr<Client::Impl> impl;
  std::string consumer;
  std::string command_string;
  SendOptions options;

  template <class Handler>
  void operator()(Handler handler) {
    struct Waiter {
      Handler handler;
      asio::cancellation_slot slot;
      bool ended = false;
    };
    auto slot = asio::get_associated_cancellation_slot(handler);
    auto w = std::make_shared<Waiter>(Waiter{std::move(handler), slot});
    std::shared_ptr<Pending> p = impl->send(
        std::move(consumer), std::move(command_string), std::move(options), [w](CommandResult r) {
          w->ended = true;
          if (w->slot.is_connected()) w->slot.clear();
          auto ex = asio::get_associated_executor(w->handler);
          asio::post(ex, [w, r = std::move(r)]() mutable { w->handler(std::move(r)); });
        });
    if (slot.is_connected() && !w->ended) {
      // Posted, so the slot's handler is not cleared (destroyed) while it runs.
      slot.assign([link = impl->link, id = p->result.command.command_id](asio::cancellation_type) {
        link->guard->post([impl_weak = link->impl, id] {
          if (auto i = impl_weak.lock()) i->abandon(id, false);
        });
      });
    }
  }
};

}  // namespace

core::Result<std::unique_ptr<Client>> Client::create(ClientOptions options, Transport& transport,
                                                     Executor& executor) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  auto impl = std::make_shared<Impl>(std::move(options), transport, executor);
  impl->link = std::make_shared<ClientLink>(ClientLink{impl, executor.guard()});
  impl->gate->wants_all.store(impl->options.track_models);
  if (impl->options.watch_connection) {
    std::weak_ptr<Impl> weak = impl;
    auto guard = executor.guard();
    transport.set_state_handler([weak, guard](ConnectionState s, const std::string& reason) {
      guard->post([weak, s, reason] {
        if (auto i = weak.lock()) i->connection_state(s, reason);
      });
    });
  }
  return std::unique_ptr<Client>(new Client(std::move(impl)));
}

Client::~Client() {
  if (impl_->subscription) impl_->transport.unbind(*impl_->subscription);
  if (impl_->options.watch_connection) impl_->transport.set_state_handler({});
  // Running commands end as kCancelled, their callbacks (and awaiting coroutines) posted, so
  // none runs inside this destructor.
  auto pending = std::move(impl_->pending);
  impl_->pending.clear();
  impl_->gate->pending.store(0);
  for (auto& [id, p] : pending) {
    if (p->timer != 0) impl_->executor.clock().cancel(p->timer);
    p->result.status = CommandStatus::kCancelled;
    if (!p->callback) continue;
    impl_->executor.post([p] { p->callback(std::move(p->result)); });
  }
}

void Client::start(std::function<void(core::Status)> done) {
  std::weak_ptr<Impl> weak = impl_;
  auto shared_done = std::make_shared<std::function<void(core::Status)>>(std::move(done));
  auto id = bind_on_executor(
      impl_->transport, impl_->executor,
      replies_queue(impl_->options.name, impl_->options.own_replies_only),
      [gate = impl_->gate](const Envelope&) {
        return gate->wants_all.load() || gate->pending.load() > 0;
      },
      [weak](const Envelope& env) {
        if (auto i = weak.lock()) i->handle_envelope(env);
      },
      [shared_done](core::Status s) {
        if (*shared_done) (*shared_done)(s);
      });
  if (!id) {
    impl_->executor.post([shared_done, e = id.error()] {
      if (*shared_done) (*shared_done)(tl::unexpected(e));
    });
    return;
  }
  impl_->subscription = *id;
}

asio::awaitable<core::Status> Client::start(double time_limit_s) {
  auto op = await_started(
      impl_->executor, [this](std::function<void(core::Status)> done) { start(std::move(done)); },
      time_limit_s, "client " + impl_->options.name + ": the replies queue was not bound");
  core::Status s = co_await std::move(op);
  co_return s;
}

asio::awaitable<CommandResult> Client::send_command(std::string consumer,
                                                    std::string command_string,
                                                    SendOptions options) {
  // No coroutine of its own: the initiation runs when the result is awaited.
  return asio::async_initiate<const asio::use_awaitable_t<>&, void(CommandResult)>(
      SendInitiation{impl_, std::move(consumer), std::move(command_string), std::move(options)},
      asio::use_awaitable);
}

void Client::send_command(std::string consumer, std::string command_string, SendOptions options,
                          std::function<void(CommandResult)> done) {
  impl_->send(std::move(consumer), std::move(command_string), std::move(options), std::move(done));
}

asio::awaitable<core::Status> Client::load_schema(std::string actor, double time_limit_s) {
  SendOptions o;
  o.internal = true;
  o.time_limit_s = time_limit_s;
  auto op = send_command(actor, "get_schema", o);
  CommandResult r = co_await std::move(op);
  if (!r.ok()) {
    co_return core::fail(r.timed_out ? core::ErrorCode::kTimeout : core::ErrorCode::kUnavailable,
                         "Failed getting schema for " + actor + ": " + r.error_text());
  }
  const Json* s = r.keyword("schema");
  if (s == nullptr || !s->is_string()) {
    co_return core::fail(core::ErrorCode::kParse, actor + " did not reply with a model.");
  }
  auto parsed = parse_json(s->get<std::string>());
  if (!parsed) co_return tl::unexpected(parsed.error());
  KeywordModel* m = impl_->models.model(actor);
  if (m != nullptr) m->set_schema(*parsed);
  co_return core::ok();
}

ModelSet& Client::models() {
  return impl_->models;
}
void Client::set_reply_listener(std::function<void(const Reply&)> listener) {
  impl_->listener = std::move(listener);
  impl_->gate->wants_all.store(impl_->options.track_models || impl_->listener != nullptr);
}
void Client::on_connection_state(ConnectionState state, const std::string& reason) {
  impl_->connection_state(state, reason);
}
const std::string& Client::name() const {
  return impl_->options.name;
}
std::size_t Client::dropped() const {
  return impl_->dropped;
}
std::size_t Client::running() const {
  return impl_->pending.size();
}

}  // namespace lvmagp::actor
