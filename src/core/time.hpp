// core/time.hpp: instants in the time scales of astronomy (ERFA), and sidereal time.
//
// A Time is ERFA's two-part Julian Date (jd1 + jd2, split anywhere; precision is kept by holding
// the large part in jd1) plus its scale: UTC, TAI, TT or UT1. UTC uses ERFA's "quasi-JD"
// convention, in which a day that ends in a leap second is 86401 s long, so 23:59:60 is
// representable. UT1 needs DUT1 = UT1 - UTC in seconds (IERS Bulletin A, |DUT1| < 0.9 s); it is
// always a parameter, defaulting to 0, never a global. Values; thread-safe. Failures (malformed
// ISO text, an impossible calendar date, a date ERFA refuses) are core::Error naming the input.
// Notes:
//   1. Leap seconds come from ERFA's built-in table (liberfa 2.0.0 knows them up to 2017-01-01,
//      TAI - UTC = 37 s). ERFA flags dates more than ~5 years after its release or before 1960 as
//      "dubious"; those warnings are accepted here (the table is right until the IERS announces
//      the next leap second), only ERFA's errors fail.
//   2. TimePoint is POSIX time (std::chrono::system_clock's epoch, 86400 s per day, no leap
//      seconds). It is what core::Clock::now() returns; a Time made from it is UTC.
#pragma once

#include <chrono>
#include <string>
#include <string_view>

#include "core/angle.hpp"
#include "core/result.hpp"
#include "core/site.hpp"

namespace lvmagp::core {

// A POSIX instant (UTC, no leap seconds) with nanosecond resolution: what clocks return.
using TimePoint = std::chrono::sys_time<std::chrono::nanoseconds>;

enum class TimeScale { kUtc, kTai, kTt, kUt1 };

// "UTC", "TAI", "TT", "UT1" (the names ERFA's eraD2dtf/eraDtf2d take).
std::string_view to_string(TimeScale scale);

// The Julian epoch (Time::julian_epoch) of a POSIX time point, taken as UTC; never fails.
double julian_epoch(TimePoint time);

class Time {
 public:
  // J2000.0 TT (JD 2451545.0), a placeholder; real times come from the factories below.
  Time() = default;

  // From a two-part Julian Date (ERFA convention; UTC as quasi-JD). Fails on non-finite parts.
  static Result<Time> from_jd(double jd1, double jd2, TimeScale scale);
  // From a Modified Julian Date (JD - 2400000.5), held as jd1 = 2400000.5, jd2 = mjd.
  static Result<Time> from_mjd(double mjd, TimeScale scale);
  // From a Gregorian calendar date and time of day (eraDtf2d). In UTC, second may reach 60.x on
  // a day that ends in a leap second. Fails naming the bad field (month 13, second 60 on a
  // normal day, ...).
  static Result<Time> from_calendar(int year, int month, int day, int hour = 0, int minute = 0,
                                    double second = 0.0, TimeScale scale = TimeScale::kUtc);
  // From ISO 8601 text: "2026-12-13T03:04:05.25Z", "2026-12-13T03:04:05", "2026-12-13 03:04",
  // "2026-12-13" (midnight). A trailing 'Z' means UTC and is only allowed when scale is UTC.
  static Result<Time> from_iso(std::string_view text, TimeScale scale = TimeScale::kUtc);
  // From a POSIX time point, as UTC.
  static Result<Time> from_time_point(TimePoint time_point);

  double jd1() const { return jd1_; }
  double jd2() const { return jd2_; }
  // jd1 + jd2 as one double (loses ~20 us of precision; use the parts for ERFA).
  double jd() const { return jd1_ + jd2_; }
  double mjd() const { return (jd1_ - 2400000.5) + jd2_; }
  // Julian epoch, years: 2000.0 + (JD - 2451545) / 365.25 (in this Time's own scale; UTC and TT
  // differ by ~2e-6 yr, nothing at proper-motion precision).
  double julian_epoch() const { return 2000.0 + ((jd1_ - 2451545.0) + jd2_) / 365.25; }
  TimeScale scale() const { return scale_; }

  // The same instant in another scale (eraUtctai, eraTaiutc, eraTaitt, eraTttai, eraUtcut1,
  // eraUt1utc). dut1_s = UT1 - UTC in seconds, used only when UT1 is involved.
  Result<Time> to(TimeScale target, double dut1_s = 0.0) const;

  // This instant plus `seconds` SI seconds, in the same scale. UTC is stepped through TAI, so
  // adding 1 s to 2016-12-31T23:59:59Z gives 23:59:60Z. UT1 is stepped directly.
  Result<Time> plus_seconds(double seconds) const;

  // (this - earlier) in SI seconds, through TAI (leap seconds counted). dut1_s as in to().
  Result<double> seconds_since(const Time& earlier, double dut1_s = 0.0) const;

  // ISO 8601 in this Time's own scale with `second_decimals` (0..9) digits: UTC ends in 'Z'
  // ("2016-12-31T23:59:60.500Z"), other scales have no suffix. Fails if ERFA rejects the date.
  Result<std::string> to_iso(int second_decimals = 3) const;

  // As a POSIX time point (through UTC). A time inside a leap second maps past the end of its
  // day, onto the first second of the next (POSIX cannot name 23:59:60).
  Result<TimePoint> to_time_point(double dut1_s = 0.0) const;

 private:
  Time(double jd1, double jd2, TimeScale scale) : jd1_(jd1), jd2_(jd2), scale_(scale) {}
  double jd1_ = 2451545.0;
  double jd2_ = 0.0;
  TimeScale scale_ = TimeScale::kTt;
};

// TAI - UTC in seconds at this instant (eraDat through eraUtctai): 37 s since 2017-01-01.
Result<double> tai_minus_utc_s(const Time& time, double dut1_s = 0.0);

// Greenwich mean sidereal time, IAU 2006 (eraGmst06), in [0, 360) deg.
Result<Angle> greenwich_mean_sidereal_time(const Time& time, double dut1_s = 0.0);
// Greenwich apparent sidereal time, IAU 2006/2000A (eraGst06a), in [0, 360) deg.
Result<Angle> greenwich_apparent_sidereal_time(const Time& time, double dut1_s = 0.0);
// The same from UT1 and TT given separately, as ERFA takes them (ut1 must be in UT1, tt in TT;
// otherwise an error). For callers that already hold both, and for ERFA's own test values.
Result<Angle> greenwich_mean_sidereal_time(const Time& ut1, const Time& tt);
Result<Angle> greenwich_apparent_sidereal_time(const Time& ut1, const Time& tt);
// Local mean / apparent sidereal time: the Greenwich value plus the site's east longitude,
// wrapped into [0, 360) deg. The local apparent sidereal time is the RA (equinox-based, of date)
// that is on the meridian.
Result<Angle> local_mean_sidereal_time(const Time& time, const Site& site, double dut1_s = 0.0);
Result<Angle> local_apparent_sidereal_time(const Time& time, const Site& site, double dut1_s = 0.0);

}  // namespace lvmagp::core
