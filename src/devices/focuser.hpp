// devices/focuser.hpp: a focus stage in lvmtan's DT units (1 DT = 500 steps of the PI M-413).
//
// move_*() return when the motion has ended, with the reported position. A target beyond the
// travel fails with kOutOfRange and the stage does not move; a move while moving fails with
// kBusy (lvmtan's LvmTanMotorIsStillMoving).
#pragma once

#include "devices/async.hpp"

namespace lvmagp::devices {

struct FocuserState {
  double position_dt = 0.0;  // reported (encoder) position
  bool moving = false;
  bool at_home = false;
  bool at_limit = false;
  double min_dt = 0.0, max_dt = 0.0;    // travel
  double bench_temperature_degc = 0.0;  // the bench sensor next to it (NaN when unknown)
};

class Focuser {
 public:
  virtual ~Focuser() = default;
  virtual Async<FocuserState> status() = 0;
  virtual Async<FocuserState> move_absolute_dt(double position_dt) = 0;
  virtual Async<FocuserState> move_relative_dt(double delta_dt) = 0;
  virtual Async<FocuserState> move_to_home() = 0;
  virtual AsyncStatus stop() = 0;
};

}  // namespace lvmagp::devices
