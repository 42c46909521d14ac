// devices/kmirror.hpp: a K-mirror field derotator (lvmtan's trajectory worker).
//
// Angles: position_deg is the mechanical angle (lvmtan's DEG unit); the image turns by twice
// that and flips parity. slew_start() starts derotating the field of (ra, dec) so that the sky
// PA on the focal plane is offset_angle_deg, and returns once the trajectory runs; slew_adjust()
// adds a sky-angle offset to the running trajectory (deg on the sky). Moves while a move runs
// fail with kBusy; bad input with kInvalidArgument / kOutOfRange, the mirror left as it was.
#pragma once

#include "core/angle.hpp"
#include "devices/async.hpp"

namespace lvmagp::devices {

struct KMirrorState {
  double position_deg = 0.0;  // reported mechanical angle
  bool moving = false;
  bool slewing = false;            // a derotation trajectory is running
  double sky_pa_deg = 0.0;         // the running slew's target offset_angle
  double offset_in_sky_deg = 0.0;  // sum of slew_adjust offsets
};

class KMirror {
 public:
  virtual ~KMirror() = default;
  virtual Async<KMirrorState> status() = 0;
  virtual Async<KMirrorState> move_absolute_deg(double position_deg) = 0;
  virtual AsyncStatus slew_start(core::SkyPosition target, double offset_angle_deg) = 0;
  virtual AsyncStatus slew_adjust(double offset_angle_deg) = 0;
  virtual AsyncStatus slew_stop() = 0;
  virtual Async<KMirrorState> move_to_home() = 0;
  virtual AsyncStatus park() = 0;
};

}  // namespace lvmagp::devices
