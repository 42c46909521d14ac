// apps/lvmagp/blocked_signals.hpp: signals a command takes by waiting for them (sigwaitinfo,
// sigtimedwait) instead of by a handler: blocked for the object's lifetime and restored after.
// Made before any thread starts, the mask is inherited by every thread, so none of them gets
// the default action (ChildProcess unblocks them again in its children).
#pragma once

#include <signal.h>

#include <algorithm>
#include <initializer_list>
#include <optional>

#include "core/clock.hpp"

namespace lvmagp::app {

class BlockedSignals {
 public:
  explicit BlockedSignals(std::initializer_list<int> signals) {
    sigemptyset(&set_);
    for (int s : signals) sigaddset(&set_, s);
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
  }
  ~BlockedSignals() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  BlockedSignals(const BlockedSignals&) = delete;
  BlockedSignals& operator=(const BlockedSignals&) = delete;

  // Waits for one of the signals, at most `timeout` (forever when nullopt); the signal, or 0.
  int wait(std::optional<core::Duration> timeout = std::nullopt) const {
    siginfo_t info{};
    if (!timeout) {
      const int s = sigwaitinfo(&set_, &info);
      return s > 0 ? s : 0;
    }
    const auto ns = std::max<core::Duration::rep>(timeout->count(), 0);
    timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
    const int s = sigtimedwait(&set_, &info, &ts);
    return s > 0 ? s : 0;  // EAGAIN (timeout) and EINTR both just mean: look again
  }

 private:
  sigset_t set_{}, old_{};
};

}  // namespace lvmagp::app
