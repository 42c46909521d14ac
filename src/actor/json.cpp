#include "actor/json.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include <rapidjson/error/en.h>
#include <rapidjson/memorystream.h>
#include <rapidjson/reader.h>

namespace lvmagp::actor {
namespace {

// RapidJSON SAX handler that builds a Json directly (no intermediate DOM). Containers under
// construction sit on an explicit stack, so depth costs heap, not call stack.
class JsonBuilder {
 public:
  using Ch = char;

  bool Null() { return add(Json(nullptr)); }
  bool Bool(bool b) { return add(Json(b)); }
  bool Int(int i) { return add(Json(static_cast<std::int64_t>(i))); }
  bool Uint(unsigned u) { return add(Json(static_cast<std::int64_t>(u))); }
  bool Int64(std::int64_t i) { return add(Json(i)); }
  bool Uint64(std::uint64_t u) {
    if (u <= static_cast<std::uint64_t>(INT64_MAX)) return add(Json(static_cast<std::int64_t>(u)));
    return add(Json(u));
  }
  bool Double(double d) { return add(Json(d)); }
  bool RawNumber(const Ch*, rapidjson::SizeType, bool) { return false; }  // not requested
  bool String(const Ch* s, rapidjson::SizeType n, bool) { return add(Json(std::string(s, n))); }
  bool StartObject() { return open(Json::object()); }
  bool Key(const Ch* s, rapidjson::SizeType n, bool) {
    stack_.back().key.assign(s, n);
    return true;
  }
  bool EndObject(rapidjson::SizeType) { return close(); }
  bool StartArray() { return open(Json::array()); }
  bool EndArray(rapidjson::SizeType) { return close(); }

  bool too_deep() const { return too_deep_; }
  Json take() { return std::move(root_); }

 private:
  struct Frame {
    Json value;
    std::string key;  // pending key when value is an object
  };

  bool add(Json v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return true;
    }
    Frame& top = stack_.back();
    if (top.value.is_object()) {
      // operator[] keeps the first position of a repeated key and stores the last value, as a
      // Python dict built by json.loads does.
      top.value[top.key] = std::move(v);
    } else {
      top.value.push_back(std::move(v));
    }
    return true;
  }
  bool open(Json container) {
    if (stack_.size() >= kMaxJsonDepth) {
      too_deep_ = true;
      return false;
    }
    stack_.push_back(Frame{std::move(container), {}});
    return true;
  }
  bool close() {
    Json done = std::move(stack_.back().value);
    stack_.pop_back();
    return add(std::move(done));
  }

  std::vector<Frame> stack_;
  Json root_;
  bool too_deep_ = false;
};

constexpr unsigned kParseFlags =
    rapidjson::kParseIterativeFlag | rapidjson::kParseValidateEncodingFlag |
    rapidjson::kParseFullPrecisionFlag | rapidjson::kParseNanAndInfFlag;

void append_u_escape(std::string& out, std::uint32_t unit) {
  static constexpr char kHex[] = "0123456789abcdef";
  out += "\\u";
  out += kHex[(unit >> 12) & 0xF];
  out += kHex[(unit >> 8) & 0xF];
  out += kHex[(unit >> 4) & 0xF];
  out += kHex[unit & 0xF];
}

// Decodes one UTF-8 code point at s[i]; returns false (and consumes one byte) on invalid input.
bool decode_utf8(std::string_view s, std::size_t& i, std::uint32_t& cp) {
  const auto b0 = static_cast<unsigned char>(s[i]);
  int len = 0;
  if (b0 < 0x80) {
    cp = b0;
    len = 1;
  } else if (b0 >= 0xC2 && b0 <= 0xDF) {
    cp = b0 & 0x1F;
    len = 2;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    cp = b0 & 0x0F;
    len = 3;
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    cp = b0 & 0x07;
    len = 4;
  } else {
    ++i;
    return false;
  }
  if (i + static_cast<std::size_t>(len) > s.size()) {
    ++i;
    return false;
  }
  for (int k = 1; k < len; ++k) {
    const auto b = static_cast<unsigned char>(s[i + static_cast<std::size_t>(k)]);
    if ((b & 0xC0) != 0x80) {
      ++i;
      return false;
    }
    cp = (cp << 6) | (b & 0x3F);
  }
  // Reject overlong forms, surrogates and values above U+10FFFF.
  static constexpr std::array<std::uint32_t, 5> kMin = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kMin[static_cast<std::size_t>(len)] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
    ++i;
    return false;
  }
  i += static_cast<std::size_t>(len);
  return true;
}

// json.dumps string encoding with ensure_ascii=True.
void dump_string(std::string& out, std::string_view s) {
  out += '"';
  std::size_t i = 0;
  while (i < s.size()) {
    const char c = s[i];
    switch (c) {
      case '"':
        out += "\\\"";
        ++i;
        continue;
      case '\\':
        out += "\\\\";
        ++i;
        continue;
      case '\n':
        out += "\\n";
        ++i;
        continue;
      case '\r':
        out += "\\r";
        ++i;
        continue;
      case '\t':
        out += "\\t";
        ++i;
        continue;
      case '\b':
        out += "\\b";
        ++i;
        continue;
      case '\f':
        out += "\\f";
        ++i;
        continue;
      default:
        break;
    }
    const auto uc = static_cast<unsigned char>(c);
    if (uc >= 0x20 && uc < 0x80) {
      out += c;
      ++i;
      continue;
    }
    std::uint32_t cp = 0;
    if (!decode_utf8(s, i, cp)) cp = 0xFFFD;
    if (cp >= 0x10000) {
      const std::uint32_t v = cp - 0x10000;
      append_u_escape(out, 0xD800 | (v >> 10));
      append_u_escape(out, 0xDC00 | (v & 0x3FF));
    } else {
      append_u_escape(out, cp);
    }
  }
  out += '"';
}

void dump_value(std::string& out, const Json& v) {
  switch (v.type()) {
    case Json::value_t::null:
      out += "null";
      return;
    case Json::value_t::boolean:
      out += v.get<bool>() ? "true" : "false";
      return;
    case Json::value_t::number_integer:
      out += std::to_string(v.get<std::int64_t>());
      return;
    case Json::value_t::number_unsigned:
      out += std::to_string(v.get<std::uint64_t>());
      return;
    case Json::value_t::number_float: {
      const double d = v.get<double>();
      if (std::isnan(d)) {
        out += "NaN";
      } else if (std::isinf(d)) {
        out += d > 0 ? "Infinity" : "-Infinity";
      } else {
        out += python_float_repr(d);
      }
      return;
    }
    case Json::value_t::string:
      dump_string(out, v.get_ref<const std::string&>());
      return;
    case Json::value_t::array: {
      out += '[';
      bool first = true;
      for (const auto& e : v) {
        if (!first) out += ", ";
        first = false;
        dump_value(out, e);
      }
      out += ']';
      return;
    }
    case Json::value_t::object: {
      out += '{';
      bool first = true;
      for (const auto& [key, e] : v.items()) {
        if (!first) out += ", ";
        first = false;
        dump_string(out, key);
        out += ": ";
        dump_value(out, e);
      }
      out += '}';
      return;
    }
    case Json::value_t::binary:  // never produced by this library; Python has no such type
    case Json::value_t::discarded:
      out += "null";
      return;
  }
}

// RapidJSON 1.1.0 goes on to parse a fraction or exponent after NaN/Inf ("NaNe5") and then
// asserts (or, with NDEBUG, reads out of bounds) in StrtodFullPrecision; found by fuzz_json.
// Reject such tokens before RapidJSON sees them. Outside strings only N and I can start them.
bool has_bad_nonfinite_token(std::string_view text) {
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
      continue;
    }
    std::size_t len = 0;
    if (text.substr(i, 3) == "NaN") {
      len = 3;
    } else if (text.substr(i, 8) == "Infinity") {
      len = 8;
    } else if (text.substr(i, 3) == "Inf") {
      len = 3;
    }
    if (len == 0) continue;
    const std::size_t j = i + len;
    if (j < text.size() && (text[j] == '.' || text[j] == 'e' || text[j] == 'E' ||
                            (text[j] >= '0' && text[j] <= '9'))) {
      return true;
    }
    i = j - 1;
  }
  return false;
}

}  // namespace

core::Result<Json> parse_json(std::string_view text) {
  if (has_bad_nonfinite_token(text)) {
    return core::fail(core::ErrorCode::kParse, "invalid JSON: a number follows NaN or Infinity");
  }
  JsonBuilder builder;
  rapidjson::Reader reader;
  rapidjson::MemoryStream stream(text.data(), text.size());
  const rapidjson::ParseResult result = reader.Parse<kParseFlags>(stream, builder);
  if (builder.too_deep()) {
    return core::fail(core::ErrorCode::kParse,
                      "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  }
  if (result.IsError()) {
    return core::fail(core::ErrorCode::kParse, std::string("invalid JSON at offset ") +
                                                   std::to_string(result.Offset()) + ": " +
                                                   rapidjson::GetParseError_En(result.Code()));
  }
  return builder.take();
}

void append_json_string(std::string& out, std::string_view text) {
  dump_string(out, text);
}

std::string dump_json(const Json& value) {
  std::string out;
  dump_value(out, value);
  return out;
}

std::string python_float_repr(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  // Shortest round-trip digits in scientific form, "d.ddde+XX", then re-laid-out as Python's
  // float_repr_style 'short' does (repr switches to exponent form outside [-4, 16)).
  std::array<char, 64> buf{};
  const auto res =
      std::to_chars(buf.data(), buf.data() + buf.size(), value, std::chars_format::scientific);
  std::string sci(buf.data(), res.ptr);
  std::string sign;
  if (!sci.empty() && sci[0] == '-') {
    sign = "-";
    sci.erase(0, 1);
  }
  const std::size_t epos = sci.find('e');
  const int exp10 = std::atoi(sci.c_str() + epos + 1);
  std::string digits;
  for (std::size_t k = 0; k < epos; ++k) {
    if (sci[k] != '.') digits += sci[k];
  }
  const int ndigits = static_cast<int>(digits.size());
  std::string out = sign;
  if (exp10 >= -4 && exp10 < 16) {
    if (exp10 < 0) {
      out += "0." + std::string(static_cast<std::size_t>(-exp10 - 1), '0') + digits;
    } else if (exp10 + 1 >= ndigits) {
      out += digits + std::string(static_cast<std::size_t>(exp10 + 1 - ndigits), '0') + ".0";
    } else {
      out += digits.substr(0, static_cast<std::size_t>(exp10 + 1)) + "." +
             digits.substr(static_cast<std::size_t>(exp10 + 1));
    }
    return out;
  }
  out += digits.substr(0, 1);
  if (ndigits > 1) out += "." + digits.substr(1);
  const int aexp = exp10 < 0 ? -exp10 : exp10;
  out += exp10 < 0 ? "e-" : "e+";
  if (aexp < 10) out += '0';
  out += std::to_string(aexp);
  return out;
}

std::string python_str_repr(std::string_view text) {
  const bool has_single = text.find('\'') != std::string_view::npos;
  const bool has_double = text.find('"') != std::string_view::npos;
  const char quote = (has_single && !has_double) ? '"' : '\'';
  std::string out(1, quote);
  for (const char c : text) {
    const auto uc = static_cast<unsigned char>(c);
    if (c == quote || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (uc < 0x20 || uc == 0x7F) {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[uc >> 4];
      out += kHex[uc & 0xF];
    } else {
      out += c;  // printable ASCII and UTF-8 bytes (non-ASCII kept as is)
    }
  }
  out += quote;
  return out;
}

}  // namespace lvmagp::actor
