#include "lvmagp/fault_injector.hpp"

#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace lvmagp::app {
namespace {

using deploy::ProcessFaultKind;

constexpr double kProbeEveryS = 1.0;
// A fault whose actors do not all answer this long after it ended is reported unanswered.
constexpr double kProbeForS = 300.0;
enum JobKind { kNoJob, kBrokerStop, kBrokerStart, kPing };

core::TimePoint after(core::TimePoint t, double s) {
  return t + std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}

actor::Json optional_s(const std::optional<double>& v) {
  return v ? actor::Json(*v) : actor::Json(nullptr);
}

}  // namespace

struct FaultInjector::Progress {
  const deploy::ProcessFault* fault = nullptr;
  enum Phase { kPending, kActive, kStarting, kProbing, kDone } phase = kPending;
  core::TimePoint starts{}, ends{};
  std::optional<core::TimePoint> killed_at;
  bool exit_seen = false;
  std::optional<double> detected_after_s, restarted_after_s, broker_back_after_s, answered_after_s;
  int children_exited = 0;
  std::vector<std::string> waiting;  // probe actors that have not answered yet
  std::unique_ptr<ChildProcess> job;
  int job_kind = kNoJob;
  core::TimePoint next_probe{};
  std::string note;
};

FaultInjector::FaultInjector(const deploy::Deployment& d, deploy::RunFaults faults,
                             std::string self, core::Clock& clock,
                             std::function<void(const std::string&)> say)
    : d_(d),
      faults_(std::move(faults)),
      self_(std::move(self)),
      clock_(clock),
      say_(std::move(say)),
      start_(clock.now()),
      pids_(d.children.size(), 0) {
  for (const auto& f : faults_.process) {
    auto p = std::make_unique<Progress>();
    p->fault = &f;
    p->starts = after(start_, f.at_s);
    p->ends = after(start_, f.at_s + f.duration_s);
    progress_.push_back(std::move(p));
  }
}

FaultInjector::~FaultInjector() = default;

double FaultInjector::since(core::TimePoint t) const {
  return std::chrono::duration<double>(clock_.now() - t).count();
}

core::Result<std::vector<std::string>> FaultInjector::argv_for(int child) {
  const deploy::ChildSpec& spec = d_.children.at(static_cast<std::size_t>(child));
  std::vector<std::string> argv = spec.argv;
  const auto it = faults_.device.find(child);
  if (it == faults_.device.end()) return argv;
  // Counted from this start: a restarted sim meets only what is left of each fault.
  const double now_s = since(start_);
  std::vector<sim_devices::Fault> left;
  for (sim_devices::Fault f : it->second) {
    const double end_s = f.at_s + f.duration_s;
    if (end_s <= now_s) continue;
    f.duration_s = end_s - std::max(f.at_s, now_s);
    f.at_s = std::max(0.0, f.at_s - now_s);
    left.push_back(f);
  }
  if (left.empty()) return argv;
  const std::string path =
      (std::filesystem::path(d_.log_dir) / (spec.name + ".faults.yaml")).string();
  std::ofstream out(path, std::ios::trunc);
  out << deploy::faults_file_text(left);
  if (!out.flush())
    return core::fail(core::ErrorCode::kIo,
                      "cannot write the faults of " + spec.name + " to " + path);
  argv.insert(argv.end(), {"--faults", path});
  return argv;
}

std::optional<core::TimePoint> FaultInjector::held_until(int child) const {
  std::optional<core::TimePoint> until;
  for (const auto& p : progress_)
    if (p->fault->kind == ProcessFaultKind::kActorCrash && p->fault->child == child &&
        p->phase == Progress::kActive)
      until = until ? std::max(*until, p->ends) : p->ends;
  return until;
}

void FaultInjector::child_exited(int child) {
  pids_.at(static_cast<std::size_t>(child)) = 0;
  for (auto& p : progress_) {
    if (p->phase == Progress::kPending || p->phase == Progress::kDone) continue;
    if (p->fault->kind == ProcessFaultKind::kActorCrash && p->fault->child == child &&
        p->killed_at && !p->exit_seen) {
      p->exit_seen = true;
      p->detected_after_s = since(*p->killed_at);
      continue;
    }
    ++p->children_exited;
  }
}

void FaultInjector::child_started(int child, pid_t pid) {
  pids_.at(static_cast<std::size_t>(child)) = pid;
  for (auto& p : progress_)
    if (p->fault->kind == ProcessFaultKind::kActorCrash && p->fault->child == child &&
        p->exit_seen && !p->restarted_after_s)
      p->restarted_after_s = since(p->ends);
}

void FaultInjector::spawn_job(Progress& p, int kind, std::vector<std::string> argv) {
  const std::string log = (std::filesystem::path(d_.log_dir) / "faults.log").string();
  std::ofstream(log, std::ios::app) << "lvmagp run: " << deploy::shell_line(argv) << "\n";
  auto job = ChildProcess::spawn(std::move(argv), log);
  if (!job) {
    done(p, "cannot run a command: " + job.error().message);
    return;
  }
  p.job = std::move(*job);
  p.job_kind = kind;
}

void FaultInjector::begin(Progress& p) {
  const deploy::ProcessFault& f = *p.fault;
  p.phase = Progress::kActive;
  if (f.kind == ProcessFaultKind::kBrokerRestart) {
    say_(fmt::format("fault broker-restart: stopping the broker ({})",
                     deploy::shell_line(d_.broker_control.stop)));
    spawn_job(p, kBrokerStop, d_.broker_control.stop);
    return;
  }
  const pid_t pid = pids_.at(static_cast<std::size_t>(f.child));
  const std::string& name = d_.children.at(static_cast<std::size_t>(f.child)).name;
  if (pid <= 0) {
    p.note = name + " was not running when the fault began; ";
    say_(fmt::format("fault {} on {}: {} is not running", to_string(f.kind), f.target, name));
    return;
  }
  const bool crash = f.kind == ProcessFaultKind::kActorCrash;
  if (kill(-pid, crash ? SIGKILL : SIGSTOP) != 0) {
    p.note = fmt::format("cannot signal {} pid {}: {}; ", name, pid, std::strerror(errno));
    say_(fmt::format("fault {} on {}: {}", to_string(f.kind), f.target, p.note));
    return;
  }
  if (crash) p.killed_at = clock_.now();
  say_(fmt::format("fault {} on {}: {} to {} pid {} for {} s", to_string(f.kind), f.target,
                   crash ? "SIGKILL" : "SIGSTOP", name, pid, f.duration_s));
}

void FaultInjector::end(Progress& p) {
  const deploy::ProcessFault& f = *p.fault;
  if (f.kind == ProcessFaultKind::kBrokerRestart) {
    if (p.job) return;  // the stop has not finished: the start waits for it
    say_(fmt::format("fault broker-restart: starting the broker ({})",
                     deploy::shell_line(d_.broker_control.start)));
    p.phase = Progress::kStarting;
    spawn_job(p, kBrokerStart, d_.broker_control.start);
    return;
  }
  if (f.kind == ProcessFaultKind::kGuiderPause) {
    if (const pid_t pid = pids_.at(static_cast<std::size_t>(f.child)); pid > 0) kill(-pid, SIGCONT);
    say_(fmt::format("fault guider-pause on {}: SIGCONT", f.target));
  } else {
    say_(fmt::format("fault actor-crash on {}: over, the restart policy may start it", f.target));
  }
  start_probing(p);
}

void FaultInjector::start_probing(Progress& p) {
  p.phase = Progress::kProbing;
  p.waiting = p.fault->probe_actors;
  p.next_probe = clock_.now();
}

void FaultInjector::done(Progress& p, std::string note) {
  p.phase = Progress::kDone;
  p.note += note;
  say_(fmt::format("fault {} on {}: {}", to_string(p.fault->kind), p.fault->target, p.note));
}

void FaultInjector::job_ended(Progress& p, int status) {
  const int kind = p.job_kind;
  p.job.reset();
  p.job_kind = kNoJob;
  if (kind == kBrokerStop) {
    if (status != 0) p.note += fmt::format("broker_control.stop exited {}; ", status);
    if (clock_.now() >= p.ends) end(p);
    return;
  }
  if (kind == kBrokerStart) {
    p.broker_back_after_s = since(p.ends);
    if (status != 0) p.note += fmt::format("broker_control.start exited {}; ", status);
    start_probing(p);
    return;
  }
  if (status == 0 && !p.waiting.empty()) p.waiting.erase(p.waiting.begin());
  p.next_probe = after(clock_.now(), status == 0 ? 0.0 : kProbeEveryS);
  if (p.waiting.empty()) {
    p.answered_after_s = since(p.ends);
    done(p, fmt::format("every actor answers ping {:.1f} s after it ended", *p.answered_after_s));
  }
}

void FaultInjector::probe(Progress& p) {
  if (p.waiting.empty()) {
    p.answered_after_s = since(p.ends);
    done(p, "nothing to ask");
    return;
  }
  if (since(p.ends) > kProbeForS) {
    done(p, fmt::format("not answering {:.0f} s after it ended: {}", kProbeForS,
                        fmt::join(p.waiting, ", ")));
    return;
  }
  spawn_job(p, kPing,
            {self_, "send", p.waiting.front(), "ping", "--amqp", d_.broker, "--timeout", "2"});
}

void FaultInjector::step() {
  const core::TimePoint now = clock_.now();
  for (auto& pp : progress_) {
    Progress& p = *pp;
    if (p.job) {
      if (const auto st = p.job->exit_status()) job_ended(p, *st);
      if (p.job) continue;
    }
    if (p.phase == Progress::kPending && now >= p.starts) begin(p);
    if (p.phase == Progress::kActive && now >= p.ends && !p.job) end(p);
    if (p.phase == Progress::kProbing && !p.job && now >= p.next_probe) probe(p);
  }
}

std::optional<core::TimePoint> FaultInjector::next_wake() const {
  std::optional<core::TimePoint> next;
  auto take = [&](core::TimePoint t) { next = next ? std::min(*next, t) : t; };
  for (const auto& p : progress_) {
    if (p->job) continue;  // its end wakes the supervisor
    if (p->phase == Progress::kPending) take(p->starts);
    if (p->phase == Progress::kActive) take(p->ends);
    if (p->phase == Progress::kProbing) take(p->next_probe);
  }
  return next;
}

void FaultInjector::finish() {
  for (auto& p : progress_) {
    if (p->fault->kind == ProcessFaultKind::kGuiderPause && p->phase == Progress::kActive)
      if (const pid_t pid = pids_.at(static_cast<std::size_t>(p->fault->child)); pid > 0)
        kill(-pid, SIGCONT);
    if (p->fault->kind == ProcessFaultKind::kBrokerRestart &&
        (p->phase == Progress::kActive || p->phase == Progress::kStarting))
      start_broker_now(*p);
    p->job.reset();
  }
}

// Stopped with the broker down: its start runs to its end (at most a minute) before the
// supervisor exits, so the deployment is not left without one.
void FaultInjector::start_broker_now(Progress& p) {
  const auto wait_job = [&p] {
    for (int i = 0; i < 1200 && p.job && !p.job->exit_status(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // app layer: reaping a job
  };
  if (p.phase == Progress::kActive) {
    wait_job();  // the stop, if it still runs
    p.job.reset();
    say_("fault broker-restart: stopping early; starting the broker again");
    spawn_job(p, kBrokerStart, d_.broker_control.start);
  }
  wait_job();
}

actor::Json FaultInjector::report() const {
  actor::Json faults = actor::Json::array();
  for (const auto& p : progress_) {
    const deploy::ProcessFault& f = *p->fault;
    actor::Json j{{"kind", to_string(f.kind)},
                  {"target", f.target},
                  {"at_s", f.at_s},
                  {"duration_s", f.duration_s},
                  {"done", p->phase == Progress::kDone},
                  {"detected_after_s", optional_s(p->detected_after_s)},
                  {"restarted_after_s", optional_s(p->restarted_after_s)},
                  {"broker_back_after_s", optional_s(p->broker_back_after_s)},
                  {"answered_after_s", optional_s(p->answered_after_s)},
                  {"children_exited", p->children_exited},
                  {"not_answering", p->waiting},
                  {"note", p->note}};
    faults.push_back(std::move(j));
  }
  actor::Json device = actor::Json::array();
  for (const auto& [child, list] : faults_.device)
    for (const auto& f : list)
      device.push_back({{"kind", sim_devices::to_string(f.kind)},
                        {"target", f.target},
                        {"at_s", f.at_s},
                        {"duration_s", f.duration_s},
                        {"process", d_.children.at(static_cast<std::size_t>(child)).name}});
  // POSIX seconds of the supervisor's start, from which every at_s counts.
  const double start_unix_s = std::chrono::duration<double>(start_.time_since_epoch()).count();
  return actor::Json{{"start_unix_s", start_unix_s},
                     {"faults", std::move(faults)},
                     {"device_faults", std::move(device)}};
}

}  // namespace lvmagp::app
