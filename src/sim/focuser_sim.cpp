#include "sim/focuser_sim.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "sim/atmosphere.hpp"
#include "sim/rng.hpp"

namespace lvmagp::sim {

namespace {
core::Status invalid(const char* field, double value, const char* rule) {
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("focuser.{} is {}, {}", field, value, rule));
}
core::Duration seconds(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}
}  // namespace

double focuser_steps_to_dt(double steps) {
  return 0.002 * (steps + 20000.0);
}
double focuser_dt_to_steps(double dt) {
  return dt / 0.002 - 20000.0;
}

core::Status FocuserSimOptions::validate() const {
  if (!(speed_dt_per_s > 0.0 && std::isfinite(speed_dt_per_s)))
    return invalid("speed_dt_per_s", speed_dt_per_s, "must be positive");
  if (!(move_overhead_s >= 0.0 && move_overhead_s < 60.0))
    return invalid("move_overhead_s", move_overhead_s, "must be in [0, 60)");
  if (!(backlash_dt >= 0.0 && backlash_dt < 5.0))
    return invalid("backlash_dt", backlash_dt, "must be in [0, 5)");
  if (!std::isfinite(best_focus_dt))
    return invalid("best_focus_dt", best_focus_dt, "must be finite");
  if (!(best_focus_scatter_dt >= 0.0 && best_focus_scatter_dt < 20.0))
    return invalid("best_focus_scatter_dt", best_focus_scatter_dt, "must be in [0, 20)");
  if (!(std::abs(focus_dt_per_degc) < 10.0))
    return invalid("focus_dt_per_degc", focus_dt_per_degc, "must be within +-10");
  if (!std::isfinite(reference_temperature_degc))
    return invalid("reference_temperature_degc", reference_temperature_degc, "must be finite");
  return core::ok();
}

FocuserSim::FocuserSim(const core::FocuserConfig& config, const FocuserSimOptions& options,
                       core::Clock& clock, std::uint64_t seed)
    : config_(config), options_(options), clock_(&clock) {
  Rng rng(seed_from_name("focuser.best_focus", seed));
  best_focus_offset_dt_ = options.best_focus_scatter_dt * rng.normal();
  from_dt_ = to_dt_ = config.home_dt;
  move_start_ = move_end_ = clock.now();
}

core::Result<FocuserSim> FocuserSim::create(const core::FocuserConfig& config,
                                            const FocuserSimOptions& options, core::Clock& clock,
                                            std::uint64_t seed) {
  if (auto s = config.validate("focuser"); !s) return tl::unexpected(s.error());
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  return FocuserSim(config, options, clock, seed);
}

double FocuserSim::position_at(core::TimePoint t) const {
  if (t >= move_end_) return to_dt_;
  if (t <= move_start_) return from_dt_;
  // Constant speed after the overhead (the overhead is spent before moving).
  const double travel_s = std::abs(to_dt_ - from_dt_) / options_.speed_dt_per_s;
  const double moving_s = seconds_between(move_start_, t) - options_.move_overhead_s;
  if (moving_s <= 0.0) return from_dt_;
  const double f = std::min(1.0, moving_s / std::max(travel_s, 1e-12));
  return from_dt_ + (to_dt_ - from_dt_) * f;
}

double FocuserSim::position_dt() const {
  return position_at(clock_->now());
}

std::optional<core::TimePoint> FocuserSim::motion_end() const {
  if (clock_->now() >= move_end_) return std::nullopt;
  return move_end_;
}

core::Status FocuserSim::start_move(double target_dt, bool homing) {
  if (!std::isfinite(target_dt)) return invalid("target (DT)", target_dt, "must be finite");
  if (motion_end())
    return core::fail(core::ErrorCode::kBusy,
                      "focuser is still moving (LvmTanMotorIsStillMoving); stop it or wait");
  if (target_dt < config_.travel_min_dt || target_dt > config_.travel_max_dt)
    return core::fail(core::ErrorCode::kOutOfRange,
                      fmt::format("focuser target {} DT is beyond the travel [{}, {}] DT",
                                  target_dt, config_.travel_min_dt, config_.travel_max_dt));
  const core::TimePoint now = clock_->now();
  from_dt_ = position_at(now);
  to_dt_ = target_dt;
  if (to_dt_ != from_dt_) direction_ = to_dt_ > from_dt_ ? +1 : -1;
  move_start_ = now;
  move_end_ = now + seconds(options_.move_overhead_s +
                            std::abs(to_dt_ - from_dt_) / options_.speed_dt_per_s);
  homed_ = homing;
  return core::ok();
}

core::Status FocuserSim::move_absolute(double target_dt) {
  return start_move(target_dt, false);
}

core::Status FocuserSim::move_relative(double delta_dt) {
  if (!std::isfinite(delta_dt)) return invalid("delta (DT)", delta_dt, "must be finite");
  return start_move(position_dt() + delta_dt, false);
}

core::Status FocuserSim::move_to_home() {
  return start_move(config_.home_dt, true);
}

core::Status FocuserSim::stop() {
  const core::TimePoint now = clock_->now();
  from_dt_ = to_dt_ = position_at(now);
  move_start_ = move_end_ = now;
  return core::ok();
}

FocuserStatus FocuserSim::status() const {
  const core::TimePoint now = clock_->now();
  FocuserStatus s;
  s.position_dt = position_at(now);
  s.position_steps = std::llround(focuser_dt_to_steps(s.position_dt));
  s.moving = now < move_end_;
  s.at_home = !s.moving && homed_ && std::abs(s.position_dt - config_.home_dt) < 1e-9;
  s.at_limit = std::abs(s.position_dt - config_.travel_min_dt) < 1e-9 ||
               std::abs(s.position_dt - config_.travel_max_dt) < 1e-9;
  s.velocity_dt_per_s = s.moving ? options_.speed_dt_per_s : 0.0;
  return s;
}

double FocuserSim::true_position_dt(core::TimePoint t) const {
  // After a move in direction d the carriage trails the screw by half the lost motion.
  return position_at(t) - 0.5 * options_.backlash_dt * direction_;
}

double FocuserSim::true_best_focus_dt(double bench_degc) const {
  return options_.best_focus_dt + best_focus_offset_dt_ +
         options_.focus_dt_per_degc * (bench_degc - options_.reference_temperature_degc);
}

}  // namespace lvmagp::sim
