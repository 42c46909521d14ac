// core/site.hpp: where the observatory is.
//
// Geodetic latitude and east-positive longitude (WGS84), height above the ellipsoid in metres.
// LCO is the value PWI4 uses at LVM (reference/lvm-software.md §6: lvmtipo site.py, PWI4.cfg);
// lvmguider's slightly different LCO coordinates (0.0076 deg north) are not used. KHAO is the
// paper's test site (Sec. 5.1). Plain values; thread-safe.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::core {

struct Site {
  std::string name;     // short lower-case name: "lco", "khao"
  Angle latitude;       // geodetic, north positive
  Angle longitude;      // east positive (ERFA Note: TAKE CARE WITH THE LONGITUDE SIGN)
  double height_m = 0;  // above the WGS84 ellipsoid
};

// Las Campanas Observatory, LVM enclosure: -29.01091 deg, -70.70056 deg, 2280 m.
Site lco();
// Kyung Hee Astronomical Observatory: 37:14:20.7 N, 127:04:56.1 E, 119 m.
Site khao();
// A preset by its short name (case-insensitive); an unknown name is an error listing the presets.
Result<Site> site_by_name(std::string_view name);
std::vector<std::string> site_names();

}  // namespace lvmagp::core
