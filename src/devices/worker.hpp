// devices/worker.hpp: the one thread a real driver runs its blocking device I/O on (HTTP calls to
// PWI4, GenICam register access and frame waits through Aravis), so the actor Executor's thread
// never blocks.
//
// Jobs run one at a time in submission order. The destructor waits for the job that is running
// (drivers bound every job by a time-out) and drops those not yet started: their waiters are gone.
// submit() may be called from any thread; a job must not destroy its own Worker.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace lvmagp::devices::detail {

class Worker {
 public:
  Worker() : thread_([this] { run(); }) {}
  ~Worker() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  void submit(std::function<void()> job) {
    {
      std::lock_guard lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    wake_.notify_one();
  }

 private:
  void run() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
        if (stop_) return;
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> jobs_;
  bool stop_ = false;
  std::thread thread_;  // last: starts after the rest is ready
};

}  // namespace lvmagp::devices::detail
