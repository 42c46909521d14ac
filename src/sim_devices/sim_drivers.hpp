// sim_devices/sim_drivers.hpp: the device interfaces implemented directly over the simulated
// observatory (sim::MountSim, FocuserSim, KMirrorSim, FiberSelectorSim, CameraSim).
//
// Each call forwards to the simulator and then waits on the Executor (so on the injected clock)
// until the KNOWN end of the motion (motion_end(), settled_at(), the camera's read-out callback):
// one clock timer per wait, no polling. The drivers report what the simulators REPORT and never
// read sim/truth.hpp. Bad input fails as the simulator says (kInvalidArgument, kOutOfRange, kBusy,
// kNotFound, kUnavailable) with the device unchanged. Threads: a driver, its simulator and its
// Executor share one thread (the clock's under run_virtual, the executor's under run()); the
// simulators and the Executor must outlive the drivers and any call in flight. No exceptions.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "actor/executor.hpp"
#include "devices/telescope.hpp"
#include "sim/observatory.hpp"

namespace lvmagp::sim_devices {

class SimMount final : public devices::Mount {
 public:
  SimMount(sim::MountSim& mount, actor::Executor& executor) : mount_(mount), ex_(executor) {}
  devices::Async<devices::MountState> status() override;
  devices::AsyncStatus goto_ra_dec_j2000(core::SkyPosition target) override;
  devices::AsyncStatus goto_alt_az(core::Angle altitude, core::Angle azimuth) override;
  devices::AsyncStatus offset(const devices::MountOffset& offset) override;
  devices::AsyncStatus wait_settled(double axis_error_arcsec, double timeout_s) override;
  devices::AsyncStatus set_tracking(bool on) override;
  devices::AsyncStatus park() override;
  devices::AsyncStatus stop() override;
  devices::Async<devices::PointingModelState> model_add_point(core::SkyPosition actual) override;
  devices::Async<devices::PointingModelState> model_set_enabled(std::vector<int> points,
                                                                bool enabled) override;
  devices::Async<devices::PointingModelState> model_delete_points(std::vector<int> points) override;
  devices::Async<devices::PointingModelState> model_clear() override;
  devices::Async<devices::PointingModelState> model_save(std::string filename) override;
  devices::Async<devices::PointingModelState> model_load(std::string filename) override;

 private:
  devices::PointingModelState model() const;
  asio::awaitable<core::Status> wait_motion();
  // ok when settled, kTimeout when `deadline` came first.
  asio::awaitable<core::Status> wait_settled_until(double axis_error_arcsec,
                                                   core::TimePoint deadline);
  sim::MountSim& mount_;
  actor::Executor& ex_;
};

class SimFocuser final : public devices::Focuser {
 public:
  // `bench_temperature` (may be null) gives the bench sensor's reading at a time (the weather's
  // reported BENTEMPI, not a truth).
  SimFocuser(sim::FocuserSim& focuser, actor::Executor& executor,
             std::function<double(core::TimePoint)> bench_temperature = {})
      : focuser_(focuser), ex_(executor), bench_(std::move(bench_temperature)) {}
  devices::Async<devices::FocuserState> status() override;
  devices::Async<devices::FocuserState> move_absolute_dt(double position_dt) override;
  devices::Async<devices::FocuserState> move_relative_dt(double delta_dt) override;
  devices::Async<devices::FocuserState> move_to_home() override;
  devices::AsyncStatus stop() override;

 private:
  devices::Async<devices::FocuserState> finish(core::Status started);
  devices::FocuserState state() const;
  sim::FocuserSim& focuser_;
  actor::Executor& ex_;
  std::function<double(core::TimePoint)> bench_;
};

class SimKMirror final : public devices::KMirror {
 public:
  SimKMirror(sim::KMirrorSim& kmirror, actor::Executor& executor)
      : kmirror_(kmirror), ex_(executor) {}
  devices::Async<devices::KMirrorState> status() override;
  devices::Async<devices::KMirrorState> move_absolute_deg(double position_deg) override;
  // Returns once the approach move is done and the derotation trajectory runs.
  devices::AsyncStatus slew_start(core::SkyPosition target, double offset_angle_deg) override;
  devices::AsyncStatus slew_adjust(double offset_angle_deg) override;
  devices::AsyncStatus slew_stop() override;
  devices::Async<devices::KMirrorState> move_to_home() override;
  devices::AsyncStatus park() override;

 private:
  devices::Async<devices::KMirrorState> finish(core::Status started);
  devices::KMirrorState state() const;
  sim::KMirrorSim& kmirror_;
  actor::Executor& ex_;
};

class SimFiberSelector final : public devices::FiberSelector {
 public:
  SimFiberSelector(sim::FiberSelectorSim& selector, actor::Executor& executor)
      : selector_(selector), ex_(executor) {}
  devices::Async<devices::FiberSelectorState> status() override;
  devices::Async<devices::FiberSelectorState> move_to(std::string position) override;
  devices::Async<std::vector<std::string>> positions() override;
  devices::Async<devices::FiberSelectorState> move_absolute_steps(double steps) override;
  devices::Async<devices::FiberSelectorState> move_relative_steps(double steps) override;

 private:
  devices::FiberSelectorState state() const;
  sim::FiberSelectorSim& selector_;
  actor::Executor& ex_;
};

class SimCamera final : public devices::Camera {
 public:
  // `name` is the short camera name ("east").
  SimCamera(std::string name, sim::CameraSim& camera, actor::Executor& executor)
      : name_(std::move(name)), camera_(camera), ex_(executor) {}
  const std::string& name() const override { return name_; }
  devices::Async<devices::CameraState> status() override;
  // Waits for the read-out end (the simulator's callback, posted into the Executor); a cancelled
  // call aborts the exposure.
  devices::Async<devices::Frame> expose(devices::ExposeRequest request) override;

 private:
  std::string name_;
  sim::CameraSim& camera_;
  actor::Executor& ex_;
};

// One telescope's fibres in the simulated spectrograph (SimulatedObservatory::fibre_exposure):
// expose() waits the exposure time on the executor's clock, then extracts the counts.
class SimSpectrograph final : public devices::Spectrograph {
 public:
  SimSpectrograph(sim::SimulatedObservatory& observatory, std::string telescope,
                  actor::Executor& executor)
      : observatory_(observatory), telescope_(std::move(telescope)), ex_(executor) {}
  devices::Async<devices::FibreExposure> expose(double exptime_s) override;

 private:
  sim::SimulatedObservatory& observatory_;
  std::string telescope_;
  actor::Executor& ex_;
  std::uint64_t exposures_ = 0;
};

// The drivers of one telescope of `observatory`, in config order; kNotFound for an unknown
// telescope. The observatory and the executor must outlive the returned devices.
core::Result<devices::TelescopeDevices> make_sim_devices(sim::SimulatedObservatory& observatory,
                                                         actor::Executor& executor,
                                                         std::string_view telescope);

}  // namespace lvmagp::sim_devices
