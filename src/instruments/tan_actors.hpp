// instruments/tan_actors.hpp: lvm.<tel>.foc, lvm.<tel>.km and lvm.spec.fibsel, the lvmtan
// command sets over any devices::Focuser, KMirror and FiberSelector (reference/lvm-software.md
// §4.2).
//
// Common commands: status, isReachable, isAtHome, isMoving, isAtLimit, getPosition [UNIT],
// getDeviceEncoderPosition [UNIT], getVelocity, moveAbsolute POSITION [UNIT], moveRelative
// POSITION [UNIT], moveToHome [UNIT], stop. UNIT is lvmtan's plain string (click type str,
// default ""), matched in any case ("deg", "DEG"); "" is the device's default unit below (STEPS
// for getDeviceEncoderPosition, as lvmtan); an unknown unit fails naming it and the known ones.
// K-mirror: slewStart RA_H DEC_D [--offset_angle DEG] [--seg_time S]
// [--seg_min_num N] [--degNCP DEG], slewAdjust [--offset_angle DEG] [--seg_min_num N], slewStop.
// Fiber selector: moveToNamedPosition NAME, getNamedPosition NAME, listNamedPositions; its
// moveAbsolute takes a target within one turn [0, FULLTURN) and moveRelative less than a turn
// (gort moves the mask by its mask_positions steps and by `moveRelative 500`).
// Moves stream `i` status every stream_period_s while they run and finish with the full
// status; a move while moving fails (LvmTanMotorIsStillMoving), a target beyond the travel or an
// unknown position fails with a clear `f` and the device does not move.
//
// Units (lvmtan's CFG.TRANS lines, read as value = scale * steps + offset):
//   focuser  STEPS; DT = 0.002 * steps + 40 (TRANS.DT [0.002, -20000]: steps = 500 (DT - 40));
//            UM = 0.001 * steps + 21 (TRANS.UM [0.001, -21000]); default DT (what gort and
//            lvmguider send and read);
//   K-mirror STEPS; DEG = steps / 18000 - 135 (mechanical, home at -135); SKY = steps / 9000 -
//            270 (the image turns twice as fast); default DEG;
//   wheel    STEPS; DEG = steps / 49.8296 (TRANS.DEG [49.8296, 0] steps per degree); default
//            STEPS.
// Status keywords beyond lvmtan's (so proxies can rebuild the interface state): focuser
// Travel{Min, Max, Unit} and BenchTemperature; K-mirror Slewing; wheel NamedPosition.
#pragma once

#include <memory>
#include <string>

#include "actor/executor.hpp"
#include "actor/transport.hpp"
#include "devices/fiber_selector.hpp"
#include "devices/focuser.hpp"
#include "devices/kmirror.hpp"
#include "instruments/instrument_actor.hpp"

namespace lvmagp::instruments {

struct TanActorOptions {
  // Actor name, e.g. "lvm.sci.foc". Required.
  std::string name;
  // Period of the `i` status stream while a move runs, s (lvmtan: 0.3). Default 0.3.
  double stream_period_s = 0.3;

  core::Status validate() const;
};

// One unit of a device: value = scale * steps + offset.
struct TanUnit {
  std::string name;
  double scale = 1.0;
  double offset = 0.0;
  double to_unit(double steps) const { return scale * steps + offset; }
  double to_steps(double value) const { return (value - offset) / scale; }
};

// The unit tables above (first entry = default unit).
std::vector<TanUnit> focuser_units();
std::vector<TanUnit> kmirror_units();
std::vector<TanUnit> fiber_selector_units();

// The keyword schemas.
actor::Json focuser_schema();
actor::Json kmirror_schema();
actor::Json fiber_selector_schema();

core::Result<std::unique_ptr<InstrumentActor>> make_focuser_actor(
    const TanActorOptions& options, std::shared_ptr<devices::Focuser> focuser,
    actor::Transport& transport, actor::Executor& executor);
core::Result<std::unique_ptr<InstrumentActor>> make_kmirror_actor(
    const TanActorOptions& options, std::shared_ptr<devices::KMirror> kmirror,
    actor::Transport& transport, actor::Executor& executor);
core::Result<std::unique_ptr<InstrumentActor>> make_fiber_selector_actor(
    const TanActorOptions& options, std::shared_ptr<devices::FiberSelector> fiber_selector,
    actor::Transport& transport, actor::Executor& executor);

}  // namespace lvmagp::instruments
