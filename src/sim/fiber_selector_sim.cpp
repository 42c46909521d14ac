#include "sim/fiber_selector_sim.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "sim/atmosphere.hpp"

namespace lvmagp::sim {

namespace {
constexpr double kFull = static_cast<double>(kFiberSelectorFullTurnSteps);
constexpr double kStepsPerDeg = 49.8296;  // lvmtan TRANS.DEG

core::Duration seconds(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}
double wrap_steps(double s) {
  double r = std::fmod(s, kFull);
  return r < 0 ? r + kFull : r;
}
}  // namespace

std::vector<NamedPosition> lvm_fiber_positions() {
  return {{"P1-1", 1650},  {"P1-2", 215},   {"P1-3", 16610}, {"P1-4", 15180}, {"P1-5", 13640},
          {"P1-6", 12205}, {"P1-7", 10645}, {"P1-8", 9205},  {"P1-9", 7665},  {"P1-10", 6205},
          {"P1-11", 4645}, {"P1-12", 3210}, {"P2-1", 15885}, {"P2-2", 14335}, {"P2-3", 12885},
          {"P2-4", 11375}, {"P2-5", 9915},  {"P2-6", 8395},  {"P2-7", 6940},  {"P2-8", 5405},
          {"P2-9", 3945},  {"P2-10", 2395}, {"P2-11", 935},  {"P2-12", 17340}};
}

core::Status FiberSelectorOptions::validate() const {
  if (!(speed_steps_per_s > 0.0 && std::isfinite(speed_steps_per_s)))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("fiber_selector.speed_steps_per_s is {}, must be positive", speed_steps_per_s));
  if (!(move_overhead_s >= 0.0 && move_overhead_s < 60.0))
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        fmt::format("fiber_selector.move_overhead_s is {}, must be in [0, 60)", move_overhead_s));
  for (const auto& p : positions)
    if (p.steps < 0 || p.steps >= kFiberSelectorFullTurnSteps || p.name.empty())
      return core::fail(core::ErrorCode::kInvalidArgument,
                        fmt::format("fiber_selector.positions '{}' at {} steps: a name and steps "
                                    "in [0, {}) are needed",
                                    p.name, p.steps, kFiberSelectorFullTurnSteps));
  const bool known = std::any_of(positions.begin(), positions.end(), [&](const NamedPosition& p) {
    return p.name == initial_position;
  });
  if (!known)
    return core::fail(core::ErrorCode::kInvalidArgument, "fiber_selector.initial_position '" +
                                                             initial_position +
                                                             "' is not one of the named positions");
  return core::ok();
}

FiberSelectorSim::FiberSelectorSim(const FiberSelectorOptions& options, core::Clock& clock,
                                   std::int64_t start)
    : options_(options), clock_(&clock) {
  from_steps_ = to_steps_ = static_cast<double>(start);
  move_start_ = move_end_ = clock.now();
}

core::Result<FiberSelectorSim> FiberSelectorSim::create(const FiberSelectorOptions& options,
                                                        core::Clock& clock) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  std::int64_t start = 0;
  for (const auto& p : options.positions)
    if (p.name == options.initial_position) start = p.steps;
  return FiberSelectorSim(options, clock, start);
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

core::Status FiberSelectorSim::start_move(double target_unwrapped) {
  const core::TimePoint now = clock_->now();
  from_steps_ = wrap_steps(position_at(now));
  to_steps_ = from_steps_ + (target_unwrapped - from_steps_);
  move_start_ = now;
  move_end_ = now + seconds(options_.move_overhead_s +
                            std::abs(to_steps_ - from_steps_) / options_.speed_steps_per_s);
  return core::ok();
}

core::Status FiberSelectorSim::move_to_named_position(std::string_view name) {
  const auto it = std::find_if(options_.positions.begin(), options_.positions.end(),
                               [&](const NamedPosition& p) { return p.name == name; });
  if (it == options_.positions.end()) {
    std::string names;
    for (const auto& p : options_.positions) names += (names.empty() ? "" : ", ") + p.name;
    return core::fail(
        core::ErrorCode::kNotFound,
        "fiber selector has no position '" + std::string(name) + "' (known: " + names + ")");
  }
  return move_absolute_steps(static_cast<double>(it->steps));
}

core::Status FiberSelectorSim::move_absolute_steps(double steps) {
  if (!std::isfinite(steps))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("fiber selector target {} steps must be finite", steps));
  if (motion_end())
    return core::fail(core::ErrorCode::kBusy,
                      "fiber selector is still moving (LvmTanMotorIsStillMoving)");
  const double current = wrap_steps(position_at(clock_->now()));
  // The short way round the wheel.
  double delta = wrap_steps(std::round(steps)) - current;
  if (delta > 0.5 * kFull) delta -= kFull;
  if (delta < -0.5 * kFull) delta += kFull;
  return start_move(current + delta);
}

core::Status FiberSelectorSim::move_relative_steps(double steps) {
  if (!std::isfinite(steps))
    return core::fail(core::ErrorCode::kInvalidArgument,
                      fmt::format("fiber selector step count {} must be finite", steps));
  if (motion_end())
    return core::fail(core::ErrorCode::kBusy,
                      "fiber selector is still moving (LvmTanMotorIsStillMoving)");
  const double current = wrap_steps(position_at(clock_->now()));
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
  s.position_steps = static_cast<std::int64_t>(std::llround(wrap_steps(position_at(now)))) %
                     kFiberSelectorFullTurnSteps;
  s.position_deg = static_cast<double>(s.position_steps) / kStepsPerDeg;
  if (!s.moving)
    for (const auto& p : options_.positions)
      if (p.steps == s.position_steps) s.named_position = p.name;
  return s;
}

}  // namespace lvmagp::sim
