#include "sim/fiber_selector_sim.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "sim/atmosphere.hpp"

namespace lvmagp::sim {

namespace {
constexpr double kStepsPerDeg = 49.8296;  // lvmtan TRANS.DEG

core::Duration seconds(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}
double wrap_steps(double s, double full) {
  double r = std::fmod(s, full);
  return r < 0 ? r + full : r;
}
}  // namespace

core::Status FiberSelectorOptions::validate() const {
  if (!(speed_steps_per_s > 0.0 && std::isfinite(speed_steps_per_s)))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("fiber_selector.speed_steps_per_s is {}, must be positive", speed_steps_per_s));
  if (!(move_overhead_s >= 0.0 && move_overhead_s < 60.0))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("fiber_selector.move_overhead_s is {}, must be in [0, 60)", move_overhead_s));
  return core::ok();
}

FiberSelectorSim::FiberSelectorSim(const core::FiberSelectorConfig& wheel,
                                   const FiberSelectorOptions& options, core::Clock& clock,
                                   std::int64_t start)
    : wheel_(wheel), options_(options), clock_(&clock) {
  from_steps_ = to_steps_ = static_cast<double>(start);
  move_start_ = move_end_ = clock.now();
}

core::Result<FiberSelectorSim> FiberSelectorSim::create(const core::FiberSelectorConfig& wheel,
                                                        const FiberSelectorOptions& options,
                                                        core::Clock& clock) {
  if (auto s = wheel.validate("fiber_selector"); !s) return tl::unexpected(s.error());
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  const core::FiberPosition* start = wheel.find(options.initial_position);
  if (start == nullptr)
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("fiber_selector.initial_position '{}' is not one of the "
                                  "wheel's positions ({})",
                                  options.initial_position, wheel.names()));
  return FiberSelectorSim(wheel, options, clock, start->steps);
}

double FiberSelectorSim::position_at(core::TimePoint t) const {
  if (t >= move_end_) return to_steps_;
  const double moving_s = seconds_between(move_start_, t) - options_.move_overhead_s;
  if (moving_s <= 0.0) return from_steps_;
  const double travel = std::abs(to_steps_ - from_steps_);
  const double done = std::min(travel, moving_s * options_.speed_steps_per_s);
  return from_steps_ + std::copysign(done, to_steps_ - from_steps_);
}

std::optional<core::TimePoint> FiberSelectorSim::motion_end() const {
  if (clock_->now() >= move_end_) return std::nullopt;
  return move_end_;
}

double FiberSelectorSim::full() const {
  return static_cast<double>(wheel_.full_turn_steps);
}

core::Status FiberSelectorSim::start_move(double target_unwrapped) {
  const core::TimePoint now = clock_->now();
  from_steps_ = wrap_steps(position_at(now), full());
  to_steps_ = from_steps_ + (target_unwrapped - from_steps_);
  move_start_ = now;
  move_end_ = now + seconds(options_.move_overhead_s +
                            std::abs(to_steps_ - from_steps_) / options_.speed_steps_per_s);
  return core::ok();
}

core::Status FiberSelectorSim::move_to_named_position(std::string_view name) {
  const core::FiberPosition* p = wheel_.find(name);
  if (p == nullptr)
    return core::fail(
        core::ErrorCode::kNotFound,
        fmt::format("fiber selector has no position '{}' (known: {})", name, wheel_.names()));
  return move_absolute_steps(static_cast<double>(p->steps));
}

core::Status FiberSelectorSim::move_absolute_steps(double steps) {
  if (!std::isfinite(steps))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("fiber selector target {} steps must be finite", steps));
  if (motion_end())
    return core::fail(core::ErrorCode::kBusy,
                      "fiber selector is still moving (LvmTanMotorIsStillMoving)");
  const double current = wrap_steps(position_at(clock_->now()), full());
  // The short way round the wheel.
  double delta = wrap_steps(std::round(steps), full()) - current;
  if (delta > 0.5 * full()) delta -= full();
  if (delta < -0.5 * full()) delta += full();
  return start_move(current + delta);
}

core::Status FiberSelectorSim::move_relative_steps(double steps) {
  if (!std::isfinite(steps))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("fiber selector step count {} must be finite", steps));
  if (motion_end())
    return core::fail(core::ErrorCode::kBusy,
                      "fiber selector is still moving (LvmTanMotorIsStillMoving)");
  const double current = wrap_steps(position_at(clock_->now()), full());
  return start_move(current + std::round(steps));
}

core::Status FiberSelectorSim::stop() {
  const core::TimePoint now = clock_->now();
  from_steps_ = to_steps_ = std::round(position_at(now));
  move_start_ = move_end_ = now;
  return core::ok();
}

FiberSelectorStatus FiberSelectorSim::status() const {
  const core::TimePoint now = clock_->now();
  FiberSelectorStatus s;
  s.moving = now < move_end_;
  s.position_steps = static_cast<std::int64_t>(std::llround(wrap_steps(position_at(now), full()))) %
                     wheel_.full_turn_steps;
  s.position_deg = static_cast<double>(s.position_steps) / kStepsPerDeg;
  if (const core::FiberPosition* p = wheel_.at_steps(static_cast<double>(s.position_steps));
      p != nullptr && !s.moving)
    s.named_position = p->name;
  return s;
}

}  // namespace lvmagp::sim
