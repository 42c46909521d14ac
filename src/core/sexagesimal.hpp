// core/sexagesimal.hpp: reading and writing angles as text ("05:35:17.3", "-05 23 28").
//
// The unit is in the function name: parse_hours/format_hours work in hours of RA or HA
// (24 h = 360 deg), parse_degrees/format_degrees in degrees. The sign is read once, at the start,
// and applies to the whole value, so "-0:30:00" is minus half a degree (the classic bug of
// parsing the sign from the integer degree field). Pure functions; thread-safe. Malformed text is
// a core::Error (ErrorCode::kParse) whose message quotes the text and says what is wrong.
//
// Accepted forms (leading/trailing blanks ignored, optional leading '+' or '-'):
//   plain decimal          "83.8221", "-5.5", "5.5875" (value in the function's unit)
//   colons                 "05:35:17.3", "-0:30:00", "12:30.5"
//   blanks                 "-05 23 28", "5 35 17.3"
//   unit letters           "5h35m17.3s", "+12d30m", "12d 30m 15.2s"; degrees also take the
//                          symbols U+00B0 (degree), ' and " ("12°30'15\"")
// Notes:
//   1. One to three fields (major unit, minutes, seconds). Only the last field may have a
//      fractional part; minutes and seconds must lie in [0, 60).
//   2. Separators may not be mixed (colons with letters); a trailing separator is an error.
//   3. The major field is not range-checked (an HA of -3 h, a longitude of 300 deg are angles);
//      domain checks (Dec <= 90) belong to the caller that knows the domain.
#pragma once

#include <string>
#include <string_view>

#include "core/angle.hpp"
#include "core/result.hpp"

namespace lvmagp::core {

// Text in hours (of RA or HA) to an Angle: "05:35:17.3", "5h35m17.3s", "5.5875".
Result<Angle> parse_hours(std::string_view text);

// Text in degrees to an Angle: "-05 23 28", "-0:30:00", "+12d30m", "-5.391".
Result<Angle> parse_degrees(std::string_view text);

// How format_hours/format_degrees separate the fields.
enum class SexagesimalStyle {
  kColons,   // "05:35:17.30", "-05:23:28.0"
  kBlanks,   // "05 35 17.30", "-05 23 28.0"
  kLetters,  // "05h35m17.30s", "-05d23m28.0s"
};

// An angle as hours, minutes, seconds with `second_decimals` (0..9) digits after the point,
// wrapped into [0, 24) h: "05:35:17.30". Rounding carries correctly (23:59:59.9999 at two
// decimals is "00:00:00.00", 05:59:59.999 is "06:00:00.00").
std::string format_hours(Angle angle, int second_decimals = 2,
                         SexagesimalStyle style = SexagesimalStyle::kColons);

// An angle as signed degrees, arcminutes, arcseconds with `second_decimals` (0..9) digits:
// "-05:23:28.0", "+00:30:00.0". Always signed; at least two degree digits; not wrapped.
std::string format_degrees(Angle angle, int second_decimals = 1,
                           SexagesimalStyle style = SexagesimalStyle::kColons);

}  // namespace lvmagp::core
