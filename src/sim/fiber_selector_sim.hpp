// sim/fiber_selector_sim.hpp: the simulated lvm.spec.fibsel wheel (PI rotation stage).
//
// Positions are motor steps on a wheel of FULLTURN = 17939 steps (lvmtan TRANS.DEG = 49.8296
// steps/deg); the 24 named holes P1-1 ... P2-12 are the lvmtan/gort mask positions
// (reference/lvm-software.md §4.2). A move runs at a constant speed the short way round, on the
// injected clock (position is a function of clock.now(), motion_end() says when it stops).
// Refused with nothing changed: an unknown name (kNotFound, listing the names), a move while
// moving (kBusy), a non-finite step count (kInvalidArgument). Not thread-safe. No exceptions.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/clock.hpp"
#include "core/result.hpp"

namespace lvmagp::sim {

struct NamedPosition {
  std::string name;
  std::int64_t steps = 0;
};

// The 24 LVM holes (lvm.spec.fibsel-dev.conf, gort telescopes.mask_positions).
std::vector<NamedPosition> lvm_fiber_positions();

inline constexpr std::int64_t kFiberSelectorFullTurnSteps = 17939;

struct FiberSelectorOptions {
  // Wheel speed, steps/s, > 0. Default 3000 (a half turn in 3 s).
  double speed_steps_per_s = 3000.0;
  // Fixed time per move, s, >= 0. Default 0.5.
  double move_overhead_s = 0.5;
  // Named positions; default the LVM table.
  std::vector<NamedPosition> positions = lvm_fiber_positions();
  // Position at start-up (a name from `positions`). Default "P1-1".
  std::string initial_position = "P1-1";

  core::Status validate() const;
};

struct FiberSelectorStatus {
  std::int64_t position_steps = 0;  // in [0, FULLTURN)
  double position_deg = 0.0;        // steps / 49.8296
  std::string named_position;       // empty unless at a named position and idle
  bool moving = false;
  bool reachable = true;
};

class FiberSelectorSim {
 public:
  static core::Result<FiberSelectorSim> create(const FiberSelectorOptions& options,
                                               core::Clock& clock);

  core::Status move_to_named_position(std::string_view name);
  // Any step count; taken modulo FULLTURN.
  core::Status move_absolute_steps(double steps);
  core::Status move_relative_steps(double steps);
  core::Status stop();

  FiberSelectorStatus status() const;
  std::optional<core::TimePoint> motion_end() const;
  const std::vector<NamedPosition>& positions() const { return options_.positions; }

 private:
  FiberSelectorSim(const FiberSelectorOptions& options, core::Clock& clock, std::int64_t start);
  double position_at(core::TimePoint t) const;  // unwrapped steps
  core::Status start_move(double target_unwrapped);

  FiberSelectorOptions options_;
  core::Clock* clock_;
  double from_steps_ = 0.0, to_steps_ = 0.0;
  core::TimePoint move_start_{}, move_end_{};
};

}  // namespace lvmagp::sim
