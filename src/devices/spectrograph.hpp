// devices/spectrograph.hpp: the light through a telescope's IFU fibres, per exposure.
//
// At LVM the three spectrographs (lvmscp) record every fibre; an extraction gives each fibre's
// counts. The guide cameras cannot see where the fibres are, so this is how an observatory
// registers its IFU on the guide cameras' full frame (agp/ifu_calibration.hpp). A Spectrograph
// here is one telescope's view of it: expose() integrates `exptime_s` on the injected clock and
// returns the counts of the fibres near the IFU centre (optics/ifu.hpp names them). Failures:
// core::Error (kInvalidArgument for a bad exposure time, kUnavailable when the instrument is).
#pragma once

#include <string>
#include <vector>

#include "core/time.hpp"
#include "devices/async.hpp"

namespace lvmagp::devices {

struct FibreCounts {
  std::string fibre;      // optics::IfuFibre::name
  double counts_e = 0.0;  // photo-electrons, sky subtracted
  double sigma_e = 0.0;   // its 1-sigma noise
};

struct FibreExposure {
  core::TimePoint start{};
  double exptime_s = 0.0;
  std::vector<FibreCounts> fibres;
};

class Spectrograph {
 public:
  virtual ~Spectrograph() = default;
  virtual Async<FibreExposure> expose(double exptime_s) = 0;
};

}  // namespace lvmagp::devices
