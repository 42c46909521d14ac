#include "core/angle.hpp"

#include <erfa.h>

namespace lvmagp::core {

Angle separation(Angle lon1, Angle lat1, Angle lon2, Angle lat2) {
  return Angle::from_rad(eraSeps(lon1.rad(), lat1.rad(), lon2.rad(), lat2.rad()));
}

Angle position_angle(Angle lon1, Angle lat1, Angle lon2, Angle lat2) {
  return Angle::from_rad(eraPas(lon1.rad(), lat1.rad(), lon2.rad(), lat2.rad())).wrap_0_360();
}

}  // namespace lvmagp::core
