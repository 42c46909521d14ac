// Helpers shared by the simulator tests: a fixed night at LCO and targets placed by alt/az.
#pragma once

#include <chrono>

#include <gtest/gtest.h>

#include "core/clock.hpp"
#include "core/observed.hpp"
#include "core/site.hpp"
#include "core/time.hpp"
#include "sim/atmosphere.hpp"

namespace lvmagp::sim::simtest {

// 2026-12-13T04:00:00Z: about 01:00 local time at LCO, a dark night.
inline core::TimePoint night_start() {
  auto t = core::Time::from_iso("2026-12-13T04:00:00Z");
  EXPECT_TRUE(t);
  auto tp = t->to_time_point();
  EXPECT_TRUE(tp);
  return *tp;
}

// The ICRS position that is at (az, alt) observed from LCO at `when` (standard atmosphere).
inline core::SkyPosition icrs_at(double az_deg, double alt_deg, core::TimePoint when) {
  auto t = core::Time::from_time_point(when);
  EXPECT_TRUE(t);
  const core::Site site = core::lco();
  auto p = core::observed_to_icrs(
      core::AzAlt{core::Angle::from_deg(az_deg), core::Angle::from_deg(alt_deg)}, *t, site,
      core::ObservingConditions::for_site(site));
  EXPECT_TRUE(p) << (p ? "" : p.error().brief());
  return *p;
}

inline core::Duration secs(double s) {
  return std::chrono::duration_cast<core::Duration>(std::chrono::duration<double>(s));
}

}  // namespace lvmagp::sim::simtest
