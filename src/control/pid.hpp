// control/pid.hpp: a discrete PID controller for one guide axis (axis0, axis1 or rotation).
//
// The input is the measured error in the correction's units (arcsec on an axis, deg of PA), with
// the sign of the correction that removes it; the output is the correction to apply:
// Kp e + Ki I + Kd de/dt, I the clamped integral of e dt (e arcsec -> I arcsec s). lvmguider's
// simple_pid (setpoint 0, gains negated, reference/lvm-software.md §3.3 step 7) is the same thing
// with the opposite sign convention; its defaults are Kp 0.99 (translation), 0.9 (rotation), Ki =
// Kd = 0. No clock inside: dt_s is passed in. A Pid holds its own state (not thread-safe; one per
// axis); non-finite input or a negative dt is a core::Error and leaves the state unchanged.
#pragma once

#include <limits>
#include <string>

#include "core/result.hpp"

namespace lvmagp::control {

struct PidOptions {
  // Proportional gain. Default 0.99 (lvmguider pid.ax0/ax1 Kp; PidOptions::rotation() 0.9).
  double kp = 0.99;
  // Integral gain, per second. Default 0 (lvmguider).
  double ki = 0.0;
  // Derivative gain, seconds. Default 0 (lvmguider).
  double kd = 0.0;
  // Anti-windup: |integral| is clamped to this (error units x s). Default 60 (1" held for a
  // minute); infinity disables the clamp.
  double integral_limit = 60.0;
  // |output| is clamped to this (error units). Default infinity (the caller refuses large
  // corrections, as lvmguider's max_ax_correction 3600").
  double output_limit = std::numeric_limits<double>::infinity();

  static PidOptions translation() { return {}; }
  static PidOptions rotation() {
    PidOptions o;
    o.kp = 0.9;
    return o;
  }

  // Gains finite and >= 0; limits > 0 (infinity allowed).
  core::Status validate() const;
};

class Pid {
 public:
  // Options must be valid (checked by validate(); a Pid made from invalid options asserts).
  explicit Pid(PidOptions options = {});

  // One step: the correction for the measured `error` after `dt_s` seconds since the previous
  // update. dt_s = 0 (or the first update) contributes no integral and no derivative.
  core::Result<double> update(double error, double dt_s);
  // Forget the integral and the previous error (after a slew, an acquisition, a pause).
  void reset();

  const PidOptions& options() const { return options_; }
  double integral() const { return integral_; }
  bool has_previous() const { return has_previous_; }

 private:
  PidOptions options_;
  double integral_ = 0.0;
  double previous_error_ = 0.0;
  bool has_previous_ = false;
};

// The three PIDs of a telescope's guide loop (lvmguider config `pid`).
struct GuidePidOptions {
  PidOptions axis0 = PidOptions::translation();
  PidOptions axis1 = PidOptions::translation();
  PidOptions rotation = PidOptions::rotation();
  core::Status validate() const;
};

}  // namespace lvmagp::control
