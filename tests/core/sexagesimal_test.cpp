#include "core/sexagesimal.hpp"

#include <gtest/gtest.h>

#include <string>

namespace lvmagp::core {
namespace {

// Parsing is exact up to the rounding of the sum of fields: a few ulps of the result.
constexpr double kParseToleranceDeg = 1e-12;

double hours_of(std::string_view text) {
  const auto a = parse_hours(text);
  EXPECT_TRUE(a.has_value()) << "parse_hours('" << text << "'): " << (a ? "" : a.error().brief());
  return a ? a->hours() : std::nan("");
}

double degrees_of(std::string_view text) {
  const auto a = parse_degrees(text);
  EXPECT_TRUE(a.has_value()) << "parse_degrees('" << text << "'): " << (a ? "" : a.error().brief());
  return a ? a->deg() : std::nan("");
}

// Betelgeuse-ish and Orion Nebula values written out by hand: 5 + 35/60 + 17.3/3600 h.
TEST(Sexagesimal, ParsesHoursInEveryForm) {
  const double want = 5.0 + 35.0 / 60.0 + 17.3 / 3600.0;
  for (const char* text : {"05:35:17.3", "5:35:17.3", "5h35m17.3s", "5h 35m 17.3s", "05 35 17.3",
                           "  05:35:17.3\n", "+05:35:17.3", "5H35M17.3S"}) {
    EXPECT_NEAR(hours_of(text), want, kParseToleranceDeg) << "text '" << text << "'";
  }
  EXPECT_NEAR(hours_of("5.5875"), 5.5875, kParseToleranceDeg);
  EXPECT_NEAR(hours_of("12:30"), 12.5, kParseToleranceDeg);
  EXPECT_NEAR(hours_of("12h"), 12.0, kParseToleranceDeg);
  EXPECT_NEAR(hours_of("-3:00:00"), -3.0, kParseToleranceDeg);  // an hour angle
}

TEST(Sexagesimal, ParsesDegreesInEveryForm) {
  const double want = -(5.0 + 23.0 / 60.0 + 28.0 / 3600.0);
  for (const char* text : {"-05 23 28", "-05:23:28", "-5d23m28s", "-5d 23m 28s",
                           "-5\xC2\xB0"
                           "23'28\""}) {
    EXPECT_NEAR(degrees_of(text), want, kParseToleranceDeg) << "text '" << text << "'";
  }
  EXPECT_NEAR(degrees_of("+12d30m"), 12.5, kParseToleranceDeg);
  EXPECT_NEAR(degrees_of("12:30.5"), 12.0 + 30.5 / 60.0, kParseToleranceDeg);
  EXPECT_NEAR(degrees_of("-5.391"), -5.391, kParseToleranceDeg);
  EXPECT_NEAR(degrees_of(".5"), 0.5, kParseToleranceDeg);
}

// The sign belongs to the whole value, also when the degree field is zero: "-0:30:00" is -0.5,
// not +0.5 (a parser that reads the sign from the integer degrees loses it).
TEST(Sexagesimal, SignOnAZeroMajorField) {
  EXPECT_NEAR(degrees_of("-0:30:00"), -0.5, kParseToleranceDeg);
  EXPECT_NEAR(degrees_of("-00:30:00"), -0.5, kParseToleranceDeg);
  EXPECT_NEAR(degrees_of("-00 00 36"), -0.01, kParseToleranceDeg);
  EXPECT_NEAR(degrees_of("-0d30m"), -0.5, kParseToleranceDeg);
  EXPECT_NEAR(hours_of("-0:30"), -0.5, kParseToleranceDeg);
}

TEST(Sexagesimal, RejectsMalformedTextNamingIt) {
  struct Case {
    const char* text;
    const char* reason;  // a word the message must contain
  };
  const Case cases[] = {
      {"", "empty"},          {"   ", "empty"},         {"5:61:00", "[0, 60)"},
      {"5:30:60", "[0, 60)"}, {"5.5:30", "fractional"}, {"5:30:", "separator"},
      {"5d30:00", "mixes"},   {"5:30 00", "mixes"},     {"1:2:3:4", "three"},
      {"abc", "number"},      {"5:-30", "number"},      {"12x", "unexpected character"},
      {"--5", "number"},      {"30m", "stands after"},  {".", "number"},
  };
  for (const auto& c : cases) {
    const auto a = parse_degrees(c.text);
    ASSERT_FALSE(a.has_value()) << "parse_degrees('" << c.text << "') = " << a->deg();
    EXPECT_EQ(a.error().code, ErrorCode::kParse);
    EXPECT_NE(a.error().message.find(std::string("'") + c.text + "'"), std::string::npos)
        << "message does not quote the text: " << a.error().message;
    EXPECT_NE(a.error().message.find(c.reason), std::string::npos)
        << "text '" << c.text << "': want a message with '" << c.reason
        << "', got: " << a.error().message;
  }
  // Unit letters belong to their function: 'h' is not a degree designator and 'd' not an hour.
  EXPECT_FALSE(parse_degrees("5h30m").has_value());
  EXPECT_FALSE(parse_hours("5d30m").has_value());
  EXPECT_NE(parse_hours("5d30m").error().message.find("as hours"), std::string::npos);
}

TEST(Sexagesimal, FormatsHours) {
  const Angle a = Angle::from_hours(5.0 + 35.0 / 60.0 + 17.3 / 3600.0);
  EXPECT_EQ(format_hours(a), "05:35:17.30");
  EXPECT_EQ(format_hours(a, 1, SexagesimalStyle::kLetters), "05h35m17.3s");
  EXPECT_EQ(format_hours(a, 0, SexagesimalStyle::kBlanks), "05 35 17");
  // Wrapped into [0, 24).
  EXPECT_EQ(format_hours(Angle::from_hours(-1.0), 0), "23:00:00");
  EXPECT_EQ(format_hours(Angle::from_hours(25.5), 0), "01:30:00");
}

TEST(Sexagesimal, FormatsDegrees) {
  EXPECT_EQ(format_degrees(Angle::from_deg(-(5.0 + 23.0 / 60.0 + 28.0 / 3600.0))), "-05:23:28.0");
  EXPECT_EQ(format_degrees(Angle::from_deg(12.5), 0), "+12:30:00");
  EXPECT_EQ(format_degrees(Angle::from_deg(-0.5), 2), "-00:30:00.00");
  EXPECT_EQ(format_degrees(Angle::from_deg(-0.5), 1, SexagesimalStyle::kLetters), "-00d30m00.0s");
  EXPECT_EQ(format_degrees(Angle::from_deg(123.0), 0), "+123:00:00");
  // A value that rounds to zero is printed unsigned-positive, not "-00:00:00.0".
  EXPECT_EQ(format_degrees(Angle::from_arcsec(-0.01), 1), "+00:00:00.0");
}

// Rounding happens once, on the last digit, and carries: 59.9999 s is the next minute.
TEST(Sexagesimal, RoundingCarries) {
  EXPECT_EQ(format_hours(Angle::from_hours(5.0 + 59.0 / 60.0 + 59.9999 / 3600.0), 2),
            "06:00:00.00");
  EXPECT_EQ(format_hours(Angle::from_hours(23.0 + 59.0 / 60.0 + 59.9999 / 3600.0), 2),
            "00:00:00.00");
  EXPECT_EQ(format_degrees(Angle::from_deg(-(29.0 + 59.0 / 60.0 + 59.96 / 3600.0)), 1),
            "-30:00:00.0");
  EXPECT_EQ(format_degrees(Angle::from_deg(10.0 + 0.5 / 3600.0), 0), "+10:00:01");
  EXPECT_EQ(format_degrees(Angle::from_deg(10.0 + 59.0 / 60 + 59.95 / 3600.0), 1), "+11:00:00.0");
}

// Seeded round trip: format at 4 decimals then parse back lands within half a unit of the last
// digit (0.5e-4 s of time = 7.5e-4 arcsec; 0.5e-4 arcsec).
TEST(Sexagesimal, FormatParseRoundTrip) {
  for (int k = 0; k < 200; ++k) {
    const double hours = std::fmod(k * 1.61803398875, 24.0);
    const double degrees = std::fmod(k * 2.2360679775, 180.0) - 90.0;
    const auto h = parse_hours(format_hours(Angle::from_hours(hours), 4));
    ASSERT_TRUE(h.has_value());
    EXPECT_NEAR(h->hours() * 3600.0, hours * 3600.0, 0.5e-4 + 1e-9) << "hours " << hours;
    const auto d = parse_degrees(format_degrees(Angle::from_deg(degrees), 4));
    ASSERT_TRUE(d.has_value());
    EXPECT_NEAR(d->arcsec(), degrees * 3600.0, 0.5e-4 + 1e-9) << "degrees " << degrees;
  }
}

}  // namespace
}  // namespace lvmagp::core
