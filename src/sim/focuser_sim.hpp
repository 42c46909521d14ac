// sim/focuser_sim.hpp: a simulated lvmtan focuser (PI M-413.12S stage) in DT units.
//
// Positions are lvmtan DT units (DT = 0.002 (steps + 20000), core/config.hpp FocuserConfig):
// travel and home come from the observatory config (-2..82 DT, home 40). A move runs at a
// constant speed on the injected clock: commands return at once, the position is a function of
// clock.now() (no timers, no threads), and motion_end() says when it stops. Like lvmtan a move
// is refused while the stage moves (kBusy) and a target beyond the travel is refused (kOutOfRange)
// with nothing changed. Hidden truth (read only through sim/truth.hpp): the stage's lost motion
// (backlash) on reversal and the true best focus, which moves with the bench temperature.
// Not thread-safe: drive one simulator from one thread (the clock's). No exceptions.
#pragma once

#include <cstdint>
#include <optional>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/result.hpp"

namespace lvmagp::sim {

struct FocuserSimOptions {
  // Stage speed, DT/s, > 0. Default 1 (500 steps/s).
  double speed_dt_per_s = 1.0;
  // Fixed time each move takes on top of travel (controller round trip), s, >= 0. Default 0.2.
  double move_overhead_s = 0.2;
  // Lost motion on a reversal, DT, >= 0 (hidden). Default 0.01 (5 steps).
  double backlash_dt = 0.01;
  // True best focus at the reference temperature, DT, before the seeded scatter. Default 40
  // (lvmguider's guess; the LVM temperature table spans 35-43).
  double best_focus_dt = 40.0;
  // Seeded scatter of the best focus per focuser, DT rms, >= 0. Default 1.
  double best_focus_scatter_dt = 1.0;
  // Change of the true best focus with bench temperature, DT per deg C. Default -0.5 (a metal
  // bench shrinking as it cools moves the focus by ~8 DT over a 15 C season).
  double focus_dt_per_degc = -0.5;
  // Temperature at which best_focus_dt holds, deg C. Default 10.
  double reference_temperature_degc = 10.0;

  core::Status validate() const;
};

struct FocuserStatus {
  double position_dt = 0.0;  // reported (encoder) position, DT
  std::int64_t position_steps = 0;
  bool moving = false;
  bool at_home = false;   // at the home position after moveToHome
  bool at_limit = false;  // at either travel limit
  bool reachable = true;
  double velocity_dt_per_s = 0.0;
};

// DT <-> motor steps (lvmtan TRANS.DT = [0.002, -20000]).
double focuser_steps_to_dt(double steps);
double focuser_dt_to_steps(double dt);

class FocuserSim {
 public:
  // The focuser starts at home. `seed` sets the hidden best-focus scatter.
  static core::Result<FocuserSim> create(const core::FocuserConfig& config,
                                         const FocuserSimOptions& options, core::Clock& clock,
                                         std::uint64_t seed);

  core::Status move_absolute(double target_dt);
  core::Status move_relative(double delta_dt);
  core::Status move_to_home();
  // Stops where the stage is now; fine when idle.
  core::Status stop();

  FocuserStatus status() const;
  double position_dt() const;
  // When the current move ends (nullopt when idle).
  std::optional<core::TimePoint> motion_end() const;
  const core::FocuserConfig& config() const { return config_; }

 private:
  friend struct TruthAccess;
  FocuserSim(const core::FocuserConfig& config, const FocuserSimOptions& options,
             core::Clock& clock, std::uint64_t seed);
  double position_at(core::TimePoint t) const;
  core::Status start_move(double target_dt, bool homing);
  // Truth: where the stage really is (reported minus the lost motion) and the true best focus.
  double true_position_dt(core::TimePoint t) const;
  double true_best_focus_dt(double bench_degc) const;

  core::FocuserConfig config_;
  FocuserSimOptions options_;
  core::Clock* clock_;
  double best_focus_offset_dt_ = 0.0;
  double from_dt_ = 0.0, to_dt_ = 0.0;
  core::TimePoint move_start_{}, move_end_{};
  int direction_ = 0;  // of the last move: +1, -1, 0 (none yet)
  bool homed_ = true;
};

}  // namespace lvmagp::sim
