// apps/lvmagp/child_process.hpp: one child process of the lvmagp CLI (`lvmagp demo --amqp`
// spawns `lvmagp sim`, `lvmagp survey` spawns `lvmagp demo`, `lvmagp run` one child per actor),
// never outliving its parent.
//
// spawn() forks and execs argv (argv[0] a path) with stdin from /dev/null and stdout and stderr
// appended to `log_path` (or to two files); the child gets PR_SET_PDEATHSIG SIGKILL, so it dies
// with the parent even when the parent is killed, and starts with no signal blocked. The
// destructor ends it: SIGTERM, up to `grace` for it to exit, then SIGKILL, and reaps it;
// terminate() sends the SIGTERM alone, so many children can be asked at once. self_executable()
// is this program's path, for spawning itself; wait_for_any_child() blocks until some child has
// ended. App-layer code (fork, signals, the real clock for the grace wait). Not thread-safe;
// nothing throws.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/result.hpp"

namespace lvmagp::app {

class ChildProcess {
 public:
  static core::Result<std::unique_ptr<ChildProcess>> spawn(std::vector<std::string> argv,
                                                           const std::string& log_path) {
    return spawn(std::move(argv), log_path, log_path);
  }

  // As spawn(argv, log_path), stdout appended to `out_path` and stderr to `err_path`. With
  // `own_process_group` the child leads a process group of its own, so a terminal's Ctrl-C (sent
  // to the whole foreground group) reaches only the parent, which then stops it once.
  static core::Result<std::unique_ptr<ChildProcess>> spawn(std::vector<std::string> argv,
                                                           const std::string& out_path,
                                                           const std::string& err_path,
                                                           bool own_process_group = false) {
    if (argv.empty()) return core::fail(core::ErrorCode::kInvalidArgument, "spawn: no program");
    const int log = open_log(out_path);
    if (log < 0) {
      return core::fail(core::ErrorCode::kUnavailable,
                        "cannot open " + out_path + ": " + std::strerror(errno));
    }
    const int err_log = err_path == out_path ? dup(log) : open_log(err_path);
    if (err_log < 0) {
      const std::string why = std::strerror(errno);
      close(log);
      return core::fail(core::ErrorCode::kUnavailable, "cannot open " + err_path + ": " + why);
    }
    std::vector<char*> cargv;
    for (auto& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);  // the parent died before prctl
      // A parent may block the signals it waits for (lvmagp run's sigtimedwait); the mask
      // survives exec, and a child that blocks SIGTERM could not be stopped.
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      if (own_process_group) setpgid(0, 0);
      const int in = open("/dev/null", O_RDONLY);
      if (in >= 0) dup2(in, STDIN_FILENO);
      dup2(log, STDOUT_FILENO);
      dup2(err_log, STDERR_FILENO);
      execvp(cargv[0], cargv.data());  // a bare name (systemctl) is looked up in PATH
      _exit(127);
    }
    close(log);
    close(err_log);
    if (pid < 0) {
      return core::fail(core::ErrorCode::kUnavailable,
                        std::string("fork failed: ") + std::strerror(errno));
    }
    // The parent too, so that a signal to the group right after spawn() cannot miss the child
    // (whichever of the two runs first; the other's call fails harmlessly).
    if (own_process_group) setpgid(pid, pid);
    return std::unique_ptr<ChildProcess>(new ChildProcess(pid));
  }

  ~ChildProcess() { stop(std::chrono::seconds(10)); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }

  // The exit status once the child has ended (128 + the signal's number if a signal ended it),
  // without waiting; nullopt while it runs.
  std::optional<int> exit_status() {
    if (status_) return status_;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_)
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return status_;
  }

  // Sends SIGTERM once, without waiting: a second one could reach the child after its handler
  // has gone (asio's signal_set restores the default) and kill it in the middle of its shutdown.
  void terminate() {
    if (terminated_ || exit_status()) return;
    kill(pid_, SIGTERM);
    terminated_ = true;
  }

  // SIGTERM (unless terminate() sent it), then SIGKILL after `grace`; returns once the child is
  // reaped.
  void stop(std::chrono::steady_clock::duration grace) {
    if (exit_status()) return;
    terminate();
    const auto end = std::chrono::steady_clock::now() + grace;
    while (!exit_status() && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // app layer: reaping a child
    if (!exit_status()) {
      kill(pid_, SIGKILL);
      int st = 0;
      waitpid(pid_, &st, 0);
      status_ = 128 + SIGKILL;
    }
  }

 private:
  explicit ChildProcess(pid_t pid) : pid_(pid) {}
  static int open_log(const std::string& path) {
    return open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  }
  pid_t pid_;
  std::optional<int> status_;
  bool terminated_ = false;
};

// This program's own path (/proc/self/exe), to spawn itself; nullopt when it cannot be read.
inline std::optional<std::string> self_executable() {
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
  if (n <= 0) return std::nullopt;
  return std::string(self, static_cast<std::size_t>(n));
}

// Blocks until a child of this process has ended and returns its pid, leaving it unreaped so
// that its ChildProcess::exit_status() still reads its status; nullopt when there is no child.
// A pid no ChildProcess of the caller owns must be reaped by the caller (waitpid), or this
// returns it again.
inline std::optional<pid_t> wait_for_any_child() {
  siginfo_t info{};
  while (waitid(P_ALL, 0, &info, WEXITED | WNOWAIT) != 0)
    if (errno != EINTR) return std::nullopt;
  return info.si_pid;
}

}  // namespace lvmagp::app
