#include "actor/amqp_transport.hpp"

#include <amqp.h>
#include <amqp_tcp_socket.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

namespace lvmagp::actor {

using core::ErrorCode;

// ---------------------------------------------------------------------------------------------
// URLs

namespace {

core::Result<std::string> percent_decode(std::string_view s, std::string_view what) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '%') {
      out.push_back(s[i]);
      continue;
    }
    auto hex = [](char c) -> int {
      if (c >= '0' && c <= '9') return c - '0';
      if (c >= 'a' && c <= 'f') return c - 'a' + 10;
      if (c >= 'A' && c <= 'F') return c - 'A' + 10;
      return -1;
    };
    if (i + 2 >= s.size()) {
      return core::fail(ErrorCode::kInvalidArgument,
                        "AMQP URL: truncated %-escape in the " + std::string(what));
    }
    const int hi = hex(s[i + 1]);
    const int lo = hex(s[i + 2]);
    if (hi < 0 || lo < 0) {
      return core::fail(ErrorCode::kInvalidArgument,
                        "AMQP URL: bad %-escape in the " + std::string(what));
    }
    out.push_back(static_cast<char>(hi * 16 + lo));
    i += 2;
  }
  return out;
}

std::string percent_encode_vhost(std::string_view s) {
  std::string out;
  for (char c : s) {
    const bool plain =
        std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_' || c == '~';
    if (plain) {
      out.push_back(c);
    } else {
      static constexpr char kHex[] = "0123456789ABCDEF";
      out.push_back('%');
      out.push_back(kHex[(static_cast<unsigned char>(c) >> 4) & 0xF]);
      out.push_back(kHex[static_cast<unsigned char>(c) & 0xF]);
    }
  }
  return out;
}

}  // namespace

std::string AmqpUrl::redacted() const {
  return "amqp://" + user + ":***@" + host + ":" + std::to_string(port) + "/" +
         (vhost == "/" ? std::string() : percent_encode_vhost(vhost));
}

core::Result<AmqpUrl> parse_amqp_url(std::string_view url) {
  constexpr std::string_view kScheme = "amqp://";
  const std::string shown(url);
  if (url.substr(0, 8) == "amqps://") {
    return core::fail(ErrorCode::kInvalidArgument,
                      "AMQP URL '" + shown + "': amqps (TLS) is not supported; use amqp://");
  }
  if (url.substr(0, kScheme.size()) != kScheme) {
    return core::fail(ErrorCode::kInvalidArgument,
                      "AMQP URL '" + shown + "' does not start with amqp://");
  }
  AmqpUrl out;
  std::string_view rest = url.substr(kScheme.size());
  const std::size_t slash = rest.find('/');
  std::string_view authority = rest.substr(0, slash);
  std::string_view path = slash == std::string_view::npos ? "" : rest.substr(slash + 1);
  if (authority.find_first_of("?#") != std::string_view::npos ||
      path.find_first_of("?#") != std::string_view::npos) {
    return core::fail(ErrorCode::kInvalidArgument,
                      "AMQP URL has query or fragment parts, which are not supported");
  }
  if (const std::size_t at = authority.rfind('@'); at != std::string_view::npos) {
    std::string_view userinfo = authority.substr(0, at);
    authority = authority.substr(at + 1);
    const std::size_t colon = userinfo.find(':');
    auto user = percent_decode(userinfo.substr(0, colon), "user name");
    if (!user) return tl::unexpected(user.error());
    out.user = *user;
    if (colon != std::string_view::npos) {
      auto pass = percent_decode(userinfo.substr(colon + 1), "password");
      if (!pass) return tl::unexpected(pass.error());
      out.password = *pass;
    }
  }
  std::string_view host = authority;
  std::string_view port;
  if (!authority.empty() && authority.front() == '[') {  // [IPv6]:port
    const std::size_t close = authority.find(']');
    if (close == std::string_view::npos) {
      return core::fail(ErrorCode::kInvalidArgument,
                        "AMQP URL '" + out.redacted() + "': unterminated [IPv6] host");
    }
    host = authority.substr(1, close - 1);
    std::string_view after = authority.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':') {
        return core::fail(ErrorCode::kInvalidArgument, "AMQP URL: junk after the [IPv6] host");
      }
      port = after.substr(1);
    }
  } else if (const std::size_t colon = authority.rfind(':'); colon != std::string_view::npos) {
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
  }
  if (!host.empty()) {
    auto h = percent_decode(host, "host");
    if (!h) return tl::unexpected(h.error());
    out.host = *h;
  }
  if (!port.empty()) {
    int p = 0;
    for (char c : port) {
      if (c < '0' || c > '9' || p > 65535) {
        p = -1;
        break;
      }
      p = p * 10 + (c - '0');
    }
    if (p < 1 || p > 65535) {
      return core::fail(ErrorCode::kInvalidArgument,
                        "AMQP URL port '" + std::string(port) + "' is not in [1, 65535]");
    }
    out.port = p;
  }
  auto vhost = percent_decode(path, "vhost");
  if (!vhost) return tl::unexpected(vhost.error());
  out.vhost = vhost->empty() ? "/" : *vhost;
  return out;
}

core::Result<AmqpUrl> resolve_amqp_url(std::string_view url) {
  if (!url.empty()) return parse_amqp_url(url);
  const char* env = std::getenv("LVMAGP_AMQP_URL");
  if (env != nullptr && *env != '\0') {
    auto parsed = parse_amqp_url(env);
    if (!parsed) {
      return core::fail(parsed.error().code, "LVMAGP_AMQP_URL: " + parsed.error().message);
    }
    return parsed;
  }
  return AmqpUrl{};
}

double default_backoff_s(int attempt) {
  const int n = std::clamp(attempt, 1, 30);
  return std::min(5.0, 0.1 * std::ldexp(1.0, n - 1));
}

core::Status AmqpOptions::validate() const {
  auto bad = [](std::string msg) {
    return core::Status(core::fail(ErrorCode::kInvalidArgument, std::move(msg)));
  };
  if (clock == nullptr) return bad("AmqpOptions.clock is null; a clock is required");
  if (heartbeat_s < 0 || heartbeat_s > 65535) {
    return bad("AmqpOptions.heartbeat_s = " + std::to_string(heartbeat_s) +
               " is not in [0, 65535]");
  }
  if (!(connect_timeout_s > 0) || !std::isfinite(connect_timeout_s)) {
    return bad("AmqpOptions.connect_timeout_s = " + std::to_string(connect_timeout_s) +
               " must be finite and > 0");
  }
  if (!(rpc_timeout_s > 0) || !std::isfinite(rpc_timeout_s)) {
    return bad("AmqpOptions.rpc_timeout_s = " + std::to_string(rpc_timeout_s) +
               " must be finite and > 0");
  }
  if (prefetch_count < 0 || prefetch_count > 65535) {
    return bad("AmqpOptions.prefetch_count = " + std::to_string(prefetch_count) +
               " is not in [0, 65535]");
  }
  if (frame_max < 4096) {
    return bad("AmqpOptions.frame_max = " + std::to_string(frame_max) +
               " is below AMQP's minimum of 4096");
  }
  if (!backoff) return bad("AmqpOptions.backoff is empty");
  return core::ok();
}

// ---------------------------------------------------------------------------------------------
// Field tables <-> rabbitmq-c

namespace {

amqp_bytes_t bytes_of(const std::string& s) {
  amqp_bytes_t b;
  b.len = s.size();
  b.bytes = const_cast<char*>(s.data());
  return b;
}

std::string string_of(amqp_bytes_t b) {
  return b.len == 0 ? std::string() : std::string(static_cast<const char*>(b.bytes), b.len);
}

amqp_table_t encode_table(const FieldTable& table, amqp_pool_t* pool);

amqp_field_value_t encode_value(const FieldValue& value, amqp_pool_t* pool) {
  amqp_field_value_t out;
  std::memset(&out, 0, sizeof(out));
  struct Visitor {
    amqp_field_value_t& out;
    amqp_pool_t* pool;
    void operator()(Void) { out.kind = AMQP_FIELD_KIND_VOID; }
    void operator()(bool b) {
      out.kind = AMQP_FIELD_KIND_BOOLEAN;
      out.value.boolean = b ? 1 : 0;
    }
    void operator()(std::int64_t i) {
      out.kind = AMQP_FIELD_KIND_I64;
      out.value.i64 = i;
    }
    void operator()(double d) {
      out.kind = AMQP_FIELD_KIND_F64;
      out.value.f64 = d;
    }
    void operator()(const std::string& s) {
      out.kind = AMQP_FIELD_KIND_UTF8;
      out.value.bytes = bytes_of(s);
    }
    void operator()(const FieldArray& a) {
      out.kind = AMQP_FIELD_KIND_ARRAY;
      out.value.array.num_entries = static_cast<int>(a.size());
      out.value.array.entries = static_cast<amqp_field_value_t*>(
          amqp_pool_alloc(pool, sizeof(amqp_field_value_t) * std::max<std::size_t>(a.size(), 1)));
      for (std::size_t i = 0; i < a.size(); ++i) {
        out.value.array.entries[i] = encode_value(a[i], pool);
      }
    }
    void operator()(const FieldTable& t) {
      out.kind = AMQP_FIELD_KIND_TABLE;
      out.value.table = encode_table(t, pool);
    }
  };
  std::visit(Visitor{out, pool}, value.variant());
  return out;
}

amqp_table_t encode_table(const FieldTable& table, amqp_pool_t* pool) {
  amqp_table_t out;
  out.num_entries = static_cast<int>(table.size());
  out.entries = static_cast<amqp_table_entry_t*>(
      amqp_pool_alloc(pool, sizeof(amqp_table_entry_t) * std::max<std::size_t>(table.size(), 1)));
  std::size_t i = 0;
  for (const Field& f : table.fields()) {
    out.entries[i].key = bytes_of(f.name);
    out.entries[i].value = encode_value(f.value, pool);
    ++i;
  }
  return out;
}

FieldTable decode_table(const amqp_table_t& table);

FieldValue decode_value(const amqp_field_value_t& v) {
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  switch (v.kind) {
    case AMQP_FIELD_KIND_BOOLEAN:
      return FieldValue(v.value.boolean != 0);
    case AMQP_FIELD_KIND_I8:
      return FieldValue(static_cast<long long>(v.value.i8));
    case AMQP_FIELD_KIND_U8:
      return FieldValue(static_cast<long long>(v.value.u8));
    case AMQP_FIELD_KIND_I16:
      return FieldValue(static_cast<long long>(v.value.i16));
    case AMQP_FIELD_KIND_U16:
      return FieldValue(static_cast<long long>(v.value.u16));
    case AMQP_FIELD_KIND_I32:
      return FieldValue(static_cast<long long>(v.value.i32));
    case AMQP_FIELD_KIND_U32:
      return FieldValue(static_cast<long long>(v.value.u32));
    case AMQP_FIELD_KIND_I64:
      return FieldValue(static_cast<long long>(v.value.i64));
    case AMQP_FIELD_KIND_U64:
    case AMQP_FIELD_KIND_TIMESTAMP:
      return FieldValue(static_cast<long long>(std::min(v.value.u64, kMax)));
    case AMQP_FIELD_KIND_F32:
      return FieldValue(static_cast<double>(v.value.f32));
    case AMQP_FIELD_KIND_F64:
      return FieldValue(v.value.f64);
    case AMQP_FIELD_KIND_DECIMAL:
      return FieldValue(static_cast<double>(v.value.decimal.value) /
                        std::pow(10.0, v.value.decimal.decimals));
    case AMQP_FIELD_KIND_UTF8:
    case AMQP_FIELD_KIND_BYTES:
      return FieldValue(string_of(v.value.bytes));
    case AMQP_FIELD_KIND_ARRAY: {
      FieldArray a;
      a.reserve(static_cast<std::size_t>(std::max(v.value.array.num_entries, 0)));
      for (int i = 0; i < v.value.array.num_entries; ++i) {
        a.push_back(decode_value(v.value.array.entries[i]));
      }
      return FieldValue(std::move(a));
    }
    case AMQP_FIELD_KIND_TABLE:
      return FieldValue(decode_table(v.value.table));
    case AMQP_FIELD_KIND_VOID:
    default:
      return FieldValue(Void{});
  }
}

FieldTable decode_table(const amqp_table_t& table) {
  FieldTable out;
  if (table.num_entries > 0) out.reserve(static_cast<std::size_t>(table.num_entries));
  for (int i = 0; i < table.num_entries; ++i) {
    out.append(string_of(table.entries[i].key), decode_value(table.entries[i].value));
  }
  return out;
}

timeval to_timeval(double s) {
  timeval tv;
  tv.tv_sec = static_cast<time_t>(s);
  tv.tv_usec = static_cast<suseconds_t>((s - static_cast<double>(tv.tv_sec)) * 1e6);
  return tv;
}

core::Duration to_duration(double s) {
  return std::chrono::duration_cast<core::Duration>(
      std::chrono::duration<double>(std::max(0.0, s)));
}

// The eventfd that wakes the I/O thread, plus the flags the clock timers set. Shared with the
// timer callbacks so they stay valid if they fire after the transport is gone.
struct Waker {
  int fd = -1;
  std::atomic<bool> retry_due{true};
  std::atomic<bool> tick_due{false};
  Waker() : fd(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}
  ~Waker() {
    if (fd >= 0) ::close(fd);
  }
  void wake() const {
    const std::uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(fd, &one, sizeof(one));
  }
  void drain() const {
    std::uint64_t v = 0;
    [[maybe_unused]] ssize_t n = ::read(fd, &v, sizeof(v));
  }
};

// Outcome of a synchronous AMQP method.
struct RpcOutcome {
  enum Kind { kOk, kChannelClosed, kConnectionLost } kind = kOk;
  int reply_code = 0;  // AMQP reply code for channel/connection close (405 RESOURCE_LOCKED ...)
  std::string message;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// The I/O side

struct AmqpTransport::Impl {
  struct Sub {
    QueueSpec spec;
    DeliveryHandler handler;
    StatusHandler on_bound;  // pending until the first successful declaration
    std::string consumer_tag;
    bool declared = false;
    bool ever_bound = false;  // declared at least once: a later refusal is retried, not dropped
  };
  struct Pending {
    std::uint64_t tag = 0;
    std::string exchange;
    std::string routing_key;
    std::optional<std::string> correlation_id;
    bool returned = false;
    StatusHandler done;
  };

  AmqpOptions opt;
  AmqpUrl url;
  std::shared_ptr<Waker> waker = std::make_shared<Waker>();

  // Shared with the callers (guarded by m).
  std::mutex m;
  std::vector<std::function<void()>> tasks;
  bool accepting = true;
  std::set<std::string> queue_names;
  std::atomic<bool> close_requested{false};
  std::atomic<ConnectionState> st{ConnectionState::kConnecting};
  std::atomic<std::uint64_t> attempts{0};
  std::atomic<std::uint64_t> successes{0};
  std::atomic<SubscriptionId> next_sub{0};
  std::mutex join_m;
  std::thread thread;
  std::thread::id io_id;

  // The connection lock: the I/O thread holds it whenever it is not asleep in poll(), so a
  // publish from another thread may use the connection itself while the I/O thread sleeps
  // (publish_inline), instead of waking it with a task. `io_owner` is the thread holding it, so
  // a publish from inside a handler (which runs under the lock) never locks it twice.
  std::mutex io_m;
  std::atomic<std::thread::id> io_owner{};

  // I/O thread only (or the holder of io_m).
  amqp_connection_state_t conn = nullptr;
  amqp_channel_t channel = 0;
  bool connected = false;
  bool closing = false;
  int failures = 0;
  std::map<SubscriptionId, Sub> subs;
  std::unordered_map<std::string, SubscriptionId> by_tag;
  std::deque<Pending> pending;
  std::uint64_t next_tag = 0;
  StateHandler state_handler;
  core::TimerId retry_timer = 0;
  core::TimerId tick_timer = 0;
  amqp_pool_t pool;

  Impl() { init_amqp_pool(&pool, 4096); }
  ~Impl() { empty_amqp_pool(&pool); }

  // -- posting -------------------------------------------------------------------------------

  // Bodies up to this size may be published on the caller's thread (a larger one could block
  // it on a full socket buffer; the I/O thread writes those).
  static constexpr std::size_t kInlinePublishBytes = 64 * 1024;
  // Times one channel set-up declares sdss_exchange again after it vanished (see setup_channel).
  static constexpr int kMaxExchangeRedeclares = 5;

  // Publishes on the calling thread when the I/O thread is asleep in poll() and nothing is
  // queued before this message (so publishes keep their order); false: post a task instead.
  // Saves the hand-off to the I/O thread (an eventfd wake-up and a thread switch) per message.
  bool publish_inline(const Envelope& e, const StatusHandler& done) {
    if (e.body.size() > kInlinePublishBytes) return false;
    if (io_owner.load() == std::this_thread::get_id()) return false;  // inside a handler
    std::unique_lock io(io_m, std::try_to_lock);
    if (!io.owns_lock()) return false;
    {
      std::lock_guard lock(m);
      if (!accepting || !tasks.empty()) return false;
    }
    if (closing || !connected) return false;
    io_owner.store(std::this_thread::get_id());
    do_publish(e, done, /*inline_call=*/true);
    // rabbitmq-c may read incoming frames while it writes (when the socket would block); the
    // poll() of the I/O thread would not see bytes already taken off the socket: wake it.
    const bool buffered =
        conn != nullptr && (amqp_frames_enqueued(conn) || amqp_data_in_buffer(conn));
    io_owner.store(std::thread::id{});
    io.unlock();
    if (buffered) waker->wake();
    return true;
  }

  // Queues `task` for the I/O thread; false (task untouched) once the thread has shut down.
  bool post(std::function<void()>& task) {
    bool was_empty = false;
    {
      std::lock_guard lock(m);
      if (!accepting) return false;
      was_empty = tasks.empty();
      tasks.push_back(std::move(task));
    }
    if (was_empty) waker->wake();
    return true;
  }

  void run_tasks() {
    std::vector<std::function<void()>> batch;
    {
      std::lock_guard lock(m);
      batch.swap(tasks);
    }
    for (auto& t : batch) t();
  }

  // -- state -----------------------------------------------------------------------------------

  void set_state(ConnectionState s, const std::string& reason) {
    const ConnectionState old = st.exchange(s);
    if (old == s) return;
    if (state_handler) state_handler(s, reason);
  }

  static void call(const StatusHandler& h, core::Status s) {
    if (h) h(std::move(s));
  }

  void release_name(const std::string& name) {
    std::lock_guard lock(m);
    queue_names.erase(name);
  }

  // -- rabbitmq-c helpers ------------------------------------------------------------------

  RpcOutcome check_rpc(const char* what) {
    const amqp_rpc_reply_t r = amqp_get_rpc_reply(conn);
    RpcOutcome out;
    switch (r.reply_type) {
      case AMQP_RESPONSE_NORMAL:
        return out;
      case AMQP_RESPONSE_NONE:
        out.kind = RpcOutcome::kConnectionLost;
        out.message = std::string(what) + ": no reply from the broker";
        return out;
      case AMQP_RESPONSE_LIBRARY_EXCEPTION:
        out.kind = RpcOutcome::kConnectionLost;
        out.message = std::string(what) + ": " + amqp_error_string2(r.library_error);
        return out;
      case AMQP_RESPONSE_SERVER_EXCEPTION:
        if (r.reply.id == AMQP_CHANNEL_CLOSE_METHOD) {
          const auto* c = static_cast<const amqp_channel_close_t*>(r.reply.decoded);
          out.kind = RpcOutcome::kChannelClosed;
          out.reply_code = c->reply_code;
          out.message = std::string(what) +
                        ": the broker closed the channel: " + std::to_string(c->reply_code) + " " +
                        string_of(c->reply_text);
          amqp_channel_close_ok_t ok;
          std::memset(&ok, 0, sizeof(ok));
          amqp_send_method(conn, channel, AMQP_CHANNEL_CLOSE_OK_METHOD, &ok);
          return out;
        }
        if (r.reply.id == AMQP_CONNECTION_CLOSE_METHOD) {
          const auto* c = static_cast<const amqp_connection_close_t*>(r.reply.decoded);
          out.kind = RpcOutcome::kConnectionLost;
          out.reply_code = c->reply_code;
          out.message = std::string(what) +
                        ": the broker closed the connection: " + std::to_string(c->reply_code) +
                        " " + string_of(c->reply_text);
          amqp_connection_close_ok_t ok;
          std::memset(&ok, 0, sizeof(ok));
          amqp_send_method(conn, 0, AMQP_CONNECTION_CLOSE_OK_METHOD, &ok);
          return out;
        }
        out.kind = RpcOutcome::kConnectionLost;
        out.message =
            std::string(what) + ": unexpected broker method " + amqp_method_name(r.reply.id);
        return out;
    }
    out.kind = RpcOutcome::kConnectionLost;
    out.message = std::string(what) + ": unknown reply";
    return out;
  }

  // Declares, binds and consumes one queue on the current channel.
  RpcOutcome declare(Sub& sub) {
    const std::string& q = sub.spec.name;
    amqp_queue_declare(conn, channel, bytes_of(q), /*passive=*/0, /*durable=*/0,
                       sub.spec.exclusive ? 1 : 0, /*auto_delete=*/0, amqp_empty_table);
    if (auto r = check_rpc(("queue.declare " + q).c_str()); r.kind != RpcOutcome::kOk) return r;
    const std::string exchange(kCluExchange);
    for (const std::string& key : sub.spec.binding_keys) {
      amqp_queue_bind(conn, channel, bytes_of(q), bytes_of(exchange), bytes_of(key),
                      amqp_empty_table);
      if (auto r = check_rpc(("queue.bind " + q + " " + key).c_str()); r.kind != RpcOutcome::kOk) {
        return r;
      }
    }
    amqp_basic_consume_ok_t* ok = amqp_basic_consume(conn, channel, bytes_of(q), amqp_empty_bytes,
                                                     /*no_local=*/0, /*no_ack=*/0,
                                                     /*exclusive=*/0, amqp_empty_table);
    if (auto r = check_rpc(("basic.consume " + q).c_str()); r.kind != RpcOutcome::kOk) return r;
    sub.consumer_tag = string_of(ok->consumer_tag);
    sub.declared = true;
    return {};
  }

  // Opens a fresh channel and declares everything on it. Subscriptions the broker refuses
  // (exclusive queue held by another connection) are dropped and their on_bound fails.
  RpcOutcome setup_channel() {
    // sdss_exchange is auto-delete (as CLU declares it): a client that leaves with the last
    // binding deletes it between our declare and our bind (404 NOT_FOUND). Declaring it again
    // on a new channel is the cure; a few rounds, since clients may keep leaving.
    int exchange_vanished = 0;
    for (int round = 0; round <= static_cast<int>(subs.size()) + 1 + exchange_vanished; ++round) {
      by_tag.clear();
      for (auto& [id, sub] : subs) sub.declared = false;
      channel = static_cast<amqp_channel_t>(channel % 2000 + 1);
      amqp_channel_open(conn, channel);
      if (auto r = check_rpc("channel.open"); r.kind != RpcOutcome::kOk) {
        return r.kind == RpcOutcome::kChannelClosed
                   ? RpcOutcome{RpcOutcome::kConnectionLost, 0, r.message}
                   : r;
      }
      next_tag = 0;
      bool retry = false;
      auto step = [&](RpcOutcome r) {
        if (r.kind == RpcOutcome::kChannelClosed) r.kind = RpcOutcome::kConnectionLost;
        return r;
      };
      amqp_basic_qos(conn, channel, 0, static_cast<std::uint16_t>(opt.prefetch_count), 0);
      if (auto r = step(check_rpc("basic.qos")); r.kind != RpcOutcome::kOk) return r;
      amqp_confirm_select(conn, channel);
      if (auto r = step(check_rpc("confirm.select")); r.kind != RpcOutcome::kOk) return r;
      const std::string exchange(kCluExchange);
      const std::string type = "topic";
      amqp_exchange_declare(conn, channel, bytes_of(exchange), bytes_of(type), /*passive=*/0,
                            /*durable=*/0, /*auto_delete=*/1, /*internal=*/0, amqp_empty_table);
      if (auto r = step(check_rpc("exchange.declare sdss_exchange")); r.kind != RpcOutcome::kOk) {
        return r;
      }
      for (auto it = subs.begin(); it != subs.end(); ++it) {
        RpcOutcome r = declare(it->second);
        if (r.kind == RpcOutcome::kConnectionLost) return r;
        if (r.kind == RpcOutcome::kChannelClosed && r.reply_code == AMQP_NOT_FOUND &&
            exchange_vanished < kMaxExchangeRedeclares) {
          ++exchange_vanished;
          retry = true;
          break;
        }
        if (r.kind == RpcOutcome::kChannelClosed) {
          if (it->second.ever_bound) {
            // Our own queue, refused after a reconnection: most likely the broker has not yet
            // dropped our previous connection (405 RESOURCE_LOCKED). Keep the subscription and
            // retry the whole connection with backoff.
            return {RpcOutcome::kConnectionLost, r.reply_code,
                    "re-declaring queue '" + it->second.spec.name + "': " + r.message};
          }
          drop_refused(it, r);
          retry = true;  // the channel is gone: start again on a new one
          break;
        }
        by_tag[it->second.consumer_tag] = it->first;
      }
      if (!retry) return {};
    }
    return {RpcOutcome::kConnectionLost, 0, "could not set up a channel"};
  }

  void drop_refused(std::map<SubscriptionId, Sub>::iterator it, const RpcOutcome& r) {
    StatusHandler h = std::move(it->second.on_bound);
    const std::string name = it->second.spec.name;
    subs.erase(it);
    release_name(name);
    const ErrorCode code = r.reply_code == AMQP_RESOURCE_LOCKED  ? ErrorCode::kBusy
                           : r.reply_code == AMQP_ACCESS_REFUSED ? ErrorCode::kUnavailable
                                                                 : ErrorCode::kInvalidArgument;
    std::string msg = r.reply_code == AMQP_RESOURCE_LOCKED
                          ? "cannot create queue '" + name +
                                "': it is held by another connection (another instance of the "
                                "same actor is running?): " +
                                r.message
                          : r.message;
    call(h, core::fail(code, std::move(msg)));
  }

  // -- connection lifecycle ------------------------------------------------------------------

  void schedule_retry() {
    ++failures;
    const double delay = opt.backoff(failures);
    std::shared_ptr<Waker> w = waker;
    retry_timer = opt.clock->schedule_after(to_duration(delay), [w] {
      w->retry_due.store(true);
      w->wake();
    });
  }

  void schedule_tick() {
    if (opt.heartbeat_s <= 0) return;
    std::shared_ptr<Waker> w = waker;
    tick_timer = opt.clock->schedule_after(to_duration(opt.heartbeat_s / 2.0), [w] {
      w->tick_due.store(true);
      w->wake();
    });
  }

  void destroy_connection() {
    if (conn != nullptr) {
      amqp_destroy_connection(conn);
      conn = nullptr;
    }
  }

  void connect() {
    attempts.fetch_add(1);
    const std::string where = url.redacted();
    auto failed = [&](const std::string& why) {
      destroy_connection();
      schedule_retry();  // first, so whoever sees the state change also sees the timer
      set_state(ConnectionState::kDisconnected, "cannot connect to " + where + ": " + why);
    };
    conn = amqp_new_connection();
    if (conn == nullptr) return failed("out of memory");
    amqp_socket_t* sock = amqp_tcp_socket_new(conn);
    if (sock == nullptr) return failed("cannot create a socket");
    timeval ct = to_timeval(opt.connect_timeout_s);
    timeval rt = to_timeval(opt.rpc_timeout_s);
    int rc = amqp_socket_open_noblock(sock, url.host.c_str(), url.port, &ct);
    if (rc != AMQP_STATUS_OK) return failed(amqp_error_string2(rc));
    amqp_set_handshake_timeout(conn, &ct);
    amqp_set_rpc_timeout(conn, &rt);
    amqp_table_entry_t prop;
    amqp_table_t props{0, &prop};
    const std::string key = "connection_name";
    if (!opt.connection_name.empty()) {
      prop.key = bytes_of(key);
      prop.value.kind = AMQP_FIELD_KIND_UTF8;
      prop.value.value.bytes = bytes_of(opt.connection_name);
      props.num_entries = 1;
    }
    const amqp_rpc_reply_t login = amqp_login_with_properties(
        conn, url.vhost.c_str(), 0, opt.frame_max, opt.heartbeat_s, &props, AMQP_SASL_METHOD_PLAIN,
        url.user.c_str(), url.password.c_str());
    if (login.reply_type != AMQP_RESPONSE_NORMAL) {
      std::string why;
      if (login.reply_type == AMQP_RESPONSE_LIBRARY_EXCEPTION) {
        why = amqp_error_string2(login.library_error);
      } else if (login.reply_type == AMQP_RESPONSE_SERVER_EXCEPTION &&
                 login.reply.id == AMQP_CONNECTION_CLOSE_METHOD) {
        const auto* c = static_cast<const amqp_connection_close_t*>(login.reply.decoded);
        why = std::to_string(c->reply_code) + " " + string_of(c->reply_text);
      } else {
        why = "login failed";
      }
      return failed("login as '" + url.user + "' on vhost '" + url.vhost + "': " + why);
    }
    channel = 0;
    RpcOutcome r = setup_channel();
    if (r.kind != RpcOutcome::kOk) return failed(r.message);
    connected = true;
    failures = 0;
    successes.fetch_add(1);
    set_state(ConnectionState::kConnected, "connected to " + where);
    schedule_tick();
    report_bound();
  }

  void report_bound() {
    for (auto& [id, sub] : subs) {
      if (sub.declared) sub.ever_bound = true;
      if (sub.declared && sub.on_bound) {
        StatusHandler h = std::move(sub.on_bound);
        sub.on_bound = nullptr;
        h(core::ok());
      }
    }
  }

  void fail_pending(ErrorCode code, const std::string& why) {
    std::deque<Pending> failed;
    failed.swap(pending);
    for (Pending& p : failed) {
      call(p.done, core::fail(code, "message to '" + p.routing_key + "' not confirmed: " + why));
    }
  }

  void connection_lost(const std::string& why) {
    if (!connected) return;
    connected = false;
    destroy_connection();
    by_tag.clear();
    for (auto& [id, sub] : subs) sub.declared = false;
    if (tick_timer != 0) opt.clock->cancel(tick_timer);
    tick_timer = 0;
    waker->tick_due.store(false);
    set_state(ConnectionState::kDisconnected, "connection to " + url.redacted() + " lost: " + why);
    fail_pending(ErrorCode::kUnavailable, "connection lost (" + why + ")");
    failures = 0;
    schedule_retry();
  }

  // The broker closed our channel (e.g. a publish to an exchange that does not exist): fail
  // what was pending on it and carry on with a new channel.
  void channel_lost(const std::string& why) {
    fail_pending(ErrorCode::kUnavailable, "channel closed by the broker (" + why + ")");
    RpcOutcome r = setup_channel();
    if (r.kind != RpcOutcome::kOk) connection_lost(r.message);
  }

  // -- operations on the I/O thread ----------------------------------------------------------

  // `inline_call`: on a publisher's thread (publish_inline); a failed write then leaves the
  // connection's teardown (and its state handler) to the I/O thread, as every other change.
  void do_publish(const Envelope& e, const StatusHandler& done, bool inline_call = false) {
    if (!connected) {
      call(done, core::fail(ErrorCode::kUnavailable,
                            "cannot publish to '" + e.routing_key + "': not connected to " +
                                url.redacted() + " (" + std::string(to_string(st.load())) + ")"));
      return;
    }
    amqp_basic_properties_t props;
    std::memset(&props, 0, sizeof(props));
    if (e.content_type) {
      props._flags |= AMQP_BASIC_CONTENT_TYPE_FLAG;
      props.content_type = bytes_of(*e.content_type);
    }
    if (e.correlation_id) {
      props._flags |= AMQP_BASIC_CORRELATION_ID_FLAG;
      props.correlation_id = bytes_of(*e.correlation_id);
    }
    if (e.reply_to) {
      props._flags |= AMQP_BASIC_REPLY_TO_FLAG;
      props.reply_to = bytes_of(*e.reply_to);
    }
    if (e.message_id) {
      props._flags |= AMQP_BASIC_MESSAGE_ID_FLAG;
      props.message_id = bytes_of(*e.message_id);
    }
    if (e.timestamp_s) {
      props._flags |= AMQP_BASIC_TIMESTAMP_FLAG;
      props.timestamp = *e.timestamp_s;
    }
    if (!e.headers.empty()) {
      props._flags |= AMQP_BASIC_HEADERS_FLAG;
      props.headers = encode_table(e.headers, &pool);
    }
    const int rc = amqp_basic_publish(conn, channel, bytes_of(e.exchange), bytes_of(e.routing_key),
                                      /*mandatory=*/1, /*immediate=*/0, &props, bytes_of(e.body));
    recycle_amqp_pool(&pool);
    if (rc != AMQP_STATUS_OK) {
      const std::string why = amqp_error_string2(rc);
      call(done, core::fail(ErrorCode::kUnavailable,
                            "publish to '" + e.routing_key + "' failed: " + why));
      if (inline_call) {
        std::function<void()> lost = [this, why] { connection_lost(why); };
        post(lost);
      } else {
        connection_lost(why);
      }
      return;
    }
    pending.push_back(
        Pending{++next_tag, e.exchange, e.routing_key, e.correlation_id, false, done});
  }

  void do_bind(SubscriptionId id, QueueSpec spec, DeliveryHandler handler, StatusHandler on_bound) {
    Sub& sub = subs[id];
    sub.spec = std::move(spec);
    sub.handler = std::move(handler);
    sub.on_bound = std::move(on_bound);
    if (!connected) return;  // declared on connection
    RpcOutcome r = declare(sub);
    if (r.kind == RpcOutcome::kOk) {
      by_tag[sub.consumer_tag] = id;
      report_bound();
    } else if (r.kind == RpcOutcome::kChannelClosed && r.reply_code == AMQP_NOT_FOUND) {
      // sdss_exchange vanished (auto-delete, see setup_channel): a new channel declares it and
      // every queue, this one included, again.
      channel_lost(r.message);
      if (connected) report_bound();
    } else if (r.kind == RpcOutcome::kChannelClosed) {
      drop_refused(subs.find(id), r);
      channel_lost(r.message);
    } else {
      connection_lost(r.message);
    }
  }

  void do_unbind(SubscriptionId id, const StatusHandler& done) {
    auto it = subs.find(id);
    if (it == subs.end()) {
      call(done, core::fail(ErrorCode::kNotFound, "no subscription " + std::to_string(id)));
      return;
    }
    Sub sub = std::move(it->second);
    subs.erase(it);
    release_name(sub.spec.name);
    call(sub.on_bound, core::fail(ErrorCode::kCancelled, "unbound before the queue was declared"));
    if (connected && sub.declared) {
      by_tag.erase(sub.consumer_tag);
      amqp_basic_cancel(conn, channel, bytes_of(sub.consumer_tag));
      RpcOutcome r = check_rpc("basic.cancel");
      if (r.kind == RpcOutcome::kOk) {
        // Delete the queue too, so nothing is routed to a queue nobody reads.
        amqp_queue_delete(conn, channel, bytes_of(sub.spec.name), 0, 0);
        r = check_rpc("queue.delete");
      }
      if (r.kind == RpcOutcome::kChannelClosed) {
        channel_lost(r.message);
      } else if (r.kind == RpcOutcome::kConnectionLost) {
        connection_lost(r.message);
      }
    }
    call(done, core::ok());
  }

  void do_set_state_handler(StateHandler h) {
    state_handler = std::move(h);
    if (state_handler) {
      const ConnectionState s = st.load();
      state_handler(s, s == ConnectionState::kConnected ? "connected to " + url.redacted()
                                                        : std::string(to_string(s)));
    }
  }

  // -- incoming frames -----------------------------------------------------------------------

  void deliver(amqp_envelope_t& env) {
    auto e = std::make_shared<Envelope>();
    e->exchange = string_of(env.exchange);
    e->routing_key = string_of(env.routing_key);
    const amqp_basic_properties_t& p = env.message.properties;
    if (p._flags & AMQP_BASIC_CONTENT_TYPE_FLAG) e->content_type = string_of(p.content_type);
    if (p._flags & AMQP_BASIC_CORRELATION_ID_FLAG) e->correlation_id = string_of(p.correlation_id);
    if (p._flags & AMQP_BASIC_REPLY_TO_FLAG) e->reply_to = string_of(p.reply_to);
    if (p._flags & AMQP_BASIC_MESSAGE_ID_FLAG) e->message_id = string_of(p.message_id);
    if (p._flags & AMQP_BASIC_TIMESTAMP_FLAG) e->timestamp_s = p.timestamp;
    if (p._flags & AMQP_BASIC_HEADERS_FLAG) e->headers = decode_table(p.headers);
    e->body = string_of(env.message.body);
    const amqp_channel_t ch = env.channel;
    const std::uint64_t delivery_tag = env.delivery_tag;
    const bool redelivered = env.redelivered != 0;
    const std::string tag = string_of(env.consumer_tag);
    amqp_destroy_envelope(&env);

    if (auto it = by_tag.find(tag); it != by_tag.end()) {
      if (auto s = subs.find(it->second); s != subs.end()) {
        // Copy: the handler may unbind (erase) its own subscription.
        DeliveryHandler h = s->second.handler;
        const std::string queue = s->second.spec.name;
        try {
          h(Delivery{std::move(e), queue, redelivered});
        } catch (...) {
          // A throwing handler must not take the connection down; the message is acked below.
        }
      }
    }
    if (connected && ch == channel) {
      const int rc = amqp_basic_ack(conn, ch, delivery_tag, 0);
      if (rc != AMQP_STATUS_OK) connection_lost(amqp_error_string2(rc));
    }
  }

  void confirm(std::uint64_t tag, bool multiple, bool nack) {
    std::vector<Pending> done;
    if (multiple) {
      while (!pending.empty() && pending.front().tag <= tag) {
        done.push_back(std::move(pending.front()));
        pending.pop_front();
      }
    } else {
      auto it = std::find_if(pending.begin(), pending.end(),
                             [&](const Pending& p) { return p.tag == tag; });
      if (it != pending.end()) {
        done.push_back(std::move(*it));
        pending.erase(it);
      }
    }
    for (Pending& p : done) {
      if (p.returned) {
        call(p.done, core::fail(ErrorCode::kNotFound, unroutable_message(p.routing_key)));
      } else if (nack) {
        call(p.done,
             core::fail(ErrorCode::kUnavailable,
                        "the broker refused (nack) the message to '" + p.routing_key + "'"));
      } else {
        call(p.done, core::ok());
      }
    }
  }

  void on_return(const amqp_frame_t& f) {
    const auto* r = static_cast<const amqp_basic_return_t*>(f.payload.method.decoded);
    const std::string exchange = string_of(r->exchange);
    const std::string key = string_of(r->routing_key);
    amqp_message_t msg;
    const amqp_rpc_reply_t rr = amqp_read_message(conn, f.channel, &msg, 0);
    if (rr.reply_type != AMQP_RESPONSE_NORMAL) {
      connection_lost("reading a returned message failed");
      return;
    }
    std::optional<std::string> corr;
    if (msg.properties._flags & AMQP_BASIC_CORRELATION_ID_FLAG) {
      corr = string_of(msg.properties.correlation_id);
    }
    amqp_destroy_message(&msg);
    // The broker handles a channel's publishes in order and sends basic.return before the
    // basic.ack of the same message, so the earliest unconfirmed one that matches is it.
    for (Pending& p : pending) {
      if (!p.returned && p.exchange == exchange && p.routing_key == key &&
          p.correlation_id == corr) {
        p.returned = true;
        break;
      }
    }
  }

  void on_frame(const amqp_frame_t& f) {
    if (f.frame_type != AMQP_FRAME_METHOD) return;  // stray content frames: ignore
    switch (f.payload.method.id) {
      case AMQP_BASIC_ACK_METHOD: {
        const auto* a = static_cast<const amqp_basic_ack_t*>(f.payload.method.decoded);
        if (f.channel == channel) confirm(a->delivery_tag, a->multiple != 0, false);
        break;
      }
      case AMQP_BASIC_NACK_METHOD: {
        const auto* a = static_cast<const amqp_basic_nack_t*>(f.payload.method.decoded);
        if (f.channel == channel) confirm(a->delivery_tag, a->multiple != 0, true);
        break;
      }
      case AMQP_BASIC_RETURN_METHOD:
        on_return(f);
        break;
      case AMQP_CHANNEL_CLOSE_METHOD: {
        const auto* c = static_cast<const amqp_channel_close_t*>(f.payload.method.decoded);
        const std::string why = std::to_string(c->reply_code) + " " + string_of(c->reply_text);
        amqp_channel_close_ok_t ok;
        std::memset(&ok, 0, sizeof(ok));
        amqp_send_method(conn, f.channel, AMQP_CHANNEL_CLOSE_OK_METHOD, &ok);
        if (f.channel == channel) channel_lost(why);
        break;
      }
      case AMQP_CONNECTION_CLOSE_METHOD: {
        const auto* c = static_cast<const amqp_connection_close_t*>(f.payload.method.decoded);
        const std::string why =
            "the broker closed the connection: " + std::to_string(c->reply_code) + " " +
            string_of(c->reply_text);
        amqp_connection_close_ok_t ok;
        std::memset(&ok, 0, sizeof(ok));
        amqp_send_method(conn, 0, AMQP_CONNECTION_CLOSE_OK_METHOD, &ok);
        connection_lost(why);
        break;
      }
      default:
        break;
    }
  }

  // True when rabbitmq-c holds unread frames or bytes, or the socket has bytes to read now.
  bool readable_now() {
    if (amqp_frames_enqueued(conn) || amqp_data_in_buffer(conn)) return true;
    pollfd p{amqp_get_sockfd(conn), POLLIN, 0};
    return ::poll(&p, 1, 0) > 0 && p.revents != 0;
  }

  // Reads what has arrived (at most a batch, so queued tasks are not starved), and returns as
  // soon as nothing more is readable: rabbitmq-c rounds any time limit up to a whole millisecond
  // of poll() on the socket alone, so a call with nothing to read stalled the loop -- and every
  // publish queued meanwhile -- for 1 ms (the envelope round trip measured 4.4 ms). The 1 us
  // limit, not 0, lets rabbitmq-c notice missed heartbeats (a zero limit skips that check);
  // `heartbeats` makes the first call even with nothing to read (the heartbeat tick).
  void read_available(bool heartbeats = false) {
    for (int n = 0; n < 256 && connected; ++n) {
      if (!(heartbeats && n == 0) && !readable_now()) return;
      amqp_maybe_release_buffers(conn);
      timeval tv{0, 1};
      amqp_envelope_t env;
      const amqp_rpc_reply_t r = amqp_consume_message(conn, &env, &tv, 0);
      if (r.reply_type == AMQP_RESPONSE_NORMAL) {
        deliver(env);
        continue;
      }
      if (r.reply_type == AMQP_RESPONSE_LIBRARY_EXCEPTION) {
        if (r.library_error == AMQP_STATUS_TIMEOUT) return;
        if (r.library_error == AMQP_STATUS_UNEXPECTED_STATE) {
          amqp_frame_t f;
          const int s = amqp_simple_wait_frame_noblock(conn, &f, &tv);
          if (s == AMQP_STATUS_TIMEOUT) return;
          if (s != AMQP_STATUS_OK) {
            connection_lost(amqp_error_string2(s));
            return;
          }
          on_frame(f);
          continue;
        }
        connection_lost(amqp_error_string2(r.library_error));
        return;
      }
      connection_lost("unexpected reply while consuming");
      return;
    }
  }

  // -- the loop --------------------------------------------------------------------------------

  void run() {
    std::unique_lock io(io_m);
    io_owner.store(std::this_thread::get_id());
    while (true) {
      run_tasks();
      if (closing) break;
      if (!connected) {
        if (waker->retry_due.exchange(false)) {
          retry_timer = 0;
          connect();
          continue;
        }
      } else {
        if (waker->tick_due.exchange(false)) {
          tick_timer = 0;
          read_available(/*heartbeats=*/true);  // services heartbeats both ways
          if (connected) schedule_tick();
          continue;
        }
        if (amqp_frames_enqueued(conn) || amqp_data_in_buffer(conn)) {
          read_available();
          continue;
        }
      }
      pollfd fds[2];
      fds[0] = pollfd{waker->fd, POLLIN, 0};
      fds[1] = pollfd{connected ? amqp_get_sockfd(conn) : -1, POLLIN, 0};
      io_owner.store(std::thread::id{});
      io.unlock();                       // asleep: publish_inline may use the connection meanwhile
      const int n = ::poll(fds, 2, -1);  // woken by a task, a clock timer or the socket
      const int poll_errno = errno;
      io.lock();
      io_owner.store(std::this_thread::get_id());
      if (n < 0 && poll_errno != EINTR) break;
      if (fds[0].revents != 0) waker->drain();
      if (connected && fds[1].revents != 0) read_available();
    }
    shutdown();
    io_owner.store(std::thread::id{});
  }

  void shutdown() {
    std::vector<std::function<void()>> rest;
    {
      std::lock_guard lock(m);
      accepting = false;
      rest.swap(tasks);
    }
    for (auto& t : rest) t();  // they see closing and fail
    if (retry_timer != 0) opt.clock->cancel(retry_timer);
    if (tick_timer != 0) opt.clock->cancel(tick_timer);
    fail_pending(ErrorCode::kCancelled, "the transport was closed");
    for (auto& [id, sub] : subs) {
      call(sub.on_bound, core::fail(ErrorCode::kCancelled, "the transport was closed"));
    }
    subs.clear();
    if (connected) {
      amqp_channel_close(conn, channel, AMQP_REPLY_SUCCESS);
      amqp_connection_close(conn, AMQP_REPLY_SUCCESS);
      connected = false;
    }
    destroy_connection();
    set_state(ConnectionState::kClosed, "closed");
  }
};

// ---------------------------------------------------------------------------------------------
// The public face

core::Result<std::unique_ptr<AmqpTransport>> AmqpTransport::create(AmqpOptions options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  auto url = resolve_amqp_url(options.url);
  if (!url) return tl::unexpected(url.error());
  auto impl = std::make_shared<Impl>();
  if (impl->waker->fd < 0) {
    return core::fail(ErrorCode::kInternal, std::string("eventfd failed: ") + std::strerror(errno));
  }
  impl->url = *url;
  impl->state_handler = options.on_state;
  impl->opt = std::move(options);
  // The thread keeps the Impl alive, so a close() from inside a handler can detach it.
  impl->thread = std::thread([self = impl] { self->run(); });
  impl->io_id = impl->thread.get_id();
  return std::unique_ptr<AmqpTransport>(new AmqpTransport(std::move(impl)));
}

AmqpTransport::AmqpTransport(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

AmqpTransport::~AmqpTransport() {
  close();
}

core::Result<SubscriptionId> AmqpTransport::bind(QueueSpec spec, DeliveryHandler on_delivery,
                                                 StatusHandler on_bound) {
  if (auto st = spec.validate(); !st) return tl::unexpected(st.error());
  if (!on_delivery) {
    return core::fail(ErrorCode::kInvalidArgument,
                      "bind of queue '" + spec.name + "': the delivery handler is empty");
  }
  if (impl_->close_requested.load()) {
    return core::fail(ErrorCode::kUnavailable, "the AMQP transport is closed");
  }
  {
    std::lock_guard lock(impl_->m);
    if (!impl_->queue_names.insert(spec.name).second) {
      return core::fail(ErrorCode::kBusy,
                        "this transport already consumes queue '" + spec.name + "'");
    }
  }
  const SubscriptionId id = impl_->next_sub.fetch_add(1) + 1;
  Impl* impl = impl_.get();
  const std::string name = spec.name;
  std::function<void()> task = [impl, id, spec = std::move(spec), h = std::move(on_delivery),
                                b = on_bound]() mutable {
    if (impl->closing) {
      impl->release_name(spec.name);
      Impl::call(b, core::fail(ErrorCode::kCancelled, "the transport was closed"));
      return;
    }
    impl->do_bind(id, std::move(spec), std::move(h), std::move(b));
  };
  if (!impl_->post(task)) {
    impl_->release_name(name);
    return core::fail(ErrorCode::kUnavailable, "the AMQP transport is closed");
  }
  return id;
}

void AmqpTransport::unbind(SubscriptionId id, StatusHandler on_done) {
  Impl* impl = impl_.get();
  std::function<void()> task = [impl, id, on_done] {
    if (impl->closing) {
      Impl::call(on_done, core::fail(ErrorCode::kCancelled, "the transport was closed"));
      return;
    }
    impl->do_unbind(id, on_done);
  };
  if (!impl_->post(task)) {
    Impl::call(on_done, core::fail(ErrorCode::kUnavailable, "the AMQP transport is closed"));
  }
}

void AmqpTransport::publish(Envelope envelope, StatusHandler on_done) {
  if (impl_->close_requested.load()) {
    Impl::call(on_done,
               core::fail(ErrorCode::kUnavailable, "cannot publish to '" + envelope.routing_key +
                                                       "': the AMQP transport is closed"));
    return;
  }
  if (impl_->publish_inline(envelope, on_done)) return;
  Impl* impl = impl_.get();
  std::function<void()> task = [impl, e = std::move(envelope), on_done] {
    if (impl->closing) {
      Impl::call(on_done,
                 core::fail(ErrorCode::kUnavailable, "cannot publish to '" + e.routing_key +
                                                         "': the AMQP transport is closed"));
      return;
    }
    impl->do_publish(e, on_done);
  };
  if (!impl_->post(task)) {
    Impl::call(on_done,
               core::fail(ErrorCode::kUnavailable, "cannot publish: the AMQP transport is closed"));
  }
}

ConnectionState AmqpTransport::state() const {
  return impl_->st.load();
}

void AmqpTransport::set_state_handler(StateHandler handler) {
  Impl* impl = impl_.get();
  std::function<void()> task = [impl, h = std::move(handler)]() mutable {
    impl->do_set_state_handler(std::move(h));
  };
  impl_->post(task);
}

void AmqpTransport::close() {
  const bool first = !impl_->close_requested.exchange(true);
  if (first) {
    Impl* impl = impl_.get();
    std::function<void()> task = [impl] { impl->closing = true; };
    impl_->post(task);
  }
  std::lock_guard lock(impl_->join_m);
  if (!impl_->thread.joinable()) return;
  if (std::this_thread::get_id() == impl_->io_id) {
    impl_->thread.detach();  // called from a handler: the I/O thread finishes the close itself
  } else {
    impl_->thread.join();
  }
}

const AmqpUrl& AmqpTransport::url() const {
  return impl_->url;
}
std::uint64_t AmqpTransport::connection_attempts() const {
  return impl_->attempts.load();
}
std::uint64_t AmqpTransport::connections() const {
  return impl_->successes.load();
}

}  // namespace lvmagp::actor
