// The draft-07 subset against the answers of Python's jsonschema.Draft7Validator for the same
// schema and instance (hand-checked cases; each comment gives jsonschema's verdict).
#include "actor/schema.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace lvmagp::actor {
namespace {

Schema make(const char* text) {
  auto s = Schema::create(Json::parse(text));
  EXPECT_TRUE(s) << (s ? "" : s.error().message);
  return s ? *s : *Schema::create(Json::object());
}

bool valid(const Schema& s, const char* instance) {
  return s.validate(Json::parse(instance)).has_value();
}

TEST(Schema, TypesAsJsonschemaSeesThem) {
  Schema num = make(R"({"type": "number"})");
  EXPECT_TRUE(valid(num, "1"));
  EXPECT_TRUE(valid(num, "1.5"));
  EXPECT_FALSE(valid(num, "true"));  // bool is not a number in jsonschema
  EXPECT_FALSE(valid(num, "\"1\""));
  EXPECT_TRUE(num.validate(Json(std::numeric_limits<double>::quiet_NaN())));  // a Python float
  Schema integer = make(R"({"type": "integer"})");
  EXPECT_TRUE(valid(integer, "3"));
  EXPECT_TRUE(valid(integer, "3.0"));  // draft-07 jsonschema: a float with no fraction
  EXPECT_FALSE(valid(integer, "3.5"));
  Schema nullable = make(R"({"type": ["string", "null"]})");
  EXPECT_TRUE(valid(nullable, "null"));
  EXPECT_TRUE(valid(nullable, "\"x\""));
  EXPECT_FALSE(valid(nullable, "0"));
}

TEST(Schema, ObjectsPropertiesAdditionalAndRequired) {
  Schema s = make(R"({"type": "object", "properties": {"a": {"type": "integer"}},
                     "patternProperties": {"^cam_": {"type": "string"}},
                     "additionalProperties": false, "required": ["a"]})");
  EXPECT_TRUE(valid(s, R"({"a": 1})"));
  EXPECT_TRUE(valid(s, R"({"a": 1, "cam_east": "ok"})"));
  EXPECT_FALSE(valid(s, R"({"a": 1, "cam_east": 2})"));
  EXPECT_FALSE(valid(s, R"({"a": 1, "b": 2})"));    // additional property
  EXPECT_FALSE(valid(s, R"({"cam_east": "ok"})"));  // "a" is required
  auto msg = s.validate(Json::parse(R"({"a": "one"})"));
  ASSERT_FALSE(msg);
  EXPECT_EQ(msg.error().message, "$.a: \"one\" is not of type \"integer\"");
  Schema extra = make(R"({"type": "object", "additionalProperties": {"type": "number"}})");
  EXPECT_TRUE(valid(extra, R"({"x": 1.5})"));
  EXPECT_FALSE(valid(extra, R"({"x": "1.5"})"));
}

TEST(Schema, ArraysItemsAndTuples) {
  Schema list = make(R"({"type": "array", "items": {"type": "string"}, "maxItems": 2})");
  EXPECT_TRUE(valid(list, R"(["a", "b"])"));
  EXPECT_FALSE(valid(list, R"(["a", 1])"));
  EXPECT_FALSE(valid(list, R"(["a", "b", "c"])"));
  Schema tuple = make(R"({"type": "array", "items": [{"type": "integer"}, {"type": "string"}]})");
  EXPECT_TRUE(valid(tuple, R"([1, "x"])"));
  EXPECT_TRUE(valid(tuple, R"([1, "x", true])"));  // additionalItems absent: anything
  EXPECT_FALSE(valid(tuple, R"(["x", 1])"));
  auto msg = tuple.validate(Json::parse(R"([1, 2])"));
  ASSERT_FALSE(msg);
  EXPECT_EQ(msg.error().message.substr(0, 5), "$[1]:");
}

TEST(Schema, EnumConstOneOfAnyOfAllOfNot) {
  Schema e = make(R"({"enum": ["idle", "busy", 1]})");
  EXPECT_TRUE(valid(e, "\"idle\""));
  EXPECT_TRUE(valid(e, "1.0"));  // 1 == 1.0 in Python
  EXPECT_FALSE(valid(e, "\"IDLE\""));
  Schema one = make(R"({"oneOf": [{"type": "number"}, {"type": "integer"}]})");
  EXPECT_TRUE(valid(one, "1.5"));
  EXPECT_FALSE(valid(one, "2"));  // both match: oneOf fails
  Schema any = make(R"({"anyOf": [{"type": "number"}, {"type": "null"}]})");
  EXPECT_TRUE(valid(any, "null"));
  EXPECT_FALSE(valid(any, "\"x\""));
  Schema all = make(R"({"allOf": [{"minimum": 0}, {"maximum": 10}]})");
  EXPECT_TRUE(valid(all, "5"));
  EXPECT_FALSE(valid(all, "11"));
  Schema no = make(R"({"not": {"type": "string"}})");
  EXPECT_TRUE(valid(no, "1"));
  EXPECT_FALSE(valid(no, "\"s\""));
  Schema c = make(R"({"const": [1, 2]})");
  EXPECT_TRUE(valid(c, "[1, 2]"));
  EXPECT_FALSE(valid(c, "[2, 1]"));
}

TEST(Schema, LocalRefsAndBadSchemas) {
  Schema r = make(R"({"definitions": {"deg": {"type": "number", "minimum": -90, "maximum": 90}},
                     "type": "object", "properties": {"dec": {"$ref": "#/definitions/deg"}}})");
  EXPECT_TRUE(valid(r, R"({"dec": -29.0})"));
  EXPECT_FALSE(valid(r, R"({"dec": 95})"));
  for (const char* bad : {R"({"type": "float"})", R"({"$ref": "#/definitions/none"})",
                          R"({"$ref": "http://x/schema.json"})", R"({"oneOf": []})",
                          R"({"patternProperties": {"([": {}}})", R"({"required": "a"})", "3"}) {
    auto s = Schema::create(Json::parse(bad));
    EXPECT_FALSE(s) << bad;
    if (!s) {
      EXPECT_EQ(s.error().code, core::ErrorCode::kInvalidArgument);
    }
  }
}

TEST(Schema, ActorSchemaIsPreparedAsCluDoes) {
  auto s = make_actor_schema(Json::parse(
      R"({"type": "object", "properties": {"text": {"type": "integer"}}, "required": ["text"]})"));
  ASSERT_TRUE(s);
  EXPECT_FALSE(s->contains("required"));                     // deleted
  EXPECT_EQ((*s)["additionalProperties"], false);            // CLU's default
  EXPECT_EQ((*s)["properties"]["text"]["type"], "integer");  // the actor's own definition wins
  EXPECT_TRUE((*s)["properties"].contains("error"));
  Schema prepared = *Schema::create(*s);
  EXPECT_TRUE(valid(prepared, R"({"error": "x"})"));
  EXPECT_TRUE(valid(prepared, R"({"error": {"message": "m", "type": "T", "module": "x"}})"));
  EXPECT_TRUE(valid(prepared, R"({"help": ["a", "b"]})"));
  EXPECT_TRUE(valid(prepared, R"({"UserInfo": [1, "me"]})"));
  EXPECT_FALSE(valid(prepared, R"({"text": "not an int here"})"));
  auto open = make_actor_schema(Json::parse(R"({"type": "object", "properties": {}})"), true);
  EXPECT_EQ((*open)["additionalProperties"], true);
  EXPECT_FALSE(make_actor_schema(Json::parse(R"({"type": "object"})")));
  EXPECT_FALSE(make_actor_schema(Json::parse(R"({"type": "array", "properties": {}})")));
}

TEST(Schema, IndentedDumpMatchesPythonIndent2) {
  // json.dumps({"a": [1, {"b": None}], "c": {}, "d": []}, indent=2)
  EXPECT_EQ(
      dump_json_indented(Json::parse(R"({"a": [1, {"b": null}], "c": {}, "d": []})")),
      "{\n  \"a\": [\n    1,\n    {\n      \"b\": null\n    }\n  ],\n  \"c\": {},\n  \"d\": []\n}");
}

}  // namespace
}  // namespace lvmagp::actor
