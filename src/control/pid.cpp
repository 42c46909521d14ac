#include "control/pid.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace lvmagp::control {

namespace {

core::Status check_gain(const char* name, double value) {
  if (!(std::isfinite(value) && value >= 0.0)) {
    return core::fail(
        core::ErrorCode::kInvalidArgument,
        std::string(name) + " is " + std::to_string(value) + ", must be finite and >= 0");
  }
  return core::ok();
}

core::Status check_limit(const char* name, double value) {
  if (!(value > 0.0)) {  // NaN fails too; +infinity is allowed
    return core::fail(core::ErrorCode::kInvalidArgument,
                      std::string(name) + " is " + std::to_string(value) + ", must be > 0");
  }
  return core::ok();
}

}  // namespace

core::Status PidOptions::validate() const {
  if (auto st = check_gain("kp", kp); !st) return st;
  if (auto st = check_gain("ki", ki); !st) return st;
  if (auto st = check_gain("kd", kd); !st) return st;
  if (auto st = check_limit("integral_limit", integral_limit); !st) return st;
  return check_limit("output_limit", output_limit);
}

core::Status GuidePidOptions::validate() const {
  auto prefix = [](const char* axis, core::Status st) -> core::Status {
    if (st) return st;
    return core::fail(st.error().code, std::string(axis) + "." + st.error().message);
  };
  if (auto st = prefix("axis0", axis0.validate()); !st) return st;
  if (auto st = prefix("axis1", axis1.validate()); !st) return st;
  return prefix("rotation", rotation.validate());
}

Pid::Pid(PidOptions options) : options_(options) {
  assert(options_.validate());
}

core::Result<double> Pid::update(double error, double dt_s) {
  if (!std::isfinite(error)) {
    return core::fail(core::ErrorCode::kInvalidArgument, "PID error must be finite");
  }
  if (!(std::isfinite(dt_s) && dt_s >= 0.0)) {
    return core::fail(core::ErrorCode::kInvalidArgument,
                      "PID dt_s is " + std::to_string(dt_s) + ", must be finite and >= 0");
  }
  double integral = integral_;
  double derivative = 0.0;
  if (has_previous_ && dt_s > 0.0) {
    // Trapezoidal integration between the previous and this error.
    integral += 0.5 * (error + previous_error_) * dt_s;
    integral = std::clamp(integral, -options_.integral_limit, options_.integral_limit);
    derivative = (error - previous_error_) / dt_s;
  }
  integral_ = integral;
  previous_error_ = error;
  has_previous_ = true;
  const double out = options_.kp * error + options_.ki * integral_ + options_.kd * derivative;
  return std::clamp(out, -options_.output_limit, options_.output_limit);
}

void Pid::reset() {
  integral_ = 0.0;
  previous_error_ = 0.0;
  has_previous_ = false;
}

}  // namespace lvmagp::control
