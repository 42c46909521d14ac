// apps/lvmagp/deploy.hpp: what `lvmagp run` starts and when it restarts it, as values.
//
// parse_deployment() turns a deployment YAML (etc/deploy-sim.yaml; README "run") into one
// ChildSpec per process: the argv of this same executable (`lvmagp sim ...`, `lvmagp actor KIND
// ...`), the actor names the child serves and its log file. Backoff is the restart policy of one
// child, fed the child's run time and exit status. Both are pure: no clock, no fork, no signals;
// the loop that spawns, waits and signals is commands_run.cpp. Errors are core::Error values whose
// message starts "file:line: key.path:" (kParse), kUnavailable when no broker is given (exit 4),
// kNotFound/kIo for a file that cannot be read. Nothing throws; values only, no shared state.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/config.hpp"
#include "core/result.hpp"

namespace lvmagp::app::deploy {

// How a dead child is restarted (the deployment's `restart:` map; keys are the field names).
struct RestartOptions {
  // Wait before the first restart of a run of failures, s, > 0. Default 1.
  double initial_s = 1.0;
  // Longest wait between restarts, s, >= initial_s. Default 60.
  double max_s = 60.0;
  // Each further failure in a row multiplies the wait by this, >= 1. Default 2 (doubling).
  double factor = 2.0;
  // A child that ran at least this long before it died starts a new run of failures (its wait is
  // initial_s again), s, > 0. Default 60.
  double reset_after_s = 60.0;
  // Exits in a row with status 1 (another instance of the actor runs on the broker) or 2 (bad
  // arguments) after which the child is not started again: neither heals by waiting. >= 1.
  // Default 3.
  int give_up_after = 3;

  // Errors name the field under `path` ("restart"), its value and the rule.
  core::Status validate(std::string_view path) const;
};

// What to do after a child has exited.
struct RestartDecision {
  bool give_up = false;    // never start it again
  double delay_s = 0.0;    // else: start it again after this wait
  int failures = 0;        // exits in the current run of failures, this one included
  int fatal_in_a_row = 0;  // exits in a row with status 1 or 2, this one included
};

// The restart policy of one child: exponential backoff, reset by a long run, and giving up on
// the exits that waiting does not cure.
class Backoff {
 public:
  explicit Backoff(RestartOptions options = {}) : options_(options) {}

  // The wait after the `failures`-th failure in a row (1-based): initial_s * factor^(failures-1),
  // at most max_s; 0 for failures < 1.
  double next_delay(int failures) const;

  // Records that the child exited after running `ran_for_s` seconds with `status` (its exit
  // status, 128 + N when signal N ended it) and says whether and when to start it again.
  RestartDecision on_exit(double ran_for_s, int status);

  int failures() const { return failures_; }
  const RestartOptions& options() const { return options_; }

 private:
  RestartOptions options_;
  int failures_ = 0;
  int fatal_in_a_row_ = 0;
};

// One process of the deployment.
struct ChildSpec {
  // Its name in messages and its log file's: the actor it serves (lvm.sci.guider), or
  // "sim-<tel>-<tel>..." for a simulator.
  std::string name;
  std::string kind;                 // sim, guider, pwi, foc, km, fibsel, agcam, echo or web
  std::vector<std::string> actors;  // every actor name the child serves
  std::vector<std::string> argv;    // argv[0] is the executable
  std::string log_path;             // <log_dir>/<name>.log, appended to
  std::string location;             // "deploy.yaml:7: processes[1]", for messages
};

// How the broker is stopped and started (the deployment's `broker_control:` map), for the
// broker-restart fault of `lvmagp run --faults`: two argv, each run to its end.
struct BrokerControl {
  std::vector<std::string> stop;   // e.g. [systemctl, stop, rabbitmq-server]
  std::vector<std::string> start;  // returns once the broker answers again
  bool empty() const { return stop.empty() && start.empty(); }
};

struct Deployment {
  std::string broker;  // the URL every child gets as --amqp
  std::string log_dir;
  std::string config;  // the observatory YAML the children get ("" = LVM at LCO)
  RestartOptions restart;
  BrokerControl broker_control;     // empty when the file has none
  std::vector<ChildSpec> children;  // in the file's order
};

// What the command line adds to the file.
struct DeployInputs {
  std::string executable;  // argv[0] of every child: this program (self_executable())
  std::string amqp;        // --amqp: overrides the file's `broker`
  std::string env_amqp;    // LVMAGP_AMQP_URL: used when neither --amqp nor `broker` gives one
  std::string log_dir;     // --log-dir: overrides the file's `log_dir`
};

// The log directory when neither --log-dir nor the file's `log_dir` names one.
inline constexpr std::string_view kDefaultLogDir = "lvmagp-logs";

// The deployment a parsed YAML document describes. Checks everything before anything starts:
// unknown keys and kinds, a missing telescope or name, a telescope the observatory (the file's
// `config:`, read here, else LVM at LCO) does not have or that lacks the kind's device, two
// entries serving the same actor name, a bad `restart:` map, no broker.
core::Result<Deployment> parse_deployment(const core::ConfigNode& root, const DeployInputs& in);
// As parse_deployment, reading the file at `path`.
core::Result<Deployment> load_deployment(const std::string& path, const DeployInputs& in);

// `argv` as one line a shell would read back (words with spaces or quotes single-quoted).
std::string shell_line(const std::vector<std::string>& argv);

}  // namespace lvmagp::app::deploy
