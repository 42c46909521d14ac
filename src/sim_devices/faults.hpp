// sim_devices/faults.hpp: faults injected into the simulated observatory (lvmagp demo --faults):
// a schedule read from YAML, the devices of a telescope wrapped so that they misbehave while a
// fault of theirs is active, and what each fault did to the guider (detected, recovered, frames
// lost) for the demo's report.
//
// A faults file is a list of {at_s, kind, target, duration_s}: at_s seconds after the run's start
// (>= 0, before the run's end), for duration_s > 0 seconds. Kinds and their targets:
//   camera-hang        TEL.CAMERA  an exposure never answers while the fault lasts (the guider's
//                                  deadline must give up on it); status() hangs too
//   camera-corrupt     TEL.CAMERA  frames come back as garbage pixels with no pointing cards
//   camera-disconnect  TEL.CAMERA  every call fails at once, kUnavailable
//   kmirror-hang       TEL         K-mirror calls never answer
//   focuser-hang       TEL         focuser calls never answer
//   mount-offset-stall TEL         offsets are not executed; each answers after its own time-out
//                                  with ok (lvmpwi's "Timed out applying offset." warning)
//   mount-disconnect   TEL         the mount stops (no tracking) and every call fails kUnavailable
//   clouds             site        transparency 0 at every telescope
//   guider-pause       TEL         the guider's process stopped: its device calls are neither
//                                  sent nor their answers read until the pause ends (its own
//                                  timers still run); `lvmagp demo` only, the wrapped devices
//                                  being the guider's
//   disk-full          TEL         the telescope's agcam frames cannot be written: each exposure
//                                  reads out, then fails kIo ("No space left on device")
// Bad input (an unknown kind or target, a time outside the run, a missing key) is a kParse error
// naming the file, line and key, before anything runs. Single-threaded: the executor's thread.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "actor/executor.hpp"
#include "core/config.hpp"
#include "devices/telescope.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::sim_devices {

enum class FaultKind {
  kCameraHang,
  kCameraCorrupt,
  kCameraDisconnect,
  kKMirrorHang,
  kFocuserHang,
  kMountOffsetStall,
  kMountDisconnect,
  kClouds,
  kGuiderPause,
  kDiskFull,
};

std::string_view to_string(FaultKind kind);  // "camera-hang", ...

struct Fault {
  double at_s = 0.0;  // from the run's start
  FaultKind kind = FaultKind::kCameraHang;
  std::string target;  // "sci.east", "sci" or "site" (see the kinds above)
  double duration_s = 0.0;
};

// What a fault did, filled while the run goes on. Times in seconds of the clock; nullopt: never.
struct FaultRecord {
  Fault fault;
  std::string telescope;  // the fault's telescope ("" for the site)
  // Fault start -> the first call it failed at once or that the guider gave up on; never for
  // the faults that answer (corrupt frames, stalled offsets, clouds), which the guider only sees
  // as frames it cannot measure, nor for a hang the guider waited out.
  std::optional<double> detected_after_s;
  std::optional<double> recovered_after_s;  // fault end -> the next guide correction
                                            // (the site's: the last telescope's)
  std::map<std::string, double, std::less<>> resumed_after_s;  // per telescope

  // A telescope's fault, or the site's (every telescope's).
  bool concerns(std::string_view tel) const { return telescope == tel || telescope.empty(); }
  int frames_lost = 0;             // exposures that gave no usable frame meanwhile
  int mount_limit_violations = 0;  // mount commands refused as outside its limits
};

// The faults of `root` (a YAML list), checked against the known telescopes and their cameras and
// the run's length, sorted by start.
struct FaultTargets {
  std::vector<std::string> telescopes;
  std::vector<std::string> cameras;   // "sci.east", ...
  std::vector<std::string> kmirrors;  // telescopes with a K-mirror
};
// The targets of the chosen telescopes of `config` (unknown names are skipped).
FaultTargets fault_targets(const core::ObservatoryConfig& config,
                           const std::vector<std::string>& telescopes);
// One entry of such a list, checked as parse_faults checks each.
core::Result<Fault> parse_fault(const core::ConfigNode& node, const FaultTargets& targets,
                                double run_s);
// `f` as one line of a faults file ("- {at_s: 5, kind: clouds, target: site, duration_s: 30}"),
// which parse_faults reads back to `f`.
std::string fault_yaml(const Fault& f);
core::Result<std::vector<Fault>> parse_faults(const core::ConfigNode& root,
                                              const FaultTargets& targets, double run_s);
core::Result<std::vector<Fault>> load_faults(const std::string& path, const FaultTargets& targets,
                                             double run_s);

// The schedule of one run, shared by the wrapped devices.
class FaultSchedule {
 public:
  FaultSchedule(std::vector<Fault> faults, core::TimePoint start);
  // The fault of `kind` on `target` active at t, or -1.
  int active(FaultKind kind, std::string_view target, core::TimePoint t) const;
  core::TimePoint starts(int fault) const;
  core::TimePoint ends(int fault) const;
  // Bookkeeping by the wrapped devices.
  void failed_call(int fault, core::TimePoint t);
  void lost_frame(std::string_view telescope, core::TimePoint t);
  // The telescope's guider sent a guide correction (its correction_applied keyword): recovery.
  void guide_offset(std::string_view telescope, core::TimePoint t);
  void limit_violation(std::string_view telescope, core::TimePoint t);
  const std::vector<FaultRecord>& records() const { return records_; }

 private:
  std::vector<FaultRecord> records_;
  core::TimePoint start_;
};

// `devices` wrapped: each call checks the schedule for a fault of its own and misbehaves as its
// kind says while it is active, else forwards; the mount books the motions refused as outside its
// limits. The schedule and executor must outlive them.
devices::TelescopeDevices with_faults(devices::TelescopeDevices devices,
                                      std::shared_ptr<FaultSchedule> schedule,
                                      actor::Executor& executor);

// Puts the schedule's clouds into the observatory (SimulatedObservatory::add_cloud) and the
// mount-disconnects on the executor's clock (sim::MountSim::set_connected off at their start, on
// at their end, so that the mount stops tracking meanwhile).
core::Status arm_faults(sim::SimulatedObservatory& observatory, const FaultSchedule& schedule,
                        actor::Executor& executor);

}  // namespace lvmagp::sim_devices
