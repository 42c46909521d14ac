// Test helpers for transports: values collected from handlers on an I/O thread, and one awaited
// Status, every wait with a time limit. Shared by amqp_transport_test.cpp (no broker) and
// broker/amqp_broker_test.cpp (a private RabbitMQ node).
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "actor/transport.hpp"
#include "core/result.hpp"

namespace lvmagp::actor::test {

using namespace std::chrono_literals;

// Collects values from handlers on the I/O thread; every wait has a time limit.
template <class T>
class Inbox {
 public:
  void push(T v) {
    std::lock_guard lock(m_);
    items_.push_back(std::move(v));
    cv_.notify_all();
  }
  // Waits until at least n items arrived (false on time-out).
  bool wait(std::size_t n, std::chrono::duration<double> limit = 30s) {
    std::unique_lock lock(m_);
    return cv_.wait_for(lock, limit, [&] { return items_.size() >= n; });
  }
  std::vector<T> items() {
    std::lock_guard lock(m_);
    return items_;
  }
  std::size_t size() {
    std::lock_guard lock(m_);
    return items_.size();
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<T> items_;
};

// Waits for one Status from a handler.
inline core::Status await_status(const std::function<void(StatusHandler)>& start,
                                 std::chrono::duration<double> limit = 30s) {
  auto box = std::make_shared<Inbox<core::Status>>();
  start([box](core::Status s) { box->push(std::move(s)); });
  if (!box->wait(1, limit)) return core::fail(core::ErrorCode::kTimeout, "test: no status in time");
  return box->items()[0];
}

}  // namespace lvmagp::actor::test
