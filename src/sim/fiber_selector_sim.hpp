// sim/fiber_selector_sim.hpp: the simulated lvm.spec.fibsel wheel (PI rotation stage).
//
// The wheel is the telescope's core::FiberSelectorConfig: a turn of full_turn_steps motor steps
// (LVM: 17939; lvmtan TRANS.DEG = 49.8296 steps/deg) and its named holes (LVM: the 24 lvmtan/gort
// mask positions P1-1 ... P2-12, reference/lvm-software.md §4.2). A move runs at a constant speed
// the short way round, on the injected clock (position is a function of clock.now(),
// motion_end() says when it stops). Refused with nothing changed: an unknown name (kNotFound,
// listing the names), a move while moving (kBusy), a non-finite step count (kInvalidArgument).
// Not thread-safe. No exceptions.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/result.hpp"

namespace lvmagp::sim {

struct FiberSelectorOptions {
  // Wheel speed, steps/s, > 0. Default 3000 (a half turn in 3 s).
  double speed_steps_per_s = 3000.0;
  // Fixed time per move, s, >= 0. Default 0.5.
  double move_overhead_s = 0.5;
  // Position at start-up, a name of the wheel's; checked by FiberSelectorSim::create(). Default
  // "P1-1".
  std::string initial_position = "P1-1";

  core::Status validate() const;
};

struct FiberSelectorStatus {
  std::int64_t position_steps = 0;  // in [0, full_turn_steps)
  double position_deg = 0.0;        // steps / 49.8296
  std::string named_position;       // empty unless at a named position and idle
  bool moving = false;
  bool reachable = true;
};

class FiberSelectorSim {
 public:
  // kInvalidArgument for a bad wheel or options, or an initial position the wheel lacks.
  static core::Result<FiberSelectorSim> create(const core::FiberSelectorConfig& wheel,
                                               const FiberSelectorOptions& options,
                                               core::Clock& clock);

  core::Status move_to_named_position(std::string_view name);
  // Any step count; taken modulo full_turn_steps.
  core::Status move_absolute_steps(double steps);
  core::Status move_relative_steps(double steps);
  core::Status stop();

  FiberSelectorStatus status() const;
  std::optional<core::TimePoint> motion_end() const;
  const std::vector<core::FiberPosition>& positions() const { return wheel_.positions; }
  int full_turn_steps() const { return wheel_.full_turn_steps; }

 private:
  FiberSelectorSim(const core::FiberSelectorConfig& wheel, const FiberSelectorOptions& options,
                   core::Clock& clock, std::int64_t start);
  double position_at(core::TimePoint t) const;  // unwrapped steps
  double full() const;                          // steps per turn
  core::Status start_move(double target_unwrapped);

  core::FiberSelectorConfig wheel_;
  FiberSelectorOptions options_;
  core::Clock* clock_;
  double from_steps_ = 0.0, to_steps_ = 0.0;
  core::TimePoint move_start_{}, move_end_{};
};

}  // namespace lvmagp::sim
