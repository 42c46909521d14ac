// tests/support/child_helpers.hpp: a peer program as a child process of a test (Aravis' fake
// camera, indiserver): started and waited for until it serves, and ended at once (SIGKILL: a
// crash or a pulled cable as its peers see it). Test-only.
#pragma once

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../../apps/lvmagp/child_process.hpp"

namespace lvmagp::testing {

// The whole of a file a child writes ("" when it is not there yet).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Spawns `argv` (stdout and stderr to `log`) into `process` and polls `ready` every `poll` until
// it holds; fails when the child exits first or after 20 s, pointing at the log.
inline ::testing::AssertionResult spawn_until_ready(std::unique_ptr<app::ChildProcess>& process,
                                                    const std::vector<std::string>& argv,
                                                    const std::string& log,
                                                    const std::function<bool()>& ready,
                                                    std::chrono::milliseconds poll) {
  auto p = app::ChildProcess::spawn(argv, log);
  if (!p) return ::testing::AssertionFailure() << p.error().message;
  process = std::move(*p);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < end) {
    if (process->exit_status())
      return ::testing::AssertionFailure()
             << argv[0] << " exited with " << *process->exit_status() << "; see " << log;
    if (ready()) return ::testing::AssertionSuccess();
    std::this_thread::sleep_for(poll);
  }
  return ::testing::AssertionFailure() << argv[0] << " was not ready within 20 s; see " << log;
}

inline void kill_now(std::unique_ptr<app::ChildProcess>& process) {
  if (!process) return;
  ::kill(process->pid(), SIGKILL);
  process->stop(std::chrono::seconds(5));
  process.reset();
}

}  // namespace lvmagp::testing
