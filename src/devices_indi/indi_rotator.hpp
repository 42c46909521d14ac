// devices_indi/indi_rotator.hpp: an INDI rotator (the standard rotator interface of
// indirotatorinterface.h: ABS_ROTATOR_ANGLE, ROTATOR_ABORT_MOTION, ROTATOR_HOME) as a
// devices::KMirror, so lvm.<tel>.km (lvmtan's command set) and the guider's PA corrections turn
// a camera rotator.
//
// A camera rotator turns the image by its own angle (a K-mirror by twice its mechanical angle),
// and behind an equatorial mount the field does not turn: derotating is holding one angle.
// position_deg is the rotator's ANGLE, deg, reported in [-180, 180) (lvmtan's K-mirror range is
// about +-135 deg: moveAbsolute beyond it is refused by lvm.<tel>.km; slews are not).
// slew_start(target, offset_angle) moves to zero_point_deg + sense * offset_angle (the target only
// sets nothing: the field is fixed) and reports `slewing` until slew_stop() or park();
// slew_adjust(x) turns by sense * x more, in either direction (a rotator has no trajectory to run
// against). sense (+1 or -1) says how the image's sky PA grows with the angle (the camera's parity
// and the rotator's direction); zero_point_deg is the angle at which the image's sky PA is 0 (how
// the camera is mounted). Both are the telescope's, measured once (a frame solved at two angles). A
// field that turns (an alt-az mount) is not derotated here: INDI's rotators follow it through their
// own drivers.
//
// A move sends ABS_ROTATOR_ANGLE and returns when the property is Ok within 0.01 deg of the
// target, at most move_timeout_s. move_to_home() uses ROTATOR_HOME when the device has it, else
// moves to home_deg; park() ends a slew and moves to park_deg. slew_stop() ends the slew and
// aborts a move (ROTATOR_ABORT_MOTION when present). A move that fails leaves the slew as it was.
// Errors: a move while one runs, kBusy (the rotator left as it is); a non-finite angle,
// kInvalidArgument; slew_adjust without a slew, kUnavailable (as the K-mirror's); IndiLink's
// (kNotFound / kUnavailable naming the device), a move that ends in Alert (kUnavailable) or does
// not end (kTimeout).
//
// Threads: call it on the Executor's thread.
#pragma once

#include <memory>

#include "devices/kmirror.hpp"
#include "devices_indi/indi_link.hpp"

namespace lvmagp::devices_indi {

struct IndiRotatorOptions {
  IndiOptions link;
  double zero_point_deg = 0.0;    // finite
  int sense = 1;                  // +1 or -1
  double home_deg = 0.0;          // finite
  double park_deg = 0.0;          // finite
  double move_timeout_s = 120.0;  // > 0
  core::Status validate() const;
};

class IndiRotator final : public devices::KMirror {
 public:
  static core::Result<std::unique_ptr<IndiRotator>> create(const IndiRotatorOptions& options,
                                                           actor::Executor& executor);
  devices::Async<devices::KMirrorState> status() override;
  devices::Async<devices::KMirrorState> move_absolute_deg(double position_deg) override;
  devices::AsyncStatus slew_start(core::SkyPosition target, double offset_angle_deg) override;
  devices::AsyncStatus slew_adjust(double offset_angle_deg) override;
  devices::AsyncStatus slew_stop() override;
  devices::Async<devices::KMirrorState> move_to_home() override;
  devices::AsyncStatus park() override;

 private:
  IndiRotator(const IndiRotatorOptions& options, std::unique_ptr<IndiLink> link);
  core::Result<devices::KMirrorState> read() const;
  devices::Async<devices::KMirrorState> turn_to(double angle_deg);

  IndiRotatorOptions options_;
  std::unique_ptr<IndiLink> link_;
  bool slewing_ = false;
  bool moving_ = false;  // a move of ours is in flight
  double sky_pa_deg_ = 0.0;
  double offset_in_sky_deg_ = 0.0;
};

}  // namespace lvmagp::devices_indi
