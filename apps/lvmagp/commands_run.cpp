// lvmagp run: a whole observatory as one process per actor, from one deployment YAML.
//
//   lvmagp run DEPLOY.yaml [--amqp URL] [--log-dir DIR] [--faults FILE [--report FILE]]
//              [--dry-run]
//
// Each entry of the file's `processes:` (apps/lvmagp/deploy.hpp, etc/deploy-sim.yaml) becomes a
// child running this same executable in a process group of its own, its stdout and stderr
// appended to DIR/<name>.log. A child that dies is started again after deploy::Backoff's wait;
// one that exits with status 1 or 2 too often in a row is given up. Every start, exit, restart
// and give-up is a line on stdout.
// --faults injects faults into the children (fault_injector.hpp) and --report writes what each
// did, as JSON, whenever the supervisor wakes and at its end.
// SIGTERM or SIGINT stops every child (SIGTERM, 10 s, then SIGKILL) and exits 0. --dry-run
// prints each child's argv and log and starts nothing. Exit status: 0 after a signal or a dry
// run, 1 when every child has been given up, 2 a bad file or log directory, 4 no broker.
//
// This file is the thin part: fork (ChildProcess), signals and the real clock. The supervisor
// waits in sigtimedwait with SIGCHLD, SIGTERM and SIGINT blocked, so a signal is never lost
// between looking at the children and waiting.
#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "actor/amqp_transport.hpp"
#include "core/clock.hpp"
#include "lvmagp/blocked_signals.hpp"
#include "lvmagp/child_process.hpp"
#include "lvmagp/commands.hpp"
#include "lvmagp/deploy.hpp"
#include "lvmagp/fault_injector.hpp"
#include "lvmagp/run_faults.hpp"

namespace lvmagp::app {
namespace {

struct RunOptions {
  std::string file;
  std::string amqp;
  std::string log_dir;
  std::string web;     // --web HOST:PORT: `lvmagp web` as one more supervised child
  std::string faults;  // --faults FILE
  std::string report;  // --report FILE
  bool dry_run = false;
};

// How long stopped children get between SIGTERM and SIGKILL (ChildProcess's own grace).
constexpr std::chrono::seconds kStopGrace{10};

// What an exit status means, for the exit line.
std::string describe_status(int status) {
  if (status > 128)
    return fmt::format("{} (signal {}: {})", status, status - 128, strsignal(status - 128));
  switch (status) {
    case 0:
      return "0";
    case 1:
      return "1 (another instance of the actor runs on the broker)";
    case 2:
      return "2 (bad arguments or configuration)";
    case 4:
      return "4 (no broker reachable)";
    case 127:
      return "127 (could not run the program)";
    default:
      return std::to_string(status);
  }
}

// One child under supervision.
struct Supervised {
  const deploy::ChildSpec* spec = nullptr;
  int index = 0;  // in Deployment::children
  deploy::Backoff backoff;
  std::unique_ptr<ChildProcess> process;  // null between an exit and its restart
  core::TimePoint started_at{};
  std::optional<core::TimePoint> restart_at;  // when to start it again
  bool given_up = false;
};

class Supervisor {
 public:
  Supervisor(const deploy::Deployment& d, core::Clock& clock, std::ostream& out,
             FaultInjector* faults, std::string report)
      : clock_(clock), out_(out), faults_(faults), report_(std::move(report)) {
    for (const auto& spec : d.children) {
      Supervised& c = children_.emplace_back();
      c.spec = &spec;
      c.index = static_cast<int>(children_.size()) - 1;
      c.backoff = deploy::Backoff(d.restart);
    }
  }

  // Runs until SIGTERM or SIGINT (0) or until every child has been given up (1).
  int run(const BlockedSignals& signals) {
    for (auto& c : children_) start(c);
    while (true) {
      for (auto& c : children_) reap(c);
      if (std::all_of(children_.begin(), children_.end(),
                      [](const Supervised& c) { return c.given_up; })) {
        say("every child has been given up; nothing left to supervise");
        write_report();
        return 1;
      }
      const core::TimePoint now = clock_.now();
      std::optional<core::TimePoint> next;
      auto take = [&next](core::TimePoint t) { next = next ? std::min(*next, t) : t; };
      for (auto& c : children_) {
        if (c.restart_at && *c.restart_at <= now) start(c);
        if (c.restart_at) take(*c.restart_at);
      }
      if (faults_) {
        faults_->step();
        write_report();
        if (auto t = faults_->next_wake()) take(*t);
      }
      std::optional<core::Duration> timeout;
      if (next) timeout = std::max(core::Duration::zero(), *next - clock_.now());
      const int sig = signals.wait(timeout);
      if (sig == SIGTERM || sig == SIGINT) {
        stop_all(sig);
        write_report();
        return 0;
      }
    }
  }

 private:
  void say(const std::string& line) { out_ << "lvmagp run: " << line << "\n" << std::flush; }

  // --report: what the faults did so far (rewritten whole, then renamed, so a reader never sees
  // half a file).
  void write_report() {
    if (!faults_ || report_.empty()) return;
    const std::string tmp = report_ + ".tmp";
    std::ofstream out(tmp, std::ios::trunc);
    out << faults_->report().dump(2) << "\n";
    std::error_code ec;
    if (out.flush()) std::filesystem::rename(tmp, report_, ec);  // else the last one stays
  }

  void start(Supervised& c) {
    c.restart_at.reset();
    if (const auto held = faults_ ? faults_->held_until(c.index) : std::nullopt;
        held && *held > clock_.now()) {
      c.restart_at = *held;
      say(fmt::format("restart {} when its injected crash is over, in {:.1f} s", c.spec->name,
                      std::chrono::duration<double>(*held - clock_.now()).count()));
      return;
    }
    // Its own process group: Ctrl-C reaches the supervisor alone, and each child gets one SIGTERM
    // (a second could arrive after its handler has gone and kill it mid-shutdown).
    auto argv =
        faults_ ? faults_->argv_for(c.index) : core::Result<std::vector<std::string>>(c.spec->argv);
    if (!argv) {
      say(fmt::format("cannot start {}: {}", c.spec->name, argv.error().message));
      schedule_restart(c, c.backoff.on_exit(0.0, 127));
      return;
    }
    // A line in the child's own log marks where each of its runs begins.
    std::ofstream(c.spec->log_path, std::ios::app)
        << "lvmagp run: starting " << c.spec->name << ": " << deploy::shell_line(*argv) << "\n";
    auto p = ChildProcess::spawn(*argv, c.spec->log_path, c.spec->log_path, true);
    c.started_at = clock_.now();
    if (!p) {
      // fork or the log failed: worth another try later, like a crash.
      say(fmt::format("cannot start {}: {}", c.spec->name, p.error().message));
      schedule_restart(c, c.backoff.on_exit(0.0, 127));
      return;
    }
    c.process = std::move(*p);
    if (faults_) faults_->child_started(c.index, c.process->pid());
    say(fmt::format("start {} pid {} (log {})", c.spec->name, c.process->pid(), c.spec->log_path));
  }

  void reap(Supervised& c) {
    if (!c.process) return;
    const std::optional<int> status = c.process->exit_status();
    if (!status) return;
    const double ran_s = std::chrono::duration<double>(clock_.now() - c.started_at).count();
    say(fmt::format("exit {} pid {} status {} after {:.1f} s", c.spec->name, c.process->pid(),
                    describe_status(*status), ran_s));
    c.process.reset();
    if (faults_) faults_->child_exited(c.index);
    schedule_restart(c, c.backoff.on_exit(ran_s, *status));
  }

  void schedule_restart(Supervised& c, const deploy::RestartDecision& d) {
    if (d.give_up) {
      c.given_up = true;
      say(
          fmt::format("give up {}: {} exits in a row with status 1 (actor name taken) or 2 (bad "
                      "arguments); not starting it again (see {})",
                      c.spec->name, d.fatal_in_a_row, c.spec->log_path));
      return;
    }
    c.restart_at = clock_.now() + std::chrono::duration_cast<core::Duration>(
                                      std::chrono::duration<double>(d.delay_s));
    say(fmt::format("restart {} in {} s (failure {} in a row)", c.spec->name, d.delay_s,
                    d.failures));
  }

  // SIGTERM to every child at once, then each gets what is left of the grace before SIGKILL.
  void stop_all(int sig) {
    if (faults_) faults_->finish();  // a stopped guider could not take its SIGTERM
    std::size_t running = 0;
    for (auto& c : children_) {
      if (c.process && !c.process->exit_status()) {
        c.process->terminate();
        ++running;
      }
    }
    say(fmt::format("{}: stopping {} children", sig == SIGTERM ? "SIGTERM" : "SIGINT", running));
    const core::TimePoint end = clock_.now() + kStopGrace;
    for (auto& c : children_) {
      if (!c.process) continue;
      c.process->stop(std::max(core::Duration::zero(), end - clock_.now()));
      say(fmt::format("stopped {} pid {} status {}", c.spec->name, c.process->pid(),
                      describe_status(*c.process->exit_status())));
      c.process.reset();
    }
    say("all children stopped");
  }

  core::Clock& clock_;
  std::ostream& out_;
  FaultInjector* faults_;
  std::string report_;
  std::vector<Supervised> children_;
};

void print_dry_run(const deploy::Deployment& d, const RunOptions& o, std::ostream& out) {
  auto url = actor::parse_amqp_url(d.broker);
  out << "lvmagp run --dry-run: " << d.children.size() << " processes from " << o.file << " on "
      << (url ? url->redacted() : d.broker) << "; nothing started\n";
  for (const auto& c : d.children) {
    // The children get the broker's password on their command line; the printout does not.
    std::vector<std::string> argv = c.argv;
    for (auto& a : argv)
      if (a.starts_with("amqp://") || a.starts_with("amqps://"))
        if (auto u = actor::parse_amqp_url(a)) a = u->redacted();
    out << c.name << ": " << deploy::shell_line(argv) << "\n"
        << "  log: " << c.log_path << "\n";
  }
}

void print_faults(const deploy::Deployment& d, const deploy::RunFaults& f, std::ostream& out) {
  for (const auto& p : f.process)
    out << "fault " << to_string(p.kind) << " on " << p.target << " at " << p.at_s << " s for "
        << p.duration_s << " s (" << p.location << ")\n";
  for (const auto& [child, list] : f.device)
    for (const auto& x : list)
      out << "fault " << sim_devices::to_string(x.kind) << " on " << x.target << " at " << x.at_s
          << " s for " << x.duration_s << " s, by "
          << d.children.at(static_cast<std::size_t>(child)).name << "\n";
}

int run_deployment(const RunOptions& o, Context& ctx) {
  // Blocked before anything else runs, so no thread of this process takes SIGTERM by default.
  BlockedSignals signals({SIGCHLD, SIGTERM, SIGINT});
  const auto self = self_executable();
  if (!self) {
    ctx.err << "lvmagp run: cannot read /proc/self/exe to start the children\n";
    return 2;
  }
  deploy::DeployInputs in;
  in.executable = *self;
  in.amqp = o.amqp;
  in.log_dir = o.log_dir;
  if (const char* env = std::getenv("LVMAGP_AMQP_URL")) in.env_amqp = env;
  auto d = deploy::load_deployment(o.file, in);
  if (!d) {
    ctx.err << "lvmagp run: " << d.error().message << "\n";
    return d.error().code == core::ErrorCode::kUnavailable ? 4 : 2;
  }
  if (!o.web.empty()) {
    // The page observes the same broker; supervised and restarted as the actors are.
    deploy::ChildSpec web;
    web.name = "web";
    web.kind = "web";
    web.argv = {*self, "web", "--listen", o.web, "--amqp", d->broker};
    web.log_path = (std::filesystem::path(d->log_dir) / "web.log").string();
    web.location = "--web";
    d->children.push_back(std::move(web));
  }
  std::optional<deploy::RunFaults> faults;
  if (!o.faults.empty()) {
    auto f = deploy::load_run_faults(o.faults, *d);
    if (!f) {
      ctx.err << "lvmagp run: --faults " << o.faults << ": " << f.error().message << "\n";
      return 2;
    }
    faults = std::move(*f);
  } else if (!o.report.empty()) {
    ctx.err << "lvmagp run: --report needs --faults (it reports what the faults did)\n";
    return 2;
  }
  if (o.dry_run) {
    print_dry_run(*d, o, ctx.out);
    if (faults) print_faults(*d, *faults, ctx.out);
    return 0;
  }
  std::error_code ec;
  std::filesystem::create_directories(d->log_dir, ec);
  for (const auto& c : d->children) {
    if (!std::ofstream(c.log_path, std::ios::app)) {
      ctx.err << "lvmagp run: cannot write the log " << c.log_path << ": "
              << (ec ? ec.message() : std::string(std::strerror(errno))) << "\n";
      return 2;
    }
  }
  core::RealClock clock;
  std::optional<FaultInjector> injector;
  if (faults)
    injector.emplace(*d, std::move(*faults), *self, clock, [&ctx](const std::string& line) {
      ctx.out << "lvmagp run: " << line << "\n" << std::flush;
    });
  Supervisor supervisor(*d, clock, ctx.out, injector ? &*injector : nullptr, o.report);
  return supervisor.run(signals);
}

}  // namespace

void add_run_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* c = app.add_subcommand(
      "run",
      "Start an observatory as one process per actor from a deployment YAML and supervise it");
  c->add_option("deploy", o->file, "deployment YAML (etc/deploy-sim.yaml)")->required();
  c->add_option("--amqp", o->amqp,
                "broker URL amqp://user:password@host:port/vhost; overrides the file's broker "
                "(fallback: LVMAGP_AMQP_URL)");
  c->add_option("--log-dir", o->log_dir,
                std::string("directory of the per-actor logs; overrides the file's log_dir "
                            "(default: ") +
                    std::string(deploy::kDefaultLogDir) + ")");
  c->add_option("--web", o->web,
                "also run `lvmagp web --listen HOST:PORT` on the broker (the operator's page)");
  c->add_option("--faults", o->faults,
                "YAML list of faults to inject, {at_s, kind, target, duration_s}: actor-crash, "
                "guider-pause, broker-restart and the simulator's kinds (docs/faults.md)");
  c->add_option("--report", o->report,
                "--faults: write what each fault did to this JSON file (kept up to date)");
  c->add_flag("--dry-run", o->dry_run, "print each child's argv and log path; start nothing");
  c->callback([o, &ctx] { ctx.exit_code = run_deployment(*o, ctx); });
}

}  // namespace lvmagp::app
