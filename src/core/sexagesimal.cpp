#include "core/sexagesimal.hpp"

#include <cassert>
#include <charconv>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include <fmt/format.h>

namespace lvmagp::core {
namespace {

enum class Unit { kHours, kDegrees };

enum class Separator { kNone, kColon, kBlank, kLetter };

struct Field {
  double value = 0;
  bool has_fraction = false;
};

bool is_blank(char c) {
  return c == ' ' || c == '\t';
}
bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (is_blank(s.front()) || s.front() == '\n' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (is_blank(s.back()) || s.back() == '\n' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// The field index (0 major, 1 minutes, 2 seconds) a unit designator at s[i] stands for, and how
// many bytes it takes; -1 when s[i] is not a designator of this unit.
int designator(std::string_view s, size_t i, Unit unit, size_t* length) {
  *length = 1;
  const char c = s[i];
  if (unit == Unit::kHours) {
    if (c == 'h' || c == 'H') return 0;
    if (c == 'm' || c == 'M') return 1;
    if (c == 's' || c == 'S') return 2;
    return -1;
  }
  if (c == 'd' || c == 'D') return 0;
  if (s.substr(i, 2) == "\xC2\xB0") {  // U+00B0 DEGREE SIGN in UTF-8
    *length = 2;
    return 0;
  }
  if (c == 'm' || c == 'M' || c == '\'') return 1;
  if (c == 's' || c == 'S' || c == '"') return 2;
  return -1;
}

const char* field_name(size_t index, Unit unit) {
  static constexpr const char* kHourFields[] = {"hours", "minutes", "seconds"};
  static constexpr const char* kDegreeFields[] = {"degrees", "arcminutes", "arcseconds"};
  return unit == Unit::kHours ? kHourFields[index] : kDegreeFields[index];
}

Result<Angle> parse(std::string_view text, Unit unit) {
  const std::string unit_name = unit == Unit::kHours ? "hours" : "degrees";
  auto bad = [&](const std::string& why) {
    return fail(ErrorCode::kParse,
                "cannot parse '" + std::string(text) + "' as " + unit_name + ": " + why);
  };
  std::string_view s = trim(text);
  if (s.empty()) return bad("the text is empty");

  // The sign is read once and applies to every field ("-0:30:00" is -0.5 deg).
  bool negative = false;
  if (s.front() == '+' || s.front() == '-') {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }

  std::vector<Field> fields;
  Separator style = Separator::kNone;
  size_t i = 0;
  while (i < s.size()) {
    if (fields.size() == 3) return bad("more than three fields");
    const size_t start = i;
    while (i < s.size() && is_digit(s[i])) ++i;
    bool has_fraction = false;
    if (i < s.size() && s[i] == '.') {
      has_fraction = true;
      ++i;
      while (i < s.size() && is_digit(s[i])) ++i;
    }
    const std::string_view number = s.substr(start, i - start);
    if (number.empty() || number == ".") {
      const std::string found = start < s.size() ? "'" + std::string(1, s[start]) + "'" : "the end";
      return bad("expected a number for the " + std::string(field_name(fields.size(), unit)) +
                 " field, found " + found);
    }
    Field field;
    field.has_fraction = has_fraction;
    const auto [end, ec] =
        std::from_chars(number.data(), number.data() + number.size(), field.value);
    if (ec != std::errc() || end != number.data() + number.size())
      return bad("'" + std::string(number) + "' is not a number");
    fields.push_back(field);
    if (i == s.size()) break;

    // What follows the number: a colon, blanks, or this unit's designator letter.
    Separator separator;
    size_t length = 0;
    if (s[i] == ':') {
      separator = Separator::kColon;
      ++i;
      if (i == s.size()) return bad("it ends with a separator ':'");
    } else if (is_blank(s[i])) {
      separator = Separator::kBlank;
      while (i < s.size() && is_blank(s[i])) ++i;
    } else if (const int index = designator(s, i, unit, &length); index >= 0) {
      if (static_cast<size_t>(index) != fields.size() - 1)
        return bad("unit '" + std::string(s.substr(i, length)) + "' marks the " +
                   field_name(static_cast<size_t>(index), unit) + " but stands after the " +
                   field_name(fields.size() - 1, unit) + " field");
      separator = Separator::kLetter;
      i += length;
      while (i < s.size() && is_blank(s[i])) ++i;
    } else {
      return bad("unexpected character '" + std::string(1, s[i]) + "'");
    }
    if (style != Separator::kNone && style != separator)
      return bad("it mixes separators (use colons, blanks or unit letters)");
    style = separator;
  }

  for (size_t k = 0; k + 1 < fields.size(); ++k)
    if (fields[k].has_fraction)
      return bad("only the last field may have a fractional part, but the " +
                 std::string(field_name(k, unit)) + " field has one");
  for (size_t k = 1; k < fields.size(); ++k)
    if (fields[k].value >= 60.0)
      return bad(fmt::format("{} {} not in [0, 60)", field_name(k, unit), fields[k].value));

  double value = fields[0].value;
  if (fields.size() > 1) value += fields[1].value / 60.0;
  if (fields.size() > 2) value += fields[2].value / 3600.0;
  if (negative) value = -value;
  return unit == Unit::kHours ? Angle::from_hours(value) : Angle::from_deg(value);
}

// Splits |value| (in the major unit) into major, minutes, seconds at `decimals` digits, rounding
// once on the smallest unit so that a carry ripples up (59.9999 s -> next minute).
struct Split {
  std::int64_t major, minutes, seconds, fraction;
};

Split split(std::int64_t units, std::int64_t scale) {
  Split out;
  out.fraction = units % scale;
  const std::int64_t whole_seconds = units / scale;
  out.seconds = whole_seconds % 60;
  out.minutes = (whole_seconds / 60) % 60;
  out.major = whole_seconds / 3600;
  return out;
}

std::int64_t pow10(int n) {
  std::int64_t p = 1;
  for (int k = 0; k < n; ++k) p *= 10;
  return p;
}

std::string join(const Split& s, int decimals, SexagesimalStyle style, bool hours) {
  const std::string seconds = decimals > 0
                                  ? fmt::format("{:02d}.{:0{}d}", s.seconds, s.fraction, decimals)
                                  : fmt::format("{:02d}", s.seconds);
  switch (style) {
    case SexagesimalStyle::kColons:
      return fmt::format("{:02d}:{:02d}:{}", s.major, s.minutes, seconds);
    case SexagesimalStyle::kBlanks:
      return fmt::format("{:02d} {:02d} {}", s.major, s.minutes, seconds);
    case SexagesimalStyle::kLetters:
      return fmt::format("{:02d}{}{:02d}m{}s", s.major, hours ? 'h' : 'd', s.minutes, seconds);
  }
  return {};
}

}  // namespace

Result<Angle> parse_hours(std::string_view text) {
  return parse(text, Unit::kHours);
}

Result<Angle> parse_degrees(std::string_view text) {
  return parse(text, Unit::kDegrees);
}

std::string format_hours(Angle angle, int second_decimals, SexagesimalStyle style) {
  assert(second_decimals >= 0 && second_decimals <= 9);
  const std::int64_t scale = pow10(second_decimals);
  const std::int64_t per_day = 24 * 3600 * scale;
  std::int64_t units =
      std::llround(angle.wrap_0_360().hours() * 3600.0 * static_cast<double>(scale));
  if (units >= per_day) units -= per_day;  // 23:59:59.9999 rounds up to 24:00:00 = 00:00:00
  return join(split(units, scale), second_decimals, style, true);
}

std::string format_degrees(Angle angle, int second_decimals, SexagesimalStyle style) {
  assert(second_decimals >= 0 && second_decimals <= 9);
  const std::int64_t scale = pow10(second_decimals);
  const std::int64_t units =
      std::llround(std::abs(angle.deg()) * 3600.0 * static_cast<double>(scale));
  // The sign is decided after rounding, so -0.00001 arcsec at one decimal is "+00:00:00.0".
  const char sign = angle.rad() < 0 && units != 0 ? '-' : '+';
  return sign + join(split(units, scale), second_decimals, style, false);
}

}  // namespace lvmagp::core
