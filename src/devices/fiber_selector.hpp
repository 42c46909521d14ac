// devices/fiber_selector.hpp: the spec telescope's fiber selector (a PI wheel, 24 named holes).
//
// move_to() returns when the wheel stands at the named position (e.g. "P1-1"); an unknown name
// fails with kNotFound naming the known ones, the wheel left where it was.
#pragma once

#include <string>
#include <vector>

#include "devices/async.hpp"

namespace lvmagp::devices {

struct FiberSelectorState {
  double position_steps = 0.0;
  std::string named_position;  // empty unless idle at a named position
  bool moving = false;
};

class FiberSelector {
 public:
  virtual ~FiberSelector() = default;
  virtual Async<FiberSelectorState> status() = 0;
  virtual Async<FiberSelectorState> move_to(std::string position) = 0;
  virtual Async<std::vector<std::string>> positions() = 0;
};

}  // namespace lvmagp::devices
