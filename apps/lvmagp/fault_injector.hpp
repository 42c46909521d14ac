// apps/lvmagp/fault_injector.hpp: what `lvmagp run --faults` does to its children, and when
// (run_faults.hpp says what each kind is).
//
// The supervisor (commands_run.cpp) calls step() whenever it wakes, at the latest at next_wake():
// a fault that is due is begun (SIGKILL to a crashed child's process group, SIGSTOP to a paused
// guider's, broker_control.stop run), and ended after its duration (SIGCONT; broker_control.start
// run; a crashed child may be started again from then on: held_until()). Once a fault has ended,
// its actors are asked `ping` (`lvmagp send ACTOR ping`, one at a time, every second) until every
// one answers: answered_after_s. The supervisor reports each child's exit and start, so a fault
// counts the other children that died meanwhile (a broker restart must not kill the actors). A
// sim child's device faults are written to <log_dir>/<name>.faults.yaml, with their times counted
// from the moment that child starts (again), and given to it as --faults. report() is the JSON of
// `--report FILE`. App layer: fork, signals and the real clock. Not thread-safe.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <sys/types.h>

#include "actor/json.hpp"
#include "core/clock.hpp"
#include "lvmagp/child_process.hpp"
#include "lvmagp/run_faults.hpp"

namespace lvmagp::app {

class FaultInjector {
 public:
  // `self`: this executable (the ping probes run it); `say`: one line of the supervisor's output.
  FaultInjector(const deploy::Deployment& d, deploy::RunFaults faults, std::string self,
                core::Clock& clock, std::function<void(const std::string&)> say);
  ~FaultInjector();

  // Child `child`'s argv for a start now: with --faults FILE when it is a sim with device faults
  // still to come (FILE rewritten). kIo when the file cannot be written.
  core::Result<std::vector<std::string>> argv_for(int child);
  // The earliest time child `child` may be started again (a crash not yet over); nullopt: any.
  std::optional<core::TimePoint> held_until(int child) const;
  // The supervisor's news: child `child` exited, or started with process group `pid`.
  void child_exited(int child);
  void child_started(int child, pid_t pid);

  // Does what is due now: begins and ends faults, runs the broker commands and the probes.
  void step();
  // When step() must run next (a job's end wakes the supervisor by SIGCHLD anyway).
  std::optional<core::TimePoint> next_wake() const;
  // Stopped children are continued (so that a SIGTERM reaches them) and jobs ended.
  void finish();

  actor::Json report() const;

 private:
  struct Progress;
  void begin(Progress& p);
  void end(Progress& p);
  void probe(Progress& p);
  void done(Progress& p, std::string note);
  void job_ended(Progress& p, int status);
  void start_broker_now(Progress& p);
  void start_probing(Progress& p);
  void spawn_job(Progress& p, int kind, std::vector<std::string> argv);
  double since(core::TimePoint t) const;

  const deploy::Deployment& d_;
  deploy::RunFaults faults_;
  std::string self_;
  core::Clock& clock_;
  std::function<void(const std::string&)> say_;
  core::TimePoint start_;
  std::vector<pid_t> pids_;  // per child: its process group while it runs, else 0
  std::vector<std::unique_ptr<Progress>> progress_;
};

}  // namespace lvmagp::app
