#include "actor/inprocess_bus.hpp"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

namespace lvmagp::actor {
namespace detail {

struct Sub {
  SubscriptionId id = 0;
  std::uint64_t connection = 0;
  QueueSpec spec;
  DeliveryHandler handler;
  bool active = true;  // guarded by BusCore::m_
};

class BusCore : public std::enable_shared_from_this<BusCore> {
 public:
  std::uint64_t new_connection() {
    std::lock_guard lock(m_);
    return ++next_connection_;
  }

  core::Result<SubscriptionId> bind(std::uint64_t connection, const std::string& conn_name,
                                    QueueSpec spec, DeliveryHandler handler) {
    if (auto st = spec.validate(); !st) return tl::unexpected(st.error());
    if (!handler) {
      return core::fail(core::ErrorCode::kInvalidArgument,
                        "bind of queue '" + spec.name + "': the delivery handler is empty");
    }
    std::lock_guard lock(m_);
    if (auto it = queues_.find(spec.name); it != queues_.end()) {
      const bool same = it->second->connection == connection;
      return core::fail(
          core::ErrorCode::kBusy,
          same ? "connection '" + conn_name + "' already consumes queue '" + spec.name + "'"
               : "cannot create queue '" + spec.name +
                     "': it is held by another connection (another instance of "
                     "the same actor is running?)");
    }
    auto sub = std::make_shared<Sub>();
    sub->id = ++next_sub_;
    sub->connection = connection;
    sub->spec = std::move(spec);
    sub->handler = std::move(handler);
    queues_.emplace(sub->spec.name, sub);
    subs_.push_back(sub);
    return sub->id;
  }

  core::Status unbind(std::uint64_t connection, SubscriptionId id) {
    std::unique_lock lock(m_);
    for (auto it = subs_.begin(); it != subs_.end(); ++it) {
      if ((*it)->id == id && (*it)->connection == connection) {
        std::shared_ptr<Sub> sub = *it;
        remove_locked(it);
        wait_not_delivering_locked(lock, [&] { return current_ == sub.get(); });
        return core::ok();
      }
    }
    return core::fail(core::ErrorCode::kNotFound,
                      "no subscription " + std::to_string(id) + " on this connection");
  }

  void close_connection(std::uint64_t connection) {
    std::unique_lock lock(m_);
    for (auto it = subs_.begin(); it != subs_.end();) {
      if ((*it)->connection == connection) {
        it = remove_locked(it);
      } else {
        ++it;
      }
    }
    wait_not_delivering_locked(
        lock, [&] { return current_ != nullptr && current_->connection == connection; });
  }

  // Routes under the lock; returns the number of queues that took the message.
  std::size_t route(const std::shared_ptr<const Envelope>& msg) {
    std::size_t routed = 0;
    std::lock_guard lock(m_);
    for (const auto& sub : subs_) {
      for (const std::string& key : sub->spec.binding_keys) {
        if (topic_matches(key, msg->routing_key)) {
          fifo_.push_back(Item{sub, msg});
          ++routed;
          break;  // once per queue, however many of its bindings match
        }
      }
    }
    return routed;
  }

  // Delivers until the FIFO is empty, unless another thread (or an outer frame of this one)
  // is already doing it.
  void drain() {
    {
      std::lock_guard lock(m_);
      if (draining_) return;
      draining_ = true;
      drainer_ = std::this_thread::get_id();
    }
    while (true) {
      Item item;
      {
        std::lock_guard lock(m_);
        current_ = nullptr;
        cv_.notify_all();
        // Skip messages of queues that were deleted after routing.
        while (!fifo_.empty() && !fifo_.front().sub->active) fifo_.pop_front();
        if (fifo_.empty()) {
          draining_ = false;
          drainer_ = {};
          return;
        }
        item = std::move(fifo_.front());
        fifo_.pop_front();
        current_ = item.sub.get();
      }
      try {
        item.sub->handler(Delivery{item.msg, item.sub->spec.name, false});
      } catch (...) {
        handler_exceptions_.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }

  std::size_t queue_count() const {
    std::lock_guard lock(m_);
    return queues_.size();
  }
  std::size_t handler_exceptions() const { return handler_exceptions_.load(); }

 private:
  struct Item {
    std::shared_ptr<Sub> sub;
    std::shared_ptr<const Envelope> msg;
  };

  std::vector<std::shared_ptr<Sub>>::iterator remove_locked(
      std::vector<std::shared_ptr<Sub>>::iterator it) {
    (*it)->active = false;
    queues_.erase((*it)->spec.name);
    return subs_.erase(it);
  }

  // After a queue is removed, a handler already running for it on another thread must finish
  // before unbind/close returns; on the delivering thread itself there is nothing to wait for.
  template <class Pred>
  void wait_not_delivering_locked(std::unique_lock<std::mutex>& lock, Pred delivering) {
    if (draining_ && drainer_ == std::this_thread::get_id()) return;
    cv_.wait(lock, [&] { return !delivering(); });
  }

  mutable std::mutex m_;
  std::condition_variable cv_;
  std::unordered_map<std::string, std::shared_ptr<Sub>> queues_;
  std::vector<std::shared_ptr<Sub>> subs_;
  std::deque<Item> fifo_;
  bool draining_ = false;
  std::thread::id drainer_;
  const Sub* current_ = nullptr;
  std::uint64_t next_connection_ = 0;
  SubscriptionId next_sub_ = 0;
  std::atomic<std::size_t> handler_exceptions_{0};
};

}  // namespace detail

namespace {

class InProcessConnection final : public Transport {
 public:
  InProcessConnection(std::shared_ptr<detail::BusCore> core, std::string name)
      : core_(std::move(core)), name_(std::move(name)), id_(core_->new_connection()) {}
  ~InProcessConnection() override { close(); }

  core::Result<SubscriptionId> bind(QueueSpec spec, DeliveryHandler on_delivery,
                                    StatusHandler on_bound) override {
    if (closed_.load()) return closed_error();
    auto id = core_->bind(id_, name_, std::move(spec), std::move(on_delivery));
    if (id && on_bound) on_bound(core::ok());
    return id;
  }

  void unbind(SubscriptionId id, StatusHandler on_done) override {
    core::Status st = core_->unbind(id_, id);
    if (on_done) on_done(std::move(st));
  }

  void publish(Envelope envelope, StatusHandler on_done) override {
    if (closed_.load()) {
      if (on_done) on_done(closed_error());
      return;
    }
    auto msg = std::make_shared<const Envelope>(std::move(envelope));
    const std::size_t routed = core_->route(msg);
    if (on_done) {
      on_done(routed > 0 ? core::ok()
                         : core::Status(core::fail(core::ErrorCode::kNotFound,
                                                   unroutable_message(msg->routing_key))));
    }
    msg.reset();
    core_->drain();
  }

  ConnectionState state() const override {
    return closed_.load() ? ConnectionState::kClosed : ConnectionState::kConnected;
  }

  void set_state_handler(StateHandler handler) override {
    StateHandler h;
    {
      std::lock_guard lock(m_);
      state_handler_ = std::move(handler);
      h = state_handler_;
    }
    if (h) h(state(), closed_.load() ? "closed" : "connected to the in-process bus");
  }

  void close() override {
    if (closed_.exchange(true)) return;
    core_->close_connection(id_);
    StateHandler h;
    {
      std::lock_guard lock(m_);
      h = state_handler_;
    }
    if (h) h(ConnectionState::kClosed, "closed");
  }

 private:
  tl::unexpected<core::Error> closed_error() const {
    return core::fail(core::ErrorCode::kUnavailable,
                      "in-process connection '" + name_ + "' is closed");
  }

  std::shared_ptr<detail::BusCore> core_;
  std::string name_;
  std::uint64_t id_;
  std::atomic<bool> closed_{false};
  std::mutex m_;
  StateHandler state_handler_;
};

}  // namespace

InProcessBus::InProcessBus() : core_(std::make_shared<detail::BusCore>()) {}
InProcessBus::~InProcessBus() = default;

std::unique_ptr<Transport> InProcessBus::connect(std::string name) {
  return std::make_unique<InProcessConnection>(core_, std::move(name));
}

std::size_t InProcessBus::queue_count() const {
  return core_->queue_count();
}
std::size_t InProcessBus::handler_exceptions() const {
  return core_->handler_exceptions();
}

}  // namespace lvmagp::actor
