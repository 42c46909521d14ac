// devices/fiber_selector.hpp: the spec telescope's fiber selector (a PI wheel, 24 named holes).
//
// move_to() returns when the wheel stands at the named position (e.g. "P1-1"); an unknown name
// fails with kNotFound naming the known ones, the wheel left where it was. The step moves are
// lvmtan's moveAbsolute/moveRelative N STEPS (gort's mask_positions are steps): a target is taken
// within one turn, a relative move goes the way of its sign; a non-finite count fails with
// kInvalidArgument and nothing moves.
#pragma once

#include <string>
#include <vector>

#include "devices/async.hpp"

namespace lvmagp::devices {

struct FiberSelectorState {
  double position_steps = 0.0;
  std::string named_position;  // empty unless idle at a named position
  bool moving = false;
  // Motor steps per turn (lvmtan FULLTURN, LVM 17939); 0 when the driver does not know it.
  int full_turn_steps = 0;
};

class FiberSelector {
 public:
  virtual ~FiberSelector() = default;
  virtual Async<FiberSelectorState> status() = 0;
  virtual Async<FiberSelectorState> move_to(std::string position) = 0;
  virtual Async<std::vector<std::string>> positions() = 0;
  virtual Async<FiberSelectorState> move_absolute_steps(double steps) = 0;
  virtual Async<FiberSelectorState> move_relative_steps(double steps) = 0;
};

}  // namespace lvmagp::devices
