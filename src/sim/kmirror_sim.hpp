// sim/kmirror_sim.hpp: a simulated lvmtan K-mirror derotator (PI MICOS rotation stage).
//
// Angles are the mechanical angle in degrees (lvmtan unit DEG = steps / 18000 - 135; the image
// turns at twice it, optics/kmirror.hpp). Travel 0..4 868 000 steps = [-135, 135.44] deg, home
// -135, park 90. Point-to-point moves run at a constant speed; slewStart(ra, dec, offset_angle)
// starts a derotation trajectory as lvmtan does: a move to the start position less a 300-step
// margin against the direction of motion (so the approach takes up the backlash), then linear
// segments of segment_time_s whose end points are computed segment_min_num segments ahead, each
// from kmirror_angle_for(field map at that time, offset_angle): the field leaving the K-mirror
// keeps PA offset_angle (east of north, of the full-frame +y axis). The field map comes from a
// provider given at creation (the observatory passes the sky-to-focal-plane map of the mount's true
// pointing, or its nominal model of the commanded target). Everything runs on the injected clock:
// segment end points are appended by clock timers (schedule_at), the position is a function of
// clock.now(). Hidden truth (sim/truth.hpp): the mirror's lost motion (backlash) and a zero-point
// error of the home switch. Errors (nothing changes): kInvalidArgument for bad numbers (Dec > 90,
// RA outside [0, 24) h), kOutOfRange beyond the travel, kBusy while moving or with an adjustment
// pending, kUnavailable for slewAdjust without a slew. Not thread-safe; not movable (timers hold
// `this`); the destructor cancels its timers. No exceptions.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "core/angle.hpp"
#include "core/clock.hpp"
#include "core/result.hpp"
#include "optics/kmirror.hpp"
#include "optics/siderostat.hpp"

namespace lvmagp::sim {

// The sky -> focal-plane map (before the K-mirror) at an instant, for the slew's commanded
// target (ICRS); see optics/siderostat.hpp. lvmtan computes it with its own nominal model.
using FieldMapProvider =
    std::function<core::Result<optics::Matrix2>(core::TimePoint, const core::SkyPosition&)>;

struct KMirrorSimOptions {
  // Point-to-point speed, mechanical deg/s, > 0. Default 2 (the `ideal` world). lvmtan's PI
  // MICOS datasheet (config/lvm/common/PI_MICOS_datasheet.conf) runs the motor at
  // VELOCITY.STRAIGHT 499.9936 rev/min with RESOLUTION 200 steps/rev and 180 microsteps, i.e.
  // 36000 microsteps = 2 deg per revolution at TRANS.DEG's 18000 steps/deg: 16.666 deg/s, the
  // `lco` world's (sim/observatory.hpp world_preset).
  double speed_deg_per_s = 2.0;
  // Speed of moveToHome, mechanical deg/s, > 0. Default 10: the datasheet's VELOCITY.HOME
  // 299.9977 rev/min (the 1000-step docking at 100 rev/min is left out), so homing from park
  // (90 -> -135 deg) takes ~23 s, inside gort's 60 s moveToHome time-out.
  double home_speed_deg_per_s = 10.0;
  // Fixed time per move, s, >= 0. Default 0.2.
  double move_overhead_s = 0.2;
  // Travel, mechanical deg (lvmtan: 0..4868000 steps at 18000 steps/deg from -135).
  double min_deg = -135.0;
  double max_deg = 4868000.0 / 18000.0 - 135.0;
  double home_deg = -135.0;
  double park_deg = 90.0;
  // Approach margin of slewStart, steps (lvmtan: 300).
  double backlash_margin_steps = 300.0;
  // Hidden lost motion of the mechanism on a reversal, steps, >= 0. Default 150 (less than the
  // margin, so the margin takes it up).
  double backlash_steps = 150.0;
  // Hidden zero-point error of the home switch, mechanical deg rms (seeded), >= 0. Default 0.02
  // (lvmtan's HOME_OFFSET calibrations differ by 0.4 deg between units; after calibration a few
  // hundredths remain), i.e. ~2.4' of sky PA.
  double zero_error_sigma_deg = 0.02;
  // Hidden gear-ratio error: the mirror turns (1 + e) times the motor's angle from home, e drawn
  // N(0, sigma) per unit, >= 0. Default 0; lco 1e-4 (0.027 deg at the end of the travel).
  double gear_ratio_error_sigma = 0.0;
  // What the observatory's provider derotates (sim/observatory.hpp): true, the true field of the
  // mount's pointing (the ideal world); false, the nominal siderostat model at the commanded
  // target, as lvmtan does (lco). Default true.
  bool derotate_true_field = true;
  // Trajectory segment length, s (lvmtan --seg_time 1), and look-ahead in segments
  // (--seg_min_num 3).
  double segment_time_s = 1.0;
  int segment_min_num = 3;

  core::Status validate() const;
};

struct KMirrorStatus {
  double position_deg = 0.0;  // reported (motor) mechanical angle
  std::int64_t position_steps = 0;
  bool moving = false;   // any motion, including a derotation slew
  bool slewing = false;  // a derotation trajectory is running
  bool at_home = false;
  bool moving_in_positive_direction = false;
  double sky_pa_deg = 0.0;         // the slew's target field PA (offset_angle)
  double offset_in_sky_deg = 0.0;  // sum of slewAdjust offsets
  bool adjustment_pending = false;
  std::string last_error;  // why the last slew stopped by itself ("" if it did not)
};

// Mechanical deg <-> steps (lvmtan TRANS.DEG = [1/18000, -135]).
double kmirror_steps_to_deg(double steps);
double kmirror_deg_to_steps(double deg);

class KMirrorSim {
 public:
  // Starts at home. `seed` draws the hidden zero-point error; `field_map` is what slewStart
  // derotates (required).
  static core::Result<std::unique_ptr<KMirrorSim>> create(const KMirrorSimOptions& options,
                                                          core::Clock& clock, std::uint64_t seed,
                                                          FieldMapProvider field_map);
  ~KMirrorSim();
  KMirrorSim(const KMirrorSim&) = delete;
  KMirrorSim& operator=(const KMirrorSim&) = delete;

  core::Status move_absolute_deg(double target_deg);
  core::Status move_relative_deg(double delta_deg);
  core::Status move_to_home();
  core::Status park();
  // Stops any motion (also a slew) where the mirror is now.
  core::Status stop();

  // lvmtan slewStart RA DEC --offset_angle DEG: ra in hours [0, 24), dec in [-90, 90],
  // offset_angle the target PA in sky deg. Stops a running slew first.
  core::Status slew_start(double ra_hours, double dec_deg, double offset_angle_deg);
  // lvmtan slewAdjust --offset_angle DEG (sky): added to the next segment; only in the current
  // direction of motion, one at a time.
  core::Status slew_adjust(double offset_angle_deg);
  core::Status slew_stop() { return stop(); }

  KMirrorStatus status() const;
  double position_deg() const;
  std::optional<core::TimePoint> motion_end() const;  // nullopt when idle or slewing
  // When the running slew's approach move ends and derotation begins (nullopt when not slewing).
  std::optional<core::TimePoint> trajectory_start() const;
  const KMirrorSimOptions& options() const { return options_; }

 private:
  friend struct TruthAccess;
  KMirrorSim(const KMirrorSimOptions& options, core::Clock& clock, std::uint64_t seed,
             FieldMapProvider field_map);
  struct Knot {
    core::TimePoint time;
    double motor_deg;
    double true_deg;  // mirror angle after the dead band, before the zero-point error
  };
  double motor_at(core::TimePoint t) const;
  double true_at(core::TimePoint t) const;
  void truncate_at(core::TimePoint t);  // motion stops at t
  void append(core::TimePoint t, double motor_deg);
  core::Status start_move(double target_deg, bool homing);
  core::Result<double> trajectory_deg(core::TimePoint t, double near_deg) const;
  core::Result<double> start_solution_deg(core::TimePoint t, double from_deg) const;
  void on_segment();
  void cancel_timer();
  bool busy_moving() const;

  KMirrorSimOptions options_;
  core::Clock* clock_;
  double zero_error_deg_ = 0.0;
  double gear_error_ = 0.0;
  std::deque<Knot> knots_;
  bool homed_ = true;
  // Derotation state.
  bool slewing_ = false;
  FieldMapProvider field_map_;
  double target_pa_deg_ = 0.0;
  core::SkyPosition target_;           // the slew's RA/Dec
  double adjust_total_sky_deg_ = 0.0;  // sum of applied slewAdjust offsets, sky deg
  double pending_adjust_sky_deg_ = 0.0;
  std::optional<core::TimePoint> adjust_done_at_;
  core::TimePoint next_knot_time_{};
  core::TimePoint track_start_{};
  int direction_ = 0;
  std::string last_error_;
  core::TimerId timer_ = 0;
};

}  // namespace lvmagp::sim
