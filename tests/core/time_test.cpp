#include "core/time.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>

namespace lvmagp::core {
namespace {

using namespace std::chrono_literals;

// t_erfa_c.c checks the day fractions of these cases to 1e-12 d (86 ns).
constexpr double kErfaDayTolerance = 1e-12;
constexpr double kSecondsPerDay = 86400.0;

Time must(Result<Time> t) {
  EXPECT_TRUE(t.has_value()) << (t ? "" : t.error().brief());
  return t ? *t : Time{};
}

std::string iso(const Time& t, int decimals) {
  const auto s = t.to_iso(decimals);
  EXPECT_TRUE(s.has_value()) << (s ? "" : s.error().brief());
  return s ? *s : std::string("<error>");
}

// The difference of two Times in the same scale, in seconds, keeping the two-part precision.
double seconds_between(const Time& a, const Time& b) {
  return ((a.jd1() - b.jd1()) + (a.jd2() - b.jd2())) * kSecondsPerDay;
}

// ---- ERFA's own test values (liberfa/erfa src/t_erfa_c.c), reproduced through Time ----------

TEST(TimeErfa, UtcToTai) {  // t_utctai
  const Time tai =
      must(must(Time::from_jd(2453750.5, 0.892100694, TimeScale::kUtc)).to(TimeScale::kTai));
  EXPECT_EQ(tai.scale(), TimeScale::kTai);
  EXPECT_NEAR(tai.jd1(), 2453750.5, 1e-6);
  EXPECT_NEAR(tai.jd2(), 0.8924826384444444444, kErfaDayTolerance)
      << "want 0.8924826384444444444 got " << tai.jd2();
}

TEST(TimeErfa, TaiToTt) {  // t_taitt
  const Time tt =
      must(must(Time::from_jd(2453750.5, 0.892482639, TimeScale::kTai)).to(TimeScale::kTt));
  EXPECT_NEAR(tt.jd1(), 2453750.5, 1e-6);
  EXPECT_NEAR(tt.jd2(), 0.892855139, kErfaDayTolerance) << "want 0.892855139 got " << tt.jd2();
}

TEST(TimeErfa, UtcToUt1WithDut1) {  // t_utcut1
  const Time ut1 = must(
      must(Time::from_jd(2453750.5, 0.892100694, TimeScale::kUtc)).to(TimeScale::kUt1, 0.3341));
  EXPECT_NEAR(ut1.jd1(), 2453750.5, 1e-6);
  EXPECT_NEAR(ut1.jd2(), 0.8921045608981481481, kErfaDayTolerance)
      << "want 0.8921045608981481481 got " << ut1.jd2();
}

TEST(TimeErfa, LeapSecondCalendar) {  // t_d2dtf and t_dtf2d: 1994-06-30 ended in a leap second
  const Time t = must(Time::from_jd(2400000.5, 49533.99999, TimeScale::kUtc));
  EXPECT_EQ(iso(t, 5), "1994-06-30T23:59:60.13599Z");
  const Time u = must(Time::from_calendar(1994, 6, 30, 23, 59, 60.13599, TimeScale::kUtc));
  EXPECT_NEAR(u.jd(), 2449534.49999, 1e-6) << "want 2449534.49999 got " << u.jd();
}

TEST(TimeErfa, SiderealTimes) {  // t_gmst06, t_gst06a: UT1 = TT = MJD 53736.0 (ERFA's input)
  const Time ut1 = must(Time::from_mjd(53736.0, TimeScale::kUt1));
  const Time tt = must(Time::from_mjd(53736.0, TimeScale::kTt));
  const auto gmst = greenwich_mean_sidereal_time(ut1, tt);
  ASSERT_TRUE(gmst.has_value());
  EXPECT_NEAR(gmst->rad(), 1.754174971870091203, 1e-12)
      << "want 1.754174971870091203 got " << gmst->rad();
  const auto gast = greenwich_apparent_sidereal_time(ut1, tt);
  ASSERT_TRUE(gast.has_value());
  EXPECT_NEAR(gast->rad(), 1.754166137675019159, 1e-12)
      << "want 1.754166137675019159 got " << gast->rad();
  // The scales are checked: passing TT as UT1 is an error, not a silent mix-up.
  EXPECT_FALSE(greenwich_mean_sidereal_time(tt, tt).has_value());
}

// ---- Time scales today --------------------------------------------------------------------

TEST(TimeScales, OffsetsIn2026) {
  const Time utc = must(Time::from_iso("2026-12-13T03:04:05.25Z"));
  const auto dat = tai_minus_utc_s(utc);
  ASSERT_TRUE(dat.has_value());
  EXPECT_EQ(*dat, 37.0);  // IERS: TAI - UTC = 37 s since 2017-01-01
  const Time tai = must(utc.to(TimeScale::kTai));
  const Time tt = must(utc.to(TimeScale::kTt));
  EXPECT_NEAR(seconds_between(tai, utc), 37.0, 1e-6);   // same JD convention away from a leap day
  EXPECT_NEAR(seconds_between(tt, tai), 32.184, 1e-6);  // TT - TAI is 32.184 s by definition
  EXPECT_NEAR(*tt.seconds_since(utc), 0.0, 1e-6);       // same instant, whatever the scale
  // Before the 2017 leap second TAI - UTC was 36 s; in 2003, 32 s (t_dat).
  EXPECT_EQ(*tai_minus_utc_s(must(Time::from_iso("2016-12-31T12:00:00Z"))), 36.0);
  EXPECT_EQ(*tai_minus_utc_s(must(Time::from_iso("2003-06-01"))), 32.0);
}

TEST(TimeScales, Ut1FollowsDut1) {
  const Time utc = must(Time::from_iso("2026-03-20T05:00:00Z"));
  for (double dut1 : {-0.65, 0.0, 0.1550675}) {
    const Time ut1 = must(utc.to(TimeScale::kUt1, dut1));
    EXPECT_NEAR(seconds_between(ut1, utc), dut1, 1e-6) << "DUT1 " << dut1;
    const Time back = must(ut1.to(TimeScale::kUtc, dut1));
    EXPECT_NEAR(seconds_between(back, utc), 0.0, 1e-6) << "DUT1 " << dut1;
  }
}

TEST(TimeScales, RoundTripsThroughEveryScale) {
  const Time utc = must(Time::from_iso("2026-12-13T03:04:05.25Z"));
  for (TimeScale a : {TimeScale::kTai, TimeScale::kTt, TimeScale::kUt1}) {
    for (TimeScale b : {TimeScale::kUtc, TimeScale::kTai, TimeScale::kTt, TimeScale::kUt1}) {
      const Time back = must(must(must(utc.to(a, 0.2)).to(b, 0.2)).to(TimeScale::kUtc, 0.2));
      // A few conversions each lose an ulp of the day fraction (~10 ps).
      EXPECT_NEAR(seconds_between(back, utc), 0.0, 1e-8) << to_string(a) << " -> " << to_string(b);
    }
  }
}

// 2016-12-31 ended in a leap second: 23:59:59, 23:59:60, then 2017-01-01T00:00:00.
TEST(TimeScales, LeapSecond20161231) {
  const Time before = must(Time::from_iso("2016-12-31T23:59:59Z"));
  EXPECT_EQ(iso(must(before.plus_seconds(1.0)), 0), "2016-12-31T23:59:60Z");
  EXPECT_EQ(iso(must(before.plus_seconds(1.5)), 1), "2016-12-31T23:59:60.5Z");
  EXPECT_EQ(iso(must(before.plus_seconds(2.0)), 0), "2017-01-01T00:00:00Z");
  const Time after = must(Time::from_iso("2017-01-01T00:00:00Z"));
  EXPECT_NEAR(*after.seconds_since(before), 2.0, 1e-6);
  const Time leap = must(Time::from_iso("2016-12-31T23:59:60.25Z"));
  EXPECT_EQ(iso(leap, 2), "2016-12-31T23:59:60.25Z");
  EXPECT_NEAR(*leap.seconds_since(before), 1.25, 1e-6);
  // No leap second the day before: 23:59:60 does not exist there.
  const auto bad = Time::from_iso("2016-12-30T23:59:60Z");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("no leap second"), std::string::npos) << bad.error().message;
  // TAI never repeats a second: the same two steps in TAI are plain.
  const Time tai = must(before.to(TimeScale::kTai));
  EXPECT_EQ(iso(tai, 0), "2017-01-01T00:00:35");
  EXPECT_EQ(iso(must(tai.plus_seconds(2.0)), 0), "2017-01-01T00:00:37");
}

// ---- Construction and text ----------------------------------------------------------------

TEST(TimeIso, ParsesAndPrints) {
  EXPECT_EQ(iso(must(Time::from_iso("2026-12-13T03:04:05.25Z")), 2), "2026-12-13T03:04:05.25Z");
  EXPECT_EQ(iso(must(Time::from_iso("2026-12-13T03:04:05.25")), 3), "2026-12-13T03:04:05.250Z");
  EXPECT_EQ(iso(must(Time::from_iso("2026-12-13")), 0), "2026-12-13T00:00:00Z");
  EXPECT_EQ(iso(must(Time::from_iso("2026-12-13 03:04")), 0), "2026-12-13T03:04:00Z");
  EXPECT_EQ(iso(must(Time::from_iso(" 2026-12-13T03:04:05z ")), 0), "2026-12-13T03:04:05Z");
  EXPECT_EQ(iso(must(Time::from_iso("2026-12-13T03:04:05", TimeScale::kTai)), 1),
            "2026-12-13T03:04:05.0");
  // Date only is midnight: JD x.5 exactly (2026-12-13 is MJD 61387).
  EXPECT_EQ(must(Time::from_iso("2026-12-13")).mjd(), 61387.0);
}

TEST(TimeIso, RejectsBadTextNamingIt) {
  struct Case {
    const char* text;
    const char* reason;
  };
  const Case cases[] = {
      {"", "YYYY-MM-DD"},
      {"yesterday", "YYYY-MM-DD"},
      {"2026-13-01", "month"},
      {"2026-02-30", "day"},
      {"2026-12-13T25:00:00", "hour"},
      {"2026-12-13T03:61:00", "minute"},
      {"2026-12-13T03:04:61", "past the end"},
      {"2026-12-13X03:04", "'T'"},
      {"2026-12-13T03", "hh:mm"},
      {"2026-12-13T03:04:5", "ss"},
      {"2026-12-13T03:04:05.2.5", "seconds"},
  };
  for (const auto& c : cases) {
    const auto t = Time::from_iso(c.text);
    ASSERT_FALSE(t.has_value()) << "'" << c.text << "' parsed";
    EXPECT_EQ(t.error().code, ErrorCode::kParse);
    EXPECT_NE(t.error().message.find(std::string("'") + c.text + "'"), std::string::npos)
        << t.error().message;
    EXPECT_NE(t.error().message.find(c.reason), std::string::npos)
        << "'" << c.text << "': want '" << c.reason << "' in: " << t.error().message;
  }
  // 'Z' says UTC; it contradicts a TAI parse.
  EXPECT_FALSE(Time::from_iso("2026-12-13T03:04:05Z", TimeScale::kTai).has_value());
}

TEST(TimeConstruction, JulianDatesAndCalendar) {
  const Time j2000 = must(Time::from_mjd(51544.5, TimeScale::kTt));
  EXPECT_EQ(j2000.jd(), 2451545.0);
  EXPECT_EQ(iso(j2000, 0), "2000-01-01T12:00:00");
  const Time cal = must(Time::from_calendar(2000, 1, 1, 12, 0, 0.0, TimeScale::kTt));
  EXPECT_EQ(cal.jd(), 2451545.0);
  EXPECT_FALSE(Time::from_jd(std::nan(""), 0.0, TimeScale::kUtc).has_value());
  EXPECT_FALSE(Time::from_mjd(INFINITY, TimeScale::kUtc).has_value());
  const auto bad = Time::from_calendar(2026, 2, 29);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("2026-02-29"), std::string::npos) << bad.error().message;
  // A date before ERFA's calendar (4800 BC) cannot be converted.
  const Time ancient = must(Time::from_jd(-1e7, 0.0, TimeScale::kUtc));
  EXPECT_FALSE(ancient.to(TimeScale::kTai).has_value());
  EXPECT_FALSE(ancient.to_iso().has_value());
}

TEST(TimeConstruction, PosixTimePoints) {
  using namespace std::chrono;
  const TimePoint tp = sys_days{2026y / December / 13} + 3h + 4min + 5s + 250ms + 125ns;
  const Time t = must(Time::from_time_point(tp));
  EXPECT_EQ(t.scale(), TimeScale::kUtc);
  EXPECT_EQ(iso(t, 7), "2026-12-13T03:04:05.2500001Z");
  const auto back = t.to_time_point();
  ASSERT_TRUE(back.has_value());
  // The day fraction in a double resolves ~10 ps; allow 2 ns for the rounding in eraD2dtf.
  EXPECT_LE(std::abs((*back - tp).count()), 2) << "ns off: " << (*back - tp).count();
  // The POSIX epoch is JD 2440587.5 UTC.
  EXPECT_EQ(must(Time::from_time_point(TimePoint{})).jd(), 2440587.5);
  // A time in another scale converts through UTC.
  const auto from_tai = must(t.to(TimeScale::kTai)).to_time_point();
  ASSERT_TRUE(from_tai.has_value());
  EXPECT_LE(std::abs((*from_tai - tp).count()), 2);
}

// ---- Sidereal time ------------------------------------------------------------------------

// Independent check: the USNO/IAU 1982 approximation GMST = 18.697374558 h + 24.06570982441908 h
// * (JD_UT1 - 2451545.0), good to ~0.1 s of time per century; allow 0.1 s (1.5 arcsec).
TEST(SiderealTime, AgreesWithTheClassicFormula) {
  for (const char* when :
       {"2000-01-01T12:00:00Z", "2026-12-13T03:04:05Z", "2031-06-21T22:00:00Z"}) {
    const Time utc = must(Time::from_iso(when));
    const Time ut1 = must(utc.to(TimeScale::kUt1, 0.0));
    const double d = (ut1.jd1() - 2451545.0) + ut1.jd2();
    const double gmst_h = std::fmod(18.697374558 + 24.06570982441908 * d, 24.0);
    const auto gmst = greenwich_mean_sidereal_time(utc);
    ASSERT_TRUE(gmst.has_value());
    EXPECT_NEAR(Angle::from_hours(gmst->hours() - gmst_h).wrap_pm180().hours() * 3600.0, 0.0, 0.1)
        << when;
    // GAST - GMST is the equation of the equinoxes, at most ~1.2 s of time.
    const auto gast = greenwich_apparent_sidereal_time(utc);
    ASSERT_TRUE(gast.has_value());
    EXPECT_LT(std::abs((*gast - *gmst).wrap_pm180().hours() * 3600.0), 1.2) << when;
  }
}

TEST(SiderealTime, LocalIsGreenwichPlusEastLongitude) {
  const Time utc = must(Time::from_iso("2026-12-13T03:04:05Z"));
  const Site site = lco();
  const auto gast = greenwich_apparent_sidereal_time(utc, 0.1);
  const auto last = local_apparent_sidereal_time(utc, site, 0.1);
  const auto gmst = greenwich_mean_sidereal_time(utc, 0.1);
  const auto lmst = local_mean_sidereal_time(utc, site, 0.1);
  ASSERT_TRUE(gast && last && gmst && lmst);
  // LCO is 70.70056 deg west: local sidereal time is 4.713 h behind Greenwich.
  EXPECT_NEAR((*last - *gast).wrap_pm180().deg(), -70.70056, 1e-9);
  EXPECT_NEAR((*lmst - *gmst).wrap_pm180().deg(), -70.70056, 1e-9);
  EXPECT_GE(last->deg(), 0.0);
  EXPECT_LT(last->deg(), 360.0);
  // One sidereal day (86164.0905 s) later the sidereal time is the same (to ~0.01 arcsec).
  const auto next = local_apparent_sidereal_time(must(utc.plus_seconds(86164.0905)), site, 0.1);
  ASSERT_TRUE(next.has_value());
  EXPECT_NEAR((*next - *last).wrap_pm180().arcsec(), 0.0, 0.05);
  // DUT1 turns the Earth: 1 s of UT1 is 15.04 arcsec of sidereal time.
  const auto shifted = local_apparent_sidereal_time(utc, site, 0.6);
  EXPECT_NEAR((*shifted - *last).wrap_pm180().arcsec(), 0.5 * 15.041, 0.01);
}

}  // namespace
}  // namespace lvmagp::core
