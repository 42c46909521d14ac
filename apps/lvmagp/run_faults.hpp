// apps/lvmagp/run_faults.hpp: the faults `lvmagp run --faults FILE` puts into a deployment, as
// values (docs/faults.md, "Faults in a deployment").
//
// The file is the demo's list of {at_s, kind, target, duration_s} (sim_devices/faults.hpp), at_s
// counted from the supervisor's start, with three more kinds that only a supervisor of processes
// can inject:
//   actor-crash     ACTOR   the process serving the actor (lvm.sci.guider, lvm.sci.agcam, ...)
//                           gets SIGKILL and is not started again before duration_s has passed;
//                           then the restart policy starts it (a host rebooting)
//   guider-pause    TEL     lvm.TEL.guider's process gets SIGSTOP, and SIGCONT after duration_s
//   broker-restart  broker  the deployment's broker_control.stop runs, and broker_control.start
//                           after duration_s (the actors must reconnect by themselves)
// Every other kind is a device fault: given to the `sim` process that serves its telescope (the
// site's clouds: every sim process) as `lvmagp sim --faults FILE`. Bad input (an unknown kind or
// target, a target no process serves, broker-restart without broker_control, a negative time) is
// a kParse error naming the file, line and key, before anything starts. Pure: no clock, no
// signals, no files but the one read.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/config.hpp"
#include "core/result.hpp"
#include "lvmagp/deploy.hpp"
#include "sim_devices/faults.hpp"

namespace lvmagp::app::deploy {

enum class ProcessFaultKind { kActorCrash, kGuiderPause, kBrokerRestart };
std::string_view to_string(ProcessFaultKind kind);  // "actor-crash", ...

struct ProcessFault {
  double at_s = 0.0;  // from the supervisor's start, >= 0
  ProcessFaultKind kind = ProcessFaultKind::kActorCrash;
  std::string target;  // an actor name, a telescope, or "broker"
  double duration_s = 0.0;
  // The child it stops (actor-crash, guider-pause): an index into Deployment::children; -1 for
  // broker-restart.
  int child = -1;
  // The actors asked `ping` once it clears, to tell when they answer again: the crashed child's,
  // the paused guider, or (broker-restart) every actor of the deployment.
  std::vector<std::string> probe_actors;
  std::string location;  // "faults.yaml:3", for messages
};

struct RunFaults {
  std::vector<ProcessFault> process;  // by at_s
  // The device faults of each sim child (an index into Deployment::children), for its --faults.
  std::map<int, std::vector<sim_devices::Fault>> device;
};

// The faults of `root` (a YAML list) against deployment `d` and its observatory.
core::Result<RunFaults> parse_run_faults(const core::ConfigNode& root, const Deployment& d,
                                         const core::ObservatoryConfig& observatory);
// As parse_run_faults, reading the file at `path` and the observatory of d.config.
core::Result<RunFaults> load_run_faults(const std::string& path, const Deployment& d);

// A faults file of `faults` (one fault_yaml line each), which `lvmagp sim --faults` reads.
std::string faults_file_text(const std::vector<sim_devices::Fault>& faults);

}  // namespace lvmagp::app::deploy
