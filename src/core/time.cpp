#include "core/time.hpp"

#include <cassert>
#include <charconv>
#include <cmath>
#include <utility>

#include <erfa.h>
#include <fmt/format.h>

namespace lvmagp::core {
namespace {

constexpr double kSecondsPerDay = 86400.0;

const char* erfa_name(TimeScale scale) {
  switch (scale) {
    case TimeScale::kUtc:
      return "UTC";
    case TimeScale::kTai:
      return "TAI";
    case TimeScale::kTt:
      return "TT";
    case TimeScale::kUt1:
      return "UT1";
  }
  return "UTC";
}

// ERFA's time-scale routines return 0 OK, +1 dubious year (accepted, time.hpp Note 1), -1
// unacceptable date.
Status check_scale_status(int status, const char* routine, double jd1, double jd2) {
  if (status >= 0) return ok();
  return fail(ErrorCode::kInvalidArgument,
              fmt::format("{} refused the date JD {:.6f} (status {}: unacceptable date)", routine,
                          jd1 + jd2, status));
}

// Keeps the integer part in jd1 so that jd2 stays small and precise.
void normalize(double& jd1, double& jd2) {
  const double whole = std::floor(jd2);
  if (whole != 0.0) {
    jd1 += whole;
    jd2 -= whole;
  }
}

std::string calendar_error(int status) {
  switch (status) {
    case -1:
      return "year out of range";
    case -2:
      return "month not in 1..12";
    case -3:
      return "day not in that month";
    case -4:
      return "hour not in 0..23";
    case -5:
      return "minute not in 0..59";
    case -6:
      return "second negative";
    default:
      return fmt::format("ERFA status {}", status);
  }
}

// Reads exactly `digits` decimal digits from s at i.
bool read_int(std::string_view s, size_t& i, int digits, int* value) {
  if (i + static_cast<size_t>(digits) > s.size()) return false;
  const auto [end, ec] = std::from_chars(s.data() + i, s.data() + i + digits, *value);
  if (ec != std::errc() || end != s.data() + i + digits) return false;
  i += static_cast<size_t>(digits);
  return true;
}

}  // namespace

std::string_view to_string(TimeScale scale) {
  return erfa_name(scale);
}

Result<Time> Time::from_jd(double jd1, double jd2, TimeScale scale) {
  if (!std::isfinite(jd1) || !std::isfinite(jd2))
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("Julian Date {} + {} is not finite", jd1, jd2));
  return Time(jd1, jd2, scale);
}

Result<Time> Time::from_mjd(double mjd, TimeScale scale) {
  if (!std::isfinite(mjd))
    return fail(ErrorCode::kInvalidArgument, fmt::format("MJD {} is not finite", mjd));
  return Time(2400000.5, mjd, scale);
}

namespace {

// The two-part JD of a calendar date, or why ERFA refuses it (the reason only; callers add the
// text they were given).
Result<std::pair<double, double>> calendar_to_jd(int year, int month, int day, int hour, int minute,
                                                 double second, TimeScale scale) {
  if (!std::isfinite(second)) return fail(ErrorCode::kInvalidArgument, "second is not finite");
  double d1 = 0, d2 = 0;
  const int status = eraDtf2d(erfa_name(scale), year, month, day, hour, minute, second, &d1, &d2);
  if (status < 0) return fail(ErrorCode::kInvalidArgument, calendar_error(status));
  // +2/+3: the second is past the end of the day (60 on a day without a leap second).
  if (status >= 2)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("second {} is past the end of that day{}", second,
                            scale == TimeScale::kUtc ? " (no leap second then)" : ""));
  return std::pair{d1, d2};
}

}  // namespace

Result<Time> Time::from_calendar(int year, int month, int day, int hour, int minute, double second,
                                 TimeScale scale) {
  const auto jd = calendar_to_jd(year, month, day, hour, minute, second, scale);
  if (!jd)
    return fail(
        jd.error().code,
        fmt::format("calendar date {:04d}-{:02d}-{:02d} {:02d}:{:02d}:{} {}: {}", year, month, day,
                    hour, minute, second, erfa_name(scale), jd.error().message));
  return Time(jd->first, jd->second, scale);
}

Result<Time> Time::from_iso(std::string_view text, TimeScale scale) {
  auto bad = [&](const std::string& why) {
    return fail(ErrorCode::kParse, "cannot parse '" + std::string(text) + "' as an ISO 8601 " +
                                       erfa_name(scale) + " time: " + why);
  };
  std::string_view s = text;
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  if (!s.empty() && (s.back() == 'Z' || s.back() == 'z')) {
    if (scale != TimeScale::kUtc) return bad("a trailing 'Z' means UTC");
    s.remove_suffix(1);
  }
  int year = 0, month = 0, day = 0, hour = 0, minute = 0;
  double second = 0.0;
  size_t i = 0;
  if (!read_int(s, i, 4, &year) || s.substr(i, 1) != "-" || !read_int(s, ++i, 2, &month) ||
      s.substr(i, 1) != "-" || !read_int(s, ++i, 2, &day))
    return bad("expected YYYY-MM-DD");
  if (i < s.size()) {
    if (s[i] != 'T' && s[i] != 't' && s[i] != ' ') return bad("expected 'T' after the date");
    ++i;
    if (!read_int(s, i, 2, &hour) || s.substr(i, 1) != ":" || !read_int(s, ++i, 2, &minute))
      return bad("expected hh:mm after the date");
    if (i < s.size()) {
      if (s[i] != ':') return bad("expected ':' before the seconds");
      ++i;
      const std::string_view sec_text = s.substr(i);
      if (sec_text.size() < 2 || sec_text[0] < '0' || sec_text[0] > '9' || sec_text[1] < '0' ||
          sec_text[1] > '9' || (sec_text.size() > 2 && sec_text[2] != '.'))
        return bad("expected ss or ss.fff for the seconds");
      const auto [end, ec] =
          std::from_chars(sec_text.data(), sec_text.data() + sec_text.size(), second);
      if (ec != std::errc() || end != sec_text.data() + sec_text.size())
        return bad("'" + std::string(sec_text) + "' is not a number of seconds");
    }
  }
  const auto jd = calendar_to_jd(year, month, day, hour, minute, second, scale);
  if (!jd) return bad(jd.error().message);
  return Time(jd->first, jd->second, scale);
}

double julian_epoch(TimePoint time) {
  const double unix_s = std::chrono::duration<double>(time.time_since_epoch()).count();
  return 2000.0 + (unix_s / 86400.0 + 2440587.5 - 2451545.0) / 365.25;
}

Result<Time> Time::from_time_point(TimePoint time_point) {
  using namespace std::chrono;
  const auto midnight = floor<days>(time_point);
  const year_month_day date{midnight};
  const hh_mm_ss<nanoseconds> clock{time_point - midnight};
  const double second = static_cast<double>(clock.seconds().count()) +
                        static_cast<double>(clock.subseconds().count()) * 1e-9;
  return from_calendar(static_cast<int>(date.year()), static_cast<int>(unsigned(date.month())),
                       static_cast<int>(unsigned(date.day())),
                       static_cast<int>(clock.hours().count()),
                       static_cast<int>(clock.minutes().count()), second, TimeScale::kUtc);
}

Result<Time> Time::to(TimeScale target, double dut1_s) const {
  if (target == scale_) return *this;
  if (!std::isfinite(dut1_s))
    return fail(ErrorCode::kInvalidArgument, fmt::format("DUT1 {} s is not finite", dut1_s));
  // Everything goes through TAI: UTC <-> TAI <-> TT, and UT1 <-> UTC with DUT1.
  double tai1 = jd1_, tai2 = jd2_;
  switch (scale_) {
    case TimeScale::kTai:
      break;
    case TimeScale::kUtc: {
      const auto s =
          check_scale_status(eraUtctai(jd1_, jd2_, &tai1, &tai2), "eraUtctai", jd1_, jd2_);
      if (!s) return tl::unexpected(s.error());
      break;
    }
    case TimeScale::kTt:
      eraTttai(jd1_, jd2_, &tai1, &tai2);
      break;
    case TimeScale::kUt1: {
      double u1 = 0, u2 = 0;
      auto s = check_scale_status(eraUt1utc(jd1_, jd2_, dut1_s, &u1, &u2), "eraUt1utc", jd1_, jd2_);
      if (!s) return tl::unexpected(s.error());
      s = check_scale_status(eraUtctai(u1, u2, &tai1, &tai2), "eraUtctai", u1, u2);
      if (!s) return tl::unexpected(s.error());
      break;
    }
  }
  double out1 = tai1, out2 = tai2;
  switch (target) {
    case TimeScale::kTai:
      break;
    case TimeScale::kUtc: {
      const auto s =
          check_scale_status(eraTaiutc(tai1, tai2, &out1, &out2), "eraTaiutc", tai1, tai2);
      if (!s) return tl::unexpected(s.error());
      break;
    }
    case TimeScale::kTt:
      eraTaitt(tai1, tai2, &out1, &out2);
      break;
    case TimeScale::kUt1: {
      double u1 = 0, u2 = 0;
      auto s = check_scale_status(eraTaiutc(tai1, tai2, &u1, &u2), "eraTaiutc", tai1, tai2);
      if (!s) return tl::unexpected(s.error());
      s = check_scale_status(eraUtcut1(u1, u2, dut1_s, &out1, &out2), "eraUtcut1", u1, u2);
      if (!s) return tl::unexpected(s.error());
      break;
    }
  }
  return Time(out1, out2, target);
}

Result<Time> Time::plus_seconds(double seconds) const {
  if (!std::isfinite(seconds))
    return fail(ErrorCode::kInvalidArgument, fmt::format("cannot add {} s to a time", seconds));
  if (scale_ == TimeScale::kUtc) {
    // Step in TAI, where every day has 86400 s, so leap seconds are counted.
    auto tai = to(TimeScale::kTai);
    if (!tai) return tai;
    auto later = tai->plus_seconds(seconds);
    if (!later) return later;
    return later->to(TimeScale::kUtc);
  }
  double jd1 = jd1_, jd2 = jd2_ + seconds / kSecondsPerDay;
  normalize(jd1, jd2);
  return Time(jd1, jd2, scale_);
}

Result<double> Time::seconds_since(const Time& earlier, double dut1_s) const {
  const auto a = to(TimeScale::kTai, dut1_s);
  if (!a) return tl::unexpected(a.error());
  const auto b = earlier.to(TimeScale::kTai, dut1_s);
  if (!b) return tl::unexpected(b.error());
  return ((a->jd1_ - b->jd1_) + (a->jd2_ - b->jd2_)) * kSecondsPerDay;
}

Result<std::string> Time::to_iso(int second_decimals) const {
  assert(second_decimals >= 0 && second_decimals <= 9);
  int year = 0, month = 0, day = 0, hmsf[4] = {0, 0, 0, 0};
  const int status =
      eraD2dtf(erfa_name(scale_), second_decimals, jd1_, jd2_, &year, &month, &day, hmsf);
  if (status < 0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("cannot write JD {:.6f} {} as a calendar date (eraD2dtf status {})",
                            jd(), erfa_name(scale_), status));
  std::string text = fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}", year, month, day,
                                 hmsf[0], hmsf[1], hmsf[2]);
  if (second_decimals > 0) text += fmt::format(".{:0{}d}", hmsf[3], second_decimals);
  if (scale_ == TimeScale::kUtc) text += 'Z';
  return text;
}

Result<TimePoint> Time::to_time_point(double dut1_s) const {
  using namespace std::chrono;
  const auto utc = to(TimeScale::kUtc, dut1_s);
  if (!utc) return tl::unexpected(utc.error());
  int year = 0, month = 0, day = 0, hmsf[4] = {0, 0, 0, 0};
  const int status = eraD2dtf("UTC", 9, utc->jd1_, utc->jd2_, &year, &month, &day, hmsf);
  if (status < 0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("cannot write JD {:.6f} UTC as a calendar date (eraD2dtf status {})",
                            utc->jd(), status));
  const sys_days date =
      year_month_day{std::chrono::year{year}, std::chrono::month{static_cast<unsigned>(month)},
                     std::chrono::day{static_cast<unsigned>(day)}};
  return TimePoint{date} + hours{hmsf[0]} + minutes{hmsf[1]} + seconds{hmsf[2]} +
         nanoseconds{hmsf[3]};
}

Result<double> tai_minus_utc_s(const Time& time, double dut1_s) {
  const auto utc = time.to(TimeScale::kUtc, dut1_s);
  if (!utc) return tl::unexpected(utc.error());
  int year = 0, month = 0, day = 0;
  double fraction = 0.0;
  if (eraJd2cal(utc->jd1(), utc->jd2(), &year, &month, &day, &fraction) != 0)
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("JD {:.6f} is outside ERFA's calendar", utc->jd()));
  double delta_at = 0.0;
  const auto s = check_scale_status(eraDat(year, month, day, fraction, &delta_at), "eraDat",
                                    utc->jd1(), utc->jd2());
  if (!s) return tl::unexpected(s.error());
  return delta_at;
}

namespace {

struct Ut1Tt {
  Time ut1, tt;
};

Result<Ut1Tt> ut1_and_tt(const Time& time, double dut1_s) {
  auto ut1 = time.to(TimeScale::kUt1, dut1_s);
  if (!ut1) return tl::unexpected(ut1.error());
  auto tt = time.to(TimeScale::kTt, dut1_s);
  if (!tt) return tl::unexpected(tt.error());
  return Ut1Tt{*ut1, *tt};
}

Status check_ut1_tt(const Time& ut1, const Time& tt) {
  if (ut1.scale() == TimeScale::kUt1 && tt.scale() == TimeScale::kTt) return ok();
  return fail(ErrorCode::kInvalidArgument,
              fmt::format("sidereal time wants UT1 and TT, got {} and {}", to_string(ut1.scale()),
                          to_string(tt.scale())));
}

}  // namespace

Result<Angle> greenwich_mean_sidereal_time(const Time& ut1, const Time& tt) {
  if (auto s = check_ut1_tt(ut1, tt); !s) return tl::unexpected(s.error());
  return Angle::from_rad(eraGmst06(ut1.jd1(), ut1.jd2(), tt.jd1(), tt.jd2()));
}

Result<Angle> greenwich_apparent_sidereal_time(const Time& ut1, const Time& tt) {
  if (auto s = check_ut1_tt(ut1, tt); !s) return tl::unexpected(s.error());
  return Angle::from_rad(eraGst06a(ut1.jd1(), ut1.jd2(), tt.jd1(), tt.jd2()));
}

Result<Angle> greenwich_mean_sidereal_time(const Time& time, double dut1_s) {
  const auto t = ut1_and_tt(time, dut1_s);
  if (!t) return tl::unexpected(t.error());
  return greenwich_mean_sidereal_time(t->ut1, t->tt);
}

Result<Angle> greenwich_apparent_sidereal_time(const Time& time, double dut1_s) {
  const auto t = ut1_and_tt(time, dut1_s);
  if (!t) return tl::unexpected(t.error());
  return greenwich_apparent_sidereal_time(t->ut1, t->tt);
}

Result<Angle> local_mean_sidereal_time(const Time& time, const Site& site, double dut1_s) {
  const auto gmst = greenwich_mean_sidereal_time(time, dut1_s);
  if (!gmst) return gmst;
  return (*gmst + site.longitude).wrap_0_360();
}

Result<Angle> local_apparent_sidereal_time(const Time& time, const Site& site, double dut1_s) {
  const auto gast = greenwich_apparent_sidereal_time(time, dut1_s);
  if (!gast) return gast;
  return (*gast + site.longitude).wrap_0_360();
}

}  // namespace lvmagp::core
