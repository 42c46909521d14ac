// Tests of actor/json.hpp against Python's json module. Every expected string below was produced
// by CPython 3.11 (/usr/bin/python3) with json.dumps / repr / json.loads, the behaviour CLU has on
// the other end of the wire.
#include "actor/json.hpp"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace lvmagp::actor {
namespace {

TEST(PythonFloatRepr, MatchesCPythonRepr) {
  // repr(v) in CPython: fixed notation for decimal exponents in [-4, 16), else d.ddde+XX.
  struct Case {
    double value;
    const char* python;
  };
  const Case cases[] = {
      {1.0, "1.0"},
      {0.1, "0.1"},
      {1e-05, "1e-05"},
      {1e16, "1e+16"},
      {1e15, "1000000000000000.0"},
      {123456789.125, "123456789.125"},
      {-0.0, "-0.0"},
      {5e-324, "5e-324"},
      {1.7976931348623157e308, "1.7976931348623157e+308"},
      {2.5e-7, "2.5e-07"},
      {0.0001, "0.0001"},
      {100.0, "100.0"},
      {1e22, "1e+22"},
      {12345678901234567.0, "1.2345678901234568e+16"},
  };
  for (const auto& c : cases) EXPECT_EQ(python_float_repr(c.value), c.python) << c.python;
  EXPECT_EQ(python_float_repr(std::nan("")), "nan");
  EXPECT_EQ(python_float_repr(-std::numeric_limits<double>::infinity()), "-inf");
}

TEST(DumpJson, ByteIdenticalToPythonJsonDumps) {
  // json.dumps({"a": [1, 2.5, None, True], "b": {}, "c": "é\n\"\\\x01😀", "d": nan, "e": inf,
  //             "f": -inf})
  Json v = Json::object();
  v["a"] = Json::array({1, 2.5, nullptr, true});
  v["b"] = Json::object();
  v["c"] = "\xc3\xa9\n\"\\\x01\xf0\x9f\x98\x80";
  v["d"] = std::numeric_limits<double>::quiet_NaN();
  v["e"] = std::numeric_limits<double>::infinity();
  v["f"] = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(dump_json(v),
            R"({"a": [1, 2.5, null, true], "b": {}, "c": "\u00e9\n\"\\\u0001\ud83d\ude00", )"
            R"("d": NaN, "e": Infinity, "f": -Infinity})");
}

TEST(DumpJson, KeepsInsertionOrderLikeADict) {
  Json v = Json::object();
  v["text"] = "Pong.";
  v["error"] = "x";
  v["alpha"] = 1;
  EXPECT_EQ(dump_json(v), R"({"text": "Pong.", "error": "x", "alpha": 1})");
  EXPECT_EQ(dump_json(Json::object()), "{}");
  EXPECT_EQ(dump_json(Json::array()), "[]");
}

TEST(DumpJson, InvalidUtf8BecomesReplacementCharacter) {
  // A lone continuation byte and a truncated sequence: Python would never hold these in a str;
  // we emit U+FFFD so the output stays valid JSON.
  EXPECT_EQ(dump_json(Json(std::string("a\x80z"))), R"("a\ufffdz")");
  EXPECT_EQ(dump_json(Json(std::string("\xe2\x82"))), R"("\ufffd\ufffd")");
}

TEST(ParseJson, AcceptsPythonNonFiniteTokens) {
  // json.dumps writes these bare tokens; json.loads reads them back (lvmtan, lvmpwi, lvmguider).
  auto v = parse_json(R"({"a": NaN, "b": Infinity, "c": -Infinity, "d": [NaN]})");
  ASSERT_TRUE(v) << v.error().message;
  EXPECT_TRUE(std::isnan((*v)["a"].get<double>()));
  EXPECT_EQ((*v)["b"].get<double>(), std::numeric_limits<double>::infinity());
  EXPECT_EQ((*v)["c"].get<double>(), -std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isnan((*v)["d"][0].get<double>()));
}

TEST(ParseJson, RoundTripsThroughDump) {
  const std::string text =
      R"({"text": "Pong.", "n": -3, "big": 18446744073709551615, "x": 0.1, "nest": )"
      R"({"l": [true, false, null, "\u00e9"]}, "z": 1e+300})";
  auto v = parse_json(text);
  ASSERT_TRUE(v) << v.error().message;
  EXPECT_EQ(dump_json(*v), text);
  EXPECT_EQ((*v)["n"].get<std::int64_t>(), -3);
  EXPECT_EQ((*v)["big"].get<std::uint64_t>(), 18446744073709551615ULL);
  EXPECT_EQ((*v)["nest"]["l"][3].get<std::string>(), "\xc3\xa9");
}

TEST(ParseJson, DuplicateKeyKeepsFirstPositionAndLastValue) {
  // json.loads('{"a": 1, "b": 2, "a": 3}') == {'a': 3, 'b': 2}
  auto v = parse_json(R"({"a": 1, "b": 2, "a": 3})");
  ASSERT_TRUE(v);
  EXPECT_EQ(dump_json(*v), R"({"a": 3, "b": 2})");
}

TEST(ParseJson, FloatsParseToTheNearestDouble) {
  // kParseFullPrecisionFlag: the same double Python's float() gives.
  auto v = parse_json("[0.1, 2.2250738585072014e-308, 1.7976931348623157e308, 5e-324]");
  ASSERT_TRUE(v);
  EXPECT_EQ((*v)[0].get<double>(), 0.1);
  EXPECT_EQ((*v)[1].get<double>(), 2.2250738585072014e-308);
  EXPECT_EQ((*v)[2].get<double>(), 1.7976931348623157e308);
  EXPECT_EQ((*v)[3].get<double>(), 5e-324);
}

TEST(ParseJson, RejectsWhatPythonRejects) {
  for (const char* bad :
       {"", "{", "{\"a\": }", "[1, 2", "{'a': 1}", "nan", "{\"a\": 1} x", "[1,]", "\"\xff\"", "tru",
        // fuzz_json: RapidJSON 1.1.0 asserted on an exponent after NaN
        "[NaNe5]", "[Infinity.5]", "[-Inf1]"}) {
    auto v = parse_json(bad);
    EXPECT_FALSE(v) << bad;
    if (!v) {
      EXPECT_EQ(v.error().code, core::ErrorCode::kParse);
    }
  }
}

TEST(ParseJson, AcceptsSurroundingWhitespaceAndScalars) {
  auto v = parse_json("  \n [1]\t ");
  ASSERT_TRUE(v);
  EXPECT_EQ(v->size(), 1u);
  EXPECT_EQ(parse_json("\"x\"")->get<std::string>(), "x");
}

TEST(ParseJson, DepthLimit) {
  const std::string ok = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  EXPECT_TRUE(parse_json(ok));
  const std::string deep =
      std::string(kMaxJsonDepth + 1, '[') + std::string(kMaxJsonDepth + 1, ']');
  auto v = parse_json(deep);
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("deeper"), std::string::npos);
  // Far beyond the limit: must fail cleanly, not overflow the stack.
  EXPECT_FALSE(parse_json(std::string(100000, '[')));
}

TEST(PythonStrRepr, MatchesCPythonRepr) {
  // repr("foo 'bar'") == "\"foo 'bar'\"", repr('a"b') == "'a\"b'", repr("a'b\"c") == "'a\\'b\"c'"
  EXPECT_EQ(python_str_repr("foo 'bar'"), "\"foo 'bar'\"");
  EXPECT_EQ(python_str_repr("a\"b"), "'a\"b'");
  EXPECT_EQ(python_str_repr("a'b\"c"), "'a\\'b\"c'");
  EXPECT_EQ(python_str_repr("\x01\t"), "'\\x01\\t'");
  EXPECT_EQ(python_str_repr(""), "''");
}

}  // namespace
}  // namespace lvmagp::actor
